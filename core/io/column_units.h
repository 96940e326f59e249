#pragma once
// Units named by a column header (internal to core/io): "Time (s)", "x [mm]", or a suffix
// after the last underscore ("gyro_x_dps" is in °/s, "temp_C" in °C, "t_s" in s).

#include <string>
#include <string_view>

namespace mocapnoise::io_internal {

struct HeaderUnit {
  std::string base;  // the header without its unit ("gyro_x", "Time")
  std::string unit;  // empty when the header names none
};

HeaderUnit UnitFromHeader(std::string_view header);

}  // namespace mocapnoise::io_internal
