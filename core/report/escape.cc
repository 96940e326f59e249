#include "mocapnoise/report/escape.h"

#include <cstdio>

namespace mocapnoise::report {

namespace {

// The code point of an escaped UTF-8 sequence at text[i] (its length in *len), or 0: C1
// controls (U+0080..U+009F, CSI among them), line and paragraph separators, and the
// bidirectional and invisible marks that make a name display as another (U+200E/F,
// U+202A..U+202E, U+2066..U+2069, U+061C).
unsigned EscapedCodePoint(std::string_view text, size_t i, size_t* len) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(text[i + k]); };
  if (i + 1 < text.size() && b(0) == 0xc2 && b(1) >= 0x80 && b(1) <= 0x9f) {
    *len = 2;
    return b(1);
  }
  if (i + 1 < text.size() && b(0) == 0xd8 && b(1) == 0x9c) {
    *len = 2;
    return 0x061c;
  }
  if (i + 2 < text.size() && b(0) == 0xe2 && (b(1) == 0x80 || b(1) == 0x81)) {
    const unsigned cp = 0x2000 + ((b(1) & 0x3f) << 6) + (b(2) & 0x3f);
    if (cp == 0x200e || cp == 0x200f || (cp >= 0x2028 && cp <= 0x202e) ||
        (cp >= 0x2066 && cp <= 0x2069)) {
      *len = 3;
      return cp;
    }
  }
  return 0;
}

}  // namespace

std::string Escaped(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  constexpr char kHex[] = "0123456789abcdef";
  for (size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x80) {
      size_t len = 0;
      if (const unsigned cp = EscapedCodePoint(text, i, &len)) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "\\u{%04x}", cp);
        out += buf;
        i += len - 1;
      } else {
        out.push_back(text[i]);
      }
      continue;
    }
    if (c >= 0x20 && c != 0x7f && c != '\\') {
      out.push_back(text[i]);
      continue;
    }
    out.push_back('\\');
    switch (c) {
      case '\\':
        out.push_back('\\');
        break;
      case '\n':
        out.push_back('n');
        break;
      case '\r':
        out.push_back('r');
        break;
      case '\t':
        out.push_back('t');
        break;
      default:
        out.push_back('x');
        out.push_back(kHex[c >> 4]);
        out.push_back(kHex[c & 15]);
    }
  }
  return out;
}

}  // namespace mocapnoise::report
