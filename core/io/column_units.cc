#include "io/column_units.h"

#include <utility>

#include "io/text_util.h"

namespace mocapnoise::io_internal {
namespace {

// Suffix (lower case) -> unit as printed. Only suffixes that are units in practice: a one-
// letter axis ("_x") or a word is no unit.
constexpr std::pair<const char*, const char*> kSuffixUnits[] = {
    {"dps", "°/s"},     {"degs", "°/s"}, {"deg", "°"},  {"rad", "rad"},  {"rads", "rad/s"},
    {"radps", "rad/s"}, {"g", "g"},      {"mg", "mg"},  {"c", "°C"},     {"degc", "°C"},
    {"k", "K"},         {"mm", "mm"},    {"cm", "cm"},  {"m", "m"},      {"ms2", "m/s²"},
    {"mps2", "m/s²"},   {"s", "s"},      {"ms", "ms"},  {"us", "µs"},    {"ns", "ns"},
    {"hz", "Hz"},       {"n", "N"},      {"nm", "N m"}, {"nmm", "N mm"}, {"v", "V"},
    {"mv", "mV"},       {"pa", "Pa"},    {"ut", "µT"},  {"w", "W"},
};

}  // namespace

HeaderUnit UnitFromHeader(std::string_view header) {
  const std::string_view h = Trim(header);
  // "Time (s)", "x [mm]": the text in a trailing bracket pair.
  if (!h.empty() && (h.back() == ')' || h.back() == ']')) {
    const char open = h.back() == ')' ? '(' : '[';
    const size_t at = h.rfind(open);
    if (at != std::string_view::npos && at > 0) {
      return {std::string(Trim(h.substr(0, at))),
              std::string(Trim(h.substr(at + 1, h.size() - at - 2)))};
    }
  }
  const size_t underscore = h.rfind('_');
  if (underscore != std::string_view::npos && underscore > 0 && underscore + 1 < h.size()) {
    const std::string suffix = Lower(h.substr(underscore + 1));
    for (const auto& [key, unit] : kSuffixUnits) {
      if (suffix == key) return {std::string(h.substr(0, underscore)), unit};
    }
  }
  return {std::string(h), ""};
}

}  // namespace mocapnoise::io_internal
