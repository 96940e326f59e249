#pragma once
// Text of the SVG plots: XML escaping, decade tick labels (one style for every decade),
// values with a fixed number of significant digits, and units raised to powers.

#include <string>
#include <string_view>

namespace mocapnoise::cli::plot {

// Text and attribute values for XML: & < > ' " as entities.
std::string XmlEscaped(std::string_view text);

// An integer as Unicode superscript digits: -3 -> "⁻³".
std::string Superscript(int n);

// Every decade the same way: 10⁻³, 10⁰, 10⁴ (never 0.001 beside 1e4).
std::string DecadeLabel(int decade);

// `significant` digits; plain decimals from 0.001 to below 1000 ("0.020", "12", "5.3"),
// otherwise mantissa × 10ⁿ ("6.7×10⁻⁶").
std::string FormatValue(double v, int significant = 2);

// FormatValue without trailing zeros after the decimal point: 12 s, 0.5 Hz, 14.4 Hz.
std::string TrimmedValue(double v, int significant = 3);

// `unit` to the power p (p >= 1), in parentheses when the unit is compound: "mm²", "(°/s)²".
std::string UnitPower(const std::string& unit, int p);

// A unit power followed by a time part: "·s", "·s²", "/s", "/√s" or "" ("mm²·s", "mm/√s");
// a dimensionless unit ("") leaves the time part alone ("s", "1/s").
std::string WithTime(const std::string& unit, int p, const std::string& time_part);

// The last component of a path ("/a/b/c.c3d" -> "c.c3d"); the plot never shows directories.
std::string FileName(const std::string& path);

}  // namespace mocapnoise::cli::plot
