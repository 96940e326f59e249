// The web interface's query reading (server/web/web_query.h): a label filter `label=key=value`
// keeps its key whether the '=' inside is written literally or as %3D (outside tester, issue 14
// part 3), and every value survives percent-encoding, however it is spelled.

#include "web/web_query.h"

#include <gtest/gtest.h>

#include <cctype>
#include <random>
#include <string>
#include <vector>

namespace mocapnoise::server::web {
namespace {

using Values = std::vector<std::string>;

TEST(WebQuery, ALabelFilterKeepsItsKeyWithALiteralOrAnEncodedEquals) {
  EXPECT_EQ(QueryValues("/api/jobs?label=site=lab1", "label"), Values{"site=lab1"});
  EXPECT_EQ(QueryValues("/api/jobs?label=site%3Dlab1", "label"), Values{"site=lab1"});
  EXPECT_EQ(QueryValues("/api/jobs?label=site%3dlab1", "label"), Values{"site=lab1"});
  EXPECT_EQ(QueryValues("/api/study?label=a=b&by=cameras&label=c=d=e", "label"),
            (Values{"a=b", "c=d=e"}));
  EXPECT_EQ(QueryValues("/api/study?label=a=b&by=cameras", "by"), Values{"cameras"});
  EXPECT_EQ(QueryValues("/api/jobs", "label"), Values{});
  EXPECT_EQ(QueryValues("/api/jobs?labels=x=1&xlabel=y", "label"), Values{});
  EXPECT_EQ(QueryValues("/api/jobs?label&label=", "label"), (Values{"", ""}));
  EXPECT_EQ(QueryValues("/api/jobs?label=a+b%2Bc#label=frag", "label"), Values{"a b+c"});
}

TEST(WebQuery, APercentWithoutTwoHexDigitsStaysAsItIs) {
  EXPECT_EQ(UrlDecoded("100%"), "100%");
  EXPECT_EQ(UrlDecoded("%4"), "%4");
  EXPECT_EQ(UrlDecoded("%zz%41"), "%zzA");
  EXPECT_EQ(UrlDecoded("%e2%80%ae"), "\xe2\x80\xae");
}

// Any bytes, percent-encoded as a browser's encodeURIComponent would (every byte but the
// unreserved ones) or with only the delimiters encoded, read back as they were.
TEST(WebQuery, EveryValueSurvivesEncodingForManySeeds) {
  const std::string alphabet = "ab=&+%# ?/\"<>\x01\xc3\xa9\x7f";
  auto encode = [](const std::string& s, bool all) {
    static const char* hex = "0123456789ABCDEF";
    std::string out;
    for (unsigned char c : s) {
      const bool unreserved = std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~';
      const bool delimiter = c == '&' || c == '%' || c == '+' || c == '#' || c < 0x21 || c > 0x7e;
      if (unreserved || (!all && !delimiter)) {
        out += static_cast<char>(c);
      } else {
        out += '%';
        out += hex[c >> 4];
        out += hex[c & 15];
      }
    }
    return out;
  };
  for (unsigned seed = 1; seed <= 500; ++seed) {
    std::mt19937 rng(seed);
    Values want;
    std::string target = "/api/jobs?";
    for (size_t n = rng() % 4 + 1, k = 0; k < n; ++k) {
      std::string v;
      for (size_t len = rng() % 12, i = 0; i < len; ++i) v += alphabet[rng() % alphabet.size()];
      want.push_back(v);
      target += std::string(k ? "&" : "") + "room=r&label=" + encode(v, rng() % 2 == 0);
    }
    EXPECT_EQ(QueryValues(target, "label"), want) << target;
  }
}

}  // namespace

TEST(WebQuery, LoopbackHostNamesAreCaseInsensitive) {
  for (const char* h : {"localhost", "LOCALHOST", "LocalHost:8080", "127.0.0.1", "127.0.0.1:80",
                        "[::1]", "[::1]:8080"}) {
    EXPECT_TRUE(IsLoopbackHost(h)) << h;
  }
  for (const char* h : {"", "evil.example", "localhost.evil.example", "LOCALHOST:", "localhost:8x",
                        "127.0.0.2", "[::2]", "localhostx"}) {
    EXPECT_FALSE(IsLoopbackHost(h)) << h;
  }
}

}  // namespace mocapnoise::server::web
