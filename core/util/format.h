#pragma once
// A number in a message (errors, warnings, reasons), printf-formatted: "%.3g mm" and the like.

#include <string>

namespace mocapnoise::util {

// `printf_format` holds one floating-point conversion (and literal text, "%%" for a percent
// sign); the result is cut at 63 characters.
std::string FormatNumber(const char* printf_format, double value);

}  // namespace mocapnoise::util
