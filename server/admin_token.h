#pragma once
// The bearer token of the admin HTTP port (`--admin-token-file FILE`): with it, /metrics
// answers only requests with `Authorization: Bearer TOKEN` (Prometheus: `authorization:
// credentials_file:` in its scrape config reads the same file). /healthz and /readyz stay open:
// they reveal nothing but "up" and "ready".

#include <string>

namespace mocapnoise::server {

// Shortest token accepted: 16 characters (a guessable token would be no protection).
inline constexpr size_t kMinAdminTokenChars = 16;

class AdminToken {
 public:
  AdminToken() = default;  // no token: every request is let through
  // Reads the token from `path`: the file's text with one trailing newline (or CRLF) removed,
  // as Prometheus reads credentials_file. Throws ConfigError naming the file when it cannot
  // be read, the token is shorter than kMinAdminTokenChars, or holds a space or control
  // character (it would not survive an HTTP header).
  static AdminToken FromFile(const std::string& path);

  bool required() const { return !sha256_.empty(); }
  // Whether an Authorization header value lets the request through: always without a token,
  // else exactly "Bearer TOKEN" (the scheme case-insensitive, RFC 6750 section 2.1). Compares
  // SHA-256 digests in constant time, so the time taken tells nothing of the token.
  bool Allows(const std::string& authorization) const;

 private:
  std::string sha256_;  // hex digest of the token; empty: none required
};

}  // namespace mocapnoise::server
