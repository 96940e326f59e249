#pragma once
// The headers on every response of the web interface. The CSP allows scripts, styles and
// fetches from this server only: no inline script or style, nothing from elsewhere, and no
// framing (clickjacking); the page draws its plots with DOM calls, never innerHTML.

#include <string>
#include <utility>
#include <vector>

namespace mocapnoise::server::web {

inline constexpr char kContentSecurityPolicy[] =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "connect-src 'self'; form-action 'self'; base-uri 'none'; frame-ancestors 'none'";

// Over TLS a browser is also told to use https for this host for a year (HSTS): a later
// plaintext link or typed http:// address cannot strip TLS. Without TLS the header would be
// ignored by browsers (RFC 6797 §8.1) and is not sent.
inline std::vector<std::pair<std::string, std::string>> SecurityHeaders(bool tls) {
  std::vector<std::pair<std::string, std::string>> headers = {
      {"Content-Security-Policy", kContentSecurityPolicy},
      {"X-Content-Type-Options", "nosniff"},
      {"X-Frame-Options", "DENY"},
      {"Referrer-Policy", "no-referrer"},
      {"Cache-Control", "no-store"}};
  if (tls) headers.emplace_back("Strict-Transport-Security", "max-age=31536000");
  return headers;
}

}  // namespace mocapnoise::server::web
