// A session checked over other channels than the baseline's members (mocapnoise/monitor.h
// MatchChannels, docs/method.md §13): the reference re-derived from the members' values over
// the same channels, so the check's t has the distribution it is judged by.

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "mocapnoise/error.h"
#include "mocapnoise/monitor.h"

namespace mocapnoise {

namespace {

using ChannelSet = std::set<std::string>;

std::string KindOfKey(const std::string& key) { return key.substr(0, key.rfind(' ')); }

std::string Joined(const ChannelSet& channels) {
  std::string s;
  for (const std::string& c : channels) s += (s.empty() ? "" : ", ") + c;
  return s;
}

// key -> the channels a session has at it.
std::map<std::string, ChannelSet> ChannelsByKey(const std::vector<ChannelValue>& values) {
  std::map<std::string, ChannelSet> out;
  for (const ChannelValue& v : values) out[v.key].insert(v.channel);
  return out;
}

// key -> the channels every member with the key has at it (empty: they share none). A key some
// members lack is kept, so the baseline can say how many reach it (BuildBaseline drops it).
std::map<std::string, ChannelSet> Shared(const std::vector<std::vector<ChannelValue>>& members) {
  std::map<std::string, ChannelSet> shared;
  for (const std::vector<ChannelValue>& m : members) {
    for (auto& [key, own] : ChannelsByKey(m)) {
      const auto [it, first] = shared.emplace(key, own);
      if (first) continue;
      ChannelSet both;
      std::set_intersection(it->second.begin(), it->second.end(), own.begin(), own.end(),
                            std::inserter(both, both.end()));
      it->second = std::move(both);
    }
  }
  return shared;
}

std::vector<ChannelValue> Over(const std::vector<ChannelValue>& values,
                               const std::map<std::string, ChannelSet>& channels) {
  std::vector<ChannelValue> out;
  for (const ChannelValue& v : values) {
    const auto it = channels.find(v.key);
    if (it != channels.end() && it->second.count(v.channel)) out.push_back(v);
  }
  return out;
}

void AddOnce(std::vector<std::string>* notes, std::string note) {
  if (std::find(notes->begin(), notes->end(), note) == notes->end())
    notes->push_back(std::move(note));
}

}  // namespace

std::vector<std::vector<ChannelValue>> SharedChannelValues(
    const std::vector<std::vector<ChannelValue>>& members, std::vector<std::string>* notes) {
  const std::map<std::string, ChannelSet> shared = Shared(members);
  std::map<std::string, ChannelSet> use;  // a key whose members share no channel: their own
  for (const auto& [key, channels] : shared) {
    if (!channels.empty()) use[key] = channels;
  }
  std::vector<std::vector<ChannelValue>> out;
  std::map<std::string, int> lacking;  // channel -> members that have it, where not all do
  for (const std::vector<ChannelValue>& m : members) {
    std::vector<ChannelValue> kept;
    for (const ChannelValue& v : m) {
      const auto s = shared.find(v.key);
      if (s == shared.end()) continue;
      if (s->second.empty() || s->second.count(v.channel)) {
        kept.push_back(v);
      } else if (v.key.find("@tau0") != std::string::npos) {
        ++lacking[v.channel];  // counted once per member: every channel has a tau0 value
      }
    }
    out.push_back(std::move(kept));
  }
  if (notes) {
    for (const auto& [channel, count] : lacking) {
      AddOnce(notes, channel + ": " + std::to_string(count) + " of " +
                         std::to_string(members.size()) +
                         " members have it; the baseline's values are over the channels every "
                         "member has");
    }
    for (const auto& [key, channels] : shared) {
      if (channels.empty()) {
        AddOnce(notes, KindOfKey(key) +
                           ": the members share no channel; each member's value is over its own");
      }
    }
  }
  return out;
}

ChannelMatch MatchChannels(const Baseline& baseline,
                           const std::vector<std::vector<ChannelValue>>& members,
                           const std::vector<ChannelValue>& session, const CheckOptions& options) {
  const std::map<std::string, ChannelSet> shared = Shared(members);
  const std::map<std::string, ChannelSet> own = ChannelsByKey(session);
  std::map<std::string, ChannelSet> compared;  // key -> the channels compared
  std::set<std::string> rederive;              // keys whose reference is re-derived
  ChannelMatch out;
  for (const BaselineValue& b : baseline.values) {
    const auto o = own.find(b.key);
    if (o == own.end()) continue;  // the session lacks the value: CheckSession skips it
    const auto s = shared.find(b.key);
    const std::string kind = KindOfKey(b.key);
    if (s == shared.end() || s->second.empty()) {
      // Members with no channel in common: their values are each over its own channels, so
      // only a session with as many channels as every member compares alike.
      const bool same_count = std::all_of(members.begin(), members.end(), [&](const auto& m) {
        return ChannelsByKey(m)[b.key].size() == o->second.size();
      });
      if (same_count) {
        compared[b.key] = o->second;
      } else {
        AddOnce(&out.notes, kind +
                                ": not compared: the members share no channel and the "
                                "session has another number of them");
      }
      continue;
    }
    ChannelSet both;
    std::set_intersection(o->second.begin(), o->second.end(), s->second.begin(), s->second.end(),
                          std::inserter(both, both.end()));
    if (both.empty()) {
      AddOnce(&out.notes, kind + ": not compared: the session has none of the members' " + kind +
                              " channels (" + Joined(s->second) + ")");
      continue;
    }
    if (both.size() < o->second.size()) {
      ChannelSet extra;
      std::set_difference(o->second.begin(), o->second.end(), both.begin(), both.end(),
                          std::inserter(extra, extra.end()));
      AddOnce(&out.notes, kind + ": " + Joined(extra) + " left out: not every member has it");
    }
    if (both != s->second) {
      rederive.insert(b.key);
      AddOnce(&out.notes, kind + ": compared over " + Joined(both) +
                              " with the members' values over the same channels (they have " +
                              Joined(s->second) + ")");
    }
    compared[b.key] = std::move(both);
  }
  if (compared.empty()) {
    throw SpecError("the session has none of the baseline's channels" +
                    (out.notes.empty() ? std::string() : ": " + out.notes.front()));
  }
  // The members' values over the compared channels, for the keys whose channels differ.
  std::map<std::string, BaselineValue> derived;
  if (!rederive.empty()) {
    std::map<std::string, ChannelSet> only;
    for (const std::string& key : rederive) only[key] = compared[key];
    std::vector<Fingerprint> restricted;
    for (const std::vector<ChannelValue>& m : members)
      restricted.push_back(CombineChannels(Over(m, only)));
    for (const BaselineValue& v : BuildBaseline(restricted, options).values) derived[v.key] = v;
  }
  out.matched.members = baseline.members;
  for (const BaselineValue& b : baseline.values) {
    if (!compared.count(b.key)) continue;
    const auto d = derived.find(b.key);
    out.matched.values.push_back(d == derived.end() ? b : d->second);
  }
  out.session = CombineChannels(Over(session, compared));
  for (const FingerprintValue& v : out.session.values) {
    const auto m = std::find_if(out.matched.values.begin(), out.matched.values.end(),
                                [&](const BaselineValue& b) { return b.key == v.key; });
    const auto b = std::find_if(baseline.values.begin(), baseline.values.end(),
                                [&](const BaselineValue& x) { return x.key == v.key; });
    // The same standardised deviation r = (ln v - m) / s against the baseline's own m and s,
    // and the session's own error beyond the members' (q = (se^2 - w^2) / s^2) the same in
    // units of s: its log_se on the baseline's scale is sqrt(w^2 + q s^2).
    const double r = (std::log(v.value) - m->mean_log) / m->sd_log;
    double log_se = v.log_se;
    if (m->within_log_se > 0 && b->within_log_se > 0) {
      const double q = std::max(0.0, v.log_se * v.log_se - m->within_log_se * m->within_log_se) /
                       (m->sd_log * m->sd_log);
      log_se = std::sqrt(b->within_log_se * b->within_log_se + q * b->sd_log * b->sd_log);
    }
    out.on_scale.values.push_back({v.key, std::exp(b->mean_log + r * b->sd_log), log_se, v.tau_s});
  }
  return out;
}

void ShowMatchedValues(const ChannelMatch& match, RoomCheck* check) {
  for (CheckedValue& c : check->values) {
    const auto s = std::find_if(match.session.values.begin(), match.session.values.end(),
                                [&](const FingerprintValue& v) { return v.key == c.key; });
    const auto m = std::find_if(match.matched.values.begin(), match.matched.values.end(),
                                [&](const BaselineValue& v) { return v.key == c.key; });
    if (s == match.session.values.end() || m == match.matched.values.end()) continue;
    c.value = s->value;
    c.ratio = std::exp(std::log(s->value) - m->mean_log);
    // The band against the matched reference: r is the same on both scales, so the session's
    // own value is above band_high exactly when its t is above alert_t.
    const double sd_t = m->sd_log * std::sqrt(1 + 1.0 / match.matched.members);
    c.baseline_geomean = std::exp(m->mean_log);
    c.band_low = c.baseline_geomean * std::exp(-check->alert_t * sd_t);
    c.band_high = c.baseline_geomean * std::exp(check->alert_t * sd_t);
  }
}

}  // namespace mocapnoise
