// What of a baseline a session could not be compared with (mocapnoise/monitor.h,
// docs/method.md §13): the kinds and taus it has no value of, each said.

#include <set>

#include "mocapnoise/monitor.h"

namespace mocapnoise {

namespace {

std::string KindOfKey(const std::string& key) { return key.substr(0, key.rfind(' ')); }

// "x oadev@10s" -> "10 s", "x oadev@tau0" -> "tau0".
std::string TauOfKey(const std::string& key) {
  std::string tau = key.substr(key.rfind('@') + 1);
  if (tau == "tau0" || tau.empty() || tau.back() != 's') return tau;
  return tau.substr(0, tau.size() - 1) + " s";
}

}  // namespace

std::vector<std::string> NotComparedNotes(const Baseline& baseline, const Fingerprint& session) {
  std::set<std::string> keys, kinds;
  for (const FingerprintValue& v : session.values) {
    keys.insert(v.key);
    kinds.insert(KindOfKey(v.key));
  }
  std::vector<std::string> out;
  std::set<std::string> said;  // kinds already named
  for (const BaselineValue& b : baseline.values) {
    if (keys.count(b.key)) continue;
    const std::string kind = KindOfKey(b.key);
    if (!kinds.count(kind)) {
      if (said.insert(kind).second)
        out.push_back(kind + ": not compared: the job has no " + kind + " channel");
      continue;
    }
    out.push_back(b.key + ": not compared: the job's curve does not reach " + TauOfKey(b.key));
  }
  return out;
}

}  // namespace mocapnoise
