// The loopback rule that both programs apply (server: plaintext listen; CLI: token over
// plaintext). A name is never loopback, whatever it starts with.
#include "mocapnoise/api/loopback.h"

#include <gtest/gtest.h>

namespace mocapnoise::api {
namespace {

TEST(Loopback, LiteralLoopbackAddressesAre) {
  for (const char* a :
       {"127.0.0.1:50051", "127.1.2.3:1", "127.255.255.255:0", "localhost:50051", "[::1]:50051"}) {
    EXPECT_TRUE(IsLoopbackAddress(a)) << a;
  }
}

TEST(Loopback, NamesOtherAddressesAndMalformedOnesAreNot) {
  for (const char* a :
       {"127.evil.example:50051", "127.0.0.1.evil.example:1", "127.0.0.256:1", "127.0.0:1",
        "0127.0.0.1:1", "128.0.0.1:50051", "10.0.0.1:1", "0.0.0.0:50051", "[::]:50051",
        "[::ffff:127.0.0.1]:1", "localhost.example:1", "127.0.0.1", ":50051", "", "::1"}) {
    EXPECT_FALSE(IsLoopbackAddress(a)) << a;
  }
}

TEST(Loopback, PortOfIsTheNumberAfterTheLastColonUnbounded) {
  EXPECT_EQ(PortOf("127.0.0.1:50051"), 50051U);
  EXPECT_EQ(PortOf("[::1]:0"), 0U);
  EXPECT_EQ(PortOf("127.0.0.1:65535"), 65535U);
  // Above 65535 the number is kept as written (gRPC would wrap 99999 to 34463).
  EXPECT_EQ(PortOf("127.0.0.1:99999"), 99999U);
  EXPECT_EQ(PortOf("127.0.0.1:123456"), 123456U);
  for (const char* a : {"127.0.0.1", "127.0.0.1:", "127.0.0.1:80a", "127.0.0.1:-1", "127.0.0.1:+80",
                        "[::1]", "127.0.0.1:9999999999", ""}) {
    EXPECT_FALSE(PortOf(a).has_value()) << a;
  }
}

}  // namespace
}  // namespace mocapnoise::api
