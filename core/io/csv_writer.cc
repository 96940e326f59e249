// Vicon Nexus "Trajectories" CSV writer (the layout ReadCsv reads, docs/c3d-format.md §9).

#include <cmath>
#include <cstdio>
#include <fstream>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {

void WriteViconCsv(const Recording& rec, const std::string& path) {
  if (rec.markers.empty()) throw SpecError("WriteViconCsv: no markers to write");
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw Error("cannot write " + path);
  out << "Trajectories\n" << rec.rate_hz << "\n,";
  for (const MarkerTrack& m : rec.markers) out << ",Sim:" << m.label << ",,";
  out << "\nFrame,Sub Frame";
  for (size_t i = 0; i < rec.markers.size(); ++i) out << ",X,Y,Z";
  out << "\n,";
  for (size_t i = 0; i < rec.markers.size(); ++i)
    out << "," << rec.unit << "," << rec.unit << "," << rec.unit;
  out << "\n";
  char buf[64];
  std::string line;
  for (size_t f = 0; f < rec.frames; ++f) {
    line = std::to_string(rec.first_frame_number + f) + ",0";
    for (const MarkerTrack& m : rec.markers) {
      if (!m.valid(f)) {
        line += ",,,";
        continue;
      }
      for (double v : {m.x[f], m.y[f], m.z[f]}) {
        std::snprintf(buf, sizeof buf, ",%.6f", v);
        line += buf;
      }
    }
    line += '\n';
    out << line;
  }
  if (!out) throw Error("write error on " + path);
}

}  // namespace mocapnoise
