#include "util/format.h"

#include <cstdio>

namespace mocapnoise::util {

std::string FormatNumber(const char* printf_format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, printf_format, value);  // NOLINT: the callers' literals
  return buf;
}

}  // namespace mocapnoise::util
