#include "admin_token.h"

#include <openssl/crypto.h>
#include <strings.h>

#include <fstream>
#include <iterator>

#include "mocapnoise/api/digest.h"
#include "mocapnoise/error.h"

namespace mocapnoise::server {

AdminToken AdminToken::FromFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("admin_token_file: cannot read " + path);
  std::string token((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!token.empty() && token.back() == '\n') token.pop_back();
  if (!token.empty() && token.back() == '\r') token.pop_back();
  if (token.size() < kMinAdminTokenChars) {
    throw ConfigError("admin_token_file " + path + ": the token has " +
                      std::to_string(token.size()) + " characters, expected at least " +
                      std::to_string(kMinAdminTokenChars) + " (e.g. openssl rand -hex 32 > FILE)");
  }
  for (size_t i = 0; i < token.size(); ++i) {
    const auto ch = static_cast<unsigned char>(token[i]);
    if (ch <= ' ' || ch == 0x7f) {
      throw ConfigError("admin_token_file " + path + ": character " + std::to_string(i + 1) +
                        " of the token is a space or control character; expected one line of "
                        "printable characters");
    }
  }
  AdminToken t;
  t.sha256_ = api::Sha256Hex(token);
  return t;
}

bool AdminToken::Allows(const std::string& authorization) const {
  if (!required()) return true;
  constexpr size_t kScheme = 7;  // "Bearer "
  if (authorization.size() <= kScheme ||
      strncasecmp(authorization.c_str(), "Bearer ", kScheme) != 0) {
    return false;
  }
  const std::string given = api::Sha256Hex(std::string_view(authorization).substr(kScheme));
  return given.size() == sha256_.size() &&
         CRYPTO_memcmp(given.data(), sha256_.data(), given.size()) == 0;
}

}  // namespace mocapnoise::server
