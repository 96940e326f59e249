#include "plot/plot_text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace mocapnoise::cli::plot {

std::string XmlEscaped(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '\'':
        out += "&apos;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Superscript(int n) {
  static const char* const digits[] = {"⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"};
  const std::string plain = std::to_string(std::abs(n));
  std::string out = n < 0 ? "⁻" : "";
  for (char c : plain) out += digits[c - '0'];
  return out;
}

std::string DecadeLabel(int decade) { return "10" + Superscript(decade); }

std::string FormatValue(double v, int significant) {
  if (!std::isfinite(v)) return "–";
  if (v == 0) return "0";
  const int digits = significant < 1 ? 1 : significant;
  char buf[64];
  // The exponent after rounding to `digits` significant digits (9.96 -> 10 with 2 digits).
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  const int e = std::atoi(std::strchr(buf, 'e') + 1);
  if (e >= -3 && e < 3) {
    std::snprintf(buf, sizeof buf, "%.*f", std::max(0, digits - 1 - e), v);
    return buf;
  }
  std::string mantissa(buf, std::strchr(buf, 'e'));
  return mantissa + "×" + DecadeLabel(e);
}

std::string TrimmedValue(double v, int significant) {
  std::string s = FormatValue(v, significant);
  const size_t times = s.find("×");
  std::string mantissa = s.substr(0, times),
              rest = times == std::string::npos ? "" : s.substr(times);
  if (mantissa.find('.') != std::string::npos) {
    while (mantissa.back() == '0') mantissa.pop_back();
    if (mantissa.back() == '.') mantissa.pop_back();
  }
  return mantissa + rest;
}

std::string UnitPower(const std::string& unit, int p) {
  if (p == 1) return unit;
  // Searched as substrings: "·" is two bytes in UTF-8, and "°" shares its first byte.
  const bool compound =
      unit.find_first_of("/* ") != std::string::npos || unit.find("·") != std::string::npos;
  return (compound ? "(" + unit + ")" : unit) + Superscript(p);
}

std::string WithTime(const std::string& unit, int p, const std::string& time_part) {
  if (unit.empty()) {
    if (time_part.empty()) return "";
    if (time_part[0] == '/') return "1" + time_part;
    return time_part.substr(time_part.find('s'));  // "·s²" -> "s²"
  }
  return UnitPower(unit, p) + time_part;
}

std::string FileName(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace mocapnoise::cli::plot
