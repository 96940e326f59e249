// report::Escaped: what reaches a log line or a terminal from a client's text.

#include "mocapnoise/report/escape.h"

#include <gtest/gtest.h>

#include <string>

namespace mocapnoise::report {
namespace {

TEST(Escaped, PlainTextAndUtf8AreUnchanged) {
  EXPECT_EQ(Escaped("static_2 markers.c3d"), "static_2 markers.c3d");
  EXPECT_EQ(Escaped("Läufer_Übung_测试.c3d"), "Läufer_Übung_测试.c3d");
  EXPECT_EQ(Escaped(""), "");
}

TEST(Escaped, ControlBytesBecomeEscapes) {
  EXPECT_EQ(Escaped("a\nFAKE LOG LINE"), "a\\nFAKE LOG LINE");
  EXPECT_EQ(Escaped("\x1b[31mred"), "\\x1b[31mred");
  EXPECT_EQ(Escaped(std::string("\0\r\t\x7f", 4)), "\\x00\\r\\t\\x7f");
  EXPECT_EQ(Escaped("back\\slash"), "back\\\\slash") << "escapes stay unambiguous";
}

TEST(Escaped, C1ControlsSeparatorsAndBidiMarksBecomeCodePoints) {
  EXPECT_EQ(Escaped("\xc2\x9b"
                    "2J"),
            "\\u{009b}2J");  // 8-bit CSI
  EXPECT_EQ(Escaped("a\xe2\x80\xa8"
                    "b"),
            "a\\u{2028}b");
  EXPECT_EQ(Escaped("bidi\xe2\x80\xaegpj.c3d"), "bidi\\u{202e}gpj.c3d");
  EXPECT_EQ(Escaped("\xe2\x81\xa6x\xe2\x81\xa9"), "\\u{2066}x\\u{2069}");
  EXPECT_EQ(Escaped("\xe2\x80\x8f"), "\\u{200f}");
  EXPECT_EQ(Escaped("\xe2\x80\x94"), "\xe2\x80\x94") << "an em dash is text";
}

TEST(Escaped, OutputHasNoControlCharacterWhateverTheInput) {
  // Every byte value alone and after each UTF-8 lead byte: no C0 byte or DEL survives.
  for (int lead = 0; lead < 256; ++lead) {
    for (int b = 0; b < 256; ++b) {
      std::string in = {static_cast<char>(lead), static_cast<char>(b)};
      for (char c : Escaped(in)) {
        const auto u = static_cast<unsigned char>(c);
        ASSERT_TRUE(u >= 0x20 && u != 0x7f) << "input " << lead << "," << b;
      }
    }
  }
}

}  // namespace
}  // namespace mocapnoise::report
