#include "check_output.h"

#include <cstdio>
#include <string>

#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

void PrintCheck(const v1::RoomCheck& c, std::ostream& out) {
  using report::Escaped;
  out << "check against baseline " << Escaped(c.baseline()) << ": " << c.verdict();
  if (!c.reason().empty()) out << ": " << Escaped(c.reason());
  out << "\n";
  for (const std::string& n : c.notes()) out << "  note: " << Escaped(n) << "\n";
  if (c.values().empty()) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, "  %-24s %12s %8s %8s %8s  %s\n", "value", "dev", "ratio", "t",
                "ewma_t", "verdict");
  out << buf;
  // A repeat moves no chart: its ewma_t is the chart as it stood (0 after a restart), not this
  // session's, so the column says so instead of showing a number beside the session's t.
  const bool repeat = !c.repeat_of().empty();
  for (const v1::CheckedValue& v : c.values()) {
    char ewma[32];
    std::snprintf(ewma, sizeof ewma, "%8.2f", v.ewma_t());
    std::snprintf(buf, sizeof buf, "  %-24s %12.4g %8.3f %8.2f %8s  %s\n", Escaped(v.key()).c_str(),
                  v.value(), v.ratio(), v.t(), repeat ? "-" : ewma, v.verdict().c_str());
    out << buf;
  }
  if (repeat) {
    out << "  ewma_t -: a repeat of " << Escaped(c.repeat_of())
        << " leaves the EWMA chart unchanged (the JSON's ewma_t is the chart as it stood)\n";
  }
  std::snprintf(buf, sizeof buf, "  alert above t %.2f, warn above %.2f (or below -%.2f)\n",
                c.alert_t(), c.warn_t(), c.warn_t());
  out << buf;
}

}  // namespace mocapnoise::cli
