// The channels stage: a recording's markers and columns become named 1-D series.

#include "mocapnoise/channels.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

#include "mocapnoise/error.h"

namespace mocapnoise {
namespace {

const MarkerTrack* FindMarker(const Recording& rec, std::string_view label) {
  for (const MarkerTrack& m : rec.markers) {
    if (m.label == label) return &m;
  }
  return nullptr;
}

std::string KnownNames(const Recording& rec) {
  std::string s;
  for (const MarkerTrack& m : rec.markers) s += (s.empty() ? "" : ", ") + m.label;
  for (const SignalColumn& c : rec.columns) s += (s.empty() ? "" : ", ") + c.name;
  if (s.size() > 200) s = s.substr(0, 200) + "...";
  return s;
}

[[noreturn]] void UnknownChannel(const Recording& rec, const std::string& name,
                                 const std::string& why) {
  throw InputError(rec.path, FilePosition::None(),
                   "a channel LABEL.x|y|z, LABEL, dist(A,B) or a column name (" + why +
                       "; known: " + KnownNames(rec) + ")",
                   "'" + name + "'");
}

}  // namespace

std::vector<std::string> DefaultChannels(const Recording& rec) {
  std::vector<std::string> out;
  for (const MarkerTrack& m : rec.markers) {
    for (const char* axis : {".x", ".y", ".z"}) out.push_back(m.label + axis);
  }
  if (rec.markers.size() == 2) {
    out.push_back("dist(" + rec.markers[0].label + "," + rec.markers[1].label + ")");
  }
  for (const SignalColumn& c : rec.columns) out.push_back(c.name);
  return out;
}

namespace {
// A copy with room for one more element: PhaseData appends the extra phase point in place.
std::vector<double> CopyWithSlack(const std::vector<double>& v) {
  std::vector<double> out;
  out.reserve(v.size() + 1);
  out.assign(v.begin(), v.end());
  return out;
}
}  // namespace

std::vector<double> ExtractChannel(const Recording& rec, const std::string& name) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name) return CopyWithSlack(c.values);
  }
  if (name.starts_with("dist(") && name.ends_with(")")) {
    std::string inner = name.substr(5, name.size() - 6);
    size_t comma = inner.find(',');
    if (comma == std::string::npos) UnknownChannel(rec, name, "dist() takes two markers");
    auto trim = [](std::string s) {
      while (!s.empty() && s.front() == ' ') s.erase(s.begin());
      while (!s.empty() && s.back() == ' ') s.pop_back();
      return s;
    };
    const MarkerTrack* a = FindMarker(rec, trim(inner.substr(0, comma)));
    const MarkerTrack* b = FindMarker(rec, trim(inner.substr(comma + 1)));
    if (!a || !b) UnknownChannel(rec, name, "no such marker");
    // Euclidean distance (docs/method.md §1.5 item 3: differences, not sums).
    std::vector<double> d;
    d.reserve(rec.frames + 1);
    d.resize(rec.frames);
    for (size_t f = 0; f < rec.frames; ++f) {
      if (a->valid(f) && b->valid(f)) {
        d[f] = std::sqrt((a->x[f] - b->x[f]) * (a->x[f] - b->x[f]) +
                         (a->y[f] - b->y[f]) * (a->y[f] - b->y[f]) +
                         (a->z[f] - b->z[f]) * (a->z[f] - b->z[f]));
      } else {
        d[f] = std::numeric_limits<double>::quiet_NaN();
      }
    }
    return d;
  }
  size_t dot = name.rfind('.');
  if (dot != std::string::npos && dot + 2 == name.size()) {
    char axis = name.back();
    const MarkerTrack* m = FindMarker(rec, name.substr(0, dot));
    if (m && (axis == 'x' || axis == 'y' || axis == 'z')) {
      return CopyWithSlack(axis == 'x' ? m->x : axis == 'y' ? m->y : m->z);
    }
  }
  UnknownChannel(rec, name, "not found");
}

std::vector<double>* ChannelStorage(Recording& rec, const std::string& name) {
  for (SignalColumn& c : rec.columns) {
    if (c.name == name) return &c.values;
  }
  if (name.starts_with("dist(") && name.ends_with(")")) return nullptr;
  const size_t dot = name.rfind('.');
  if (dot == std::string::npos || dot + 2 != name.size()) return nullptr;
  const std::string_view label = std::string_view(name).substr(0, dot);
  for (MarkerTrack& m : rec.markers) {
    if (m.label != label) continue;
    switch (name.back()) {
      case 'x':
        return &m.x;
      case 'y':
        return &m.y;
      case 'z':
        return &m.z;
      default:
        return nullptr;
    }
  }
  return nullptr;
}

std::vector<uint8_t> AxesNeeded(const std::vector<std::string>& labels,
                                const std::vector<std::string>& requested) {
  if (requested.empty() || labels.size() == 2) return std::vector<uint8_t>(labels.size(), kAllAxes);
  auto trim = [](std::string_view s) {
    while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
    while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
    return s;
  };
  // (marker label, axes) pairs the channels read.
  std::vector<std::pair<std::string_view, uint8_t>> reads;
  for (const std::string& c : requested) {
    const std::string_view name = c;
    reads.emplace_back(name, kAllAxes);
    if (name.starts_with("dist(") && name.ends_with(")")) {
      const std::string_view inner = name.substr(5, name.size() - 6);
      const size_t comma = inner.find(',');
      if (comma == std::string_view::npos) continue;
      reads.emplace_back(trim(inner.substr(0, comma)), kAllAxes);
      reads.emplace_back(trim(inner.substr(comma + 1)), kAllAxes);
    } else if (const size_t dot = name.rfind('.');
               dot != std::string_view::npos && dot + 2 == name.size()) {
      const char axis = name.back();
      // Another letter names no axis; its marker is decoded whole, as ExtractChannel refuses it.
      reads.emplace_back(name.substr(0, dot), axis == 'x'   ? kAxisX
                                              : axis == 'y' ? kAxisY
                                              : axis == 'z' ? kAxisZ
                                                            : kAllAxes);
    }
  }
  std::vector<uint8_t> need(labels.size(), 0);
  for (size_t p = 0; p < labels.size(); ++p) {
    for (const auto& [label, axes] : reads) {
      if (label == labels[p]) need[p] |= axes;
    }
  }
  return need;
}

std::vector<bool> MarkersNeeded(const std::vector<std::string>& labels,
                                const std::vector<std::string>& requested) {
  const std::vector<uint8_t> axes = AxesNeeded(labels, requested);
  std::vector<bool> need(axes.size());
  for (size_t p = 0; p < axes.size(); ++p) need[p] = axes[p] != 0;
  return need;
}

std::vector<std::string> ResolveChannels(const Recording& rec,
                                         const std::vector<std::string>& requested) {
  std::vector<std::string> names =
      requested.empty() ? DefaultChannels(rec) : std::vector<std::string>{};
  for (const std::string& c : requested) {
    // "LABEL" alone means its three axes.
    if (FindMarker(rec, c)) {
      for (const char* axis : {".x", ".y", ".z"}) names.push_back(c + axis);
    } else {
      names.push_back(c);
    }
  }
  return names;
}

}  // namespace mocapnoise
