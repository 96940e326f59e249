#include "mocapnoise/api/check_json.h"

#include <string>
#include <vector>

#include "mocapnoise/api/timestamp.h"

namespace mocapnoise::api {

using nlohmann::json;

bool HasCheck(const v1::RoomCheck& c) { return !c.verdict().empty(); }

json CheckJson(const v1::RoomCheck& c) {
  json values = json::array();
  for (const v1::CheckedValue& v : c.values()) {
    values.push_back({{"key", v.key()},
                      {"value_mm", v.value()},
                      {"ratio", v.ratio()},
                      {"t", v.t()},
                      {"ewma_t", v.ewma_t()},
                      {"verdict", v.verdict()},
                      {"tau_s", v.tau_s()},
                      {"kind", v.kind()},
                      {"estimator", v.estimator()},
                      {"baseline_geomean_mm", v.baseline_geomean()},
                      {"band_low_mm", v.band_low()},
                      {"band_high_mm", v.band_high()}});
  }
  return {{"verdict", c.verdict()},
          {"reason", c.reason()},
          {"baseline", c.baseline()},
          {"alert_t", c.alert_t()},
          {"warn_t", c.warn_t()},
          {"values", values},
          {"check_time", api::IsoUtc(c.check_time())},
          {"recording_sha256", c.recording_sha256()},
          {"repeat_of", c.repeat_of().empty() ? json(nullptr) : json(c.repeat_of())},
          {"notes", std::vector<std::string>(c.notes().begin(), c.notes().end())}};
}

}  // namespace mocapnoise::api
