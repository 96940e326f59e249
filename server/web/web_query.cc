#include "web/web_query.h"

#include <algorithm>
#include <cctype>

namespace mocapnoise::server::web {

namespace {

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::string UrlDecoded(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '+') {
      out += ' ';
    } else if (c == '%' && i + 2 < text.size() && HexDigit(text[i + 1]) >= 0 &&
               HexDigit(text[i + 2]) >= 0) {
      out += static_cast<char>(HexDigit(text[i + 1]) * 16 + HexDigit(text[i + 2]));
      i += 2;
    } else {
      out += c;
    }
  }
  return out;
}

std::vector<std::string> QueryValues(std::string_view target, std::string_view name) {
  std::vector<std::string> values;
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return values;
  std::string_view query = target.substr(q + 1);
  if (const size_t hash = query.find('#'); hash != std::string_view::npos) {
    query = query.substr(0, hash);
  }
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view part = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const size_t eq = part.find('=');  // the first: the value may hold more
    if (UrlDecoded(part.substr(0, eq)) != name) continue;
    values.push_back(eq == std::string_view::npos ? "" : UrlDecoded(part.substr(eq + 1)));
  }
  return values;
}

bool IsLoopbackHost(std::string_view host) {
  std::string lower(host);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  std::string_view h = lower;
  if (h.starts_with("[::1]")) {
    h.remove_prefix(5);
  } else {
    const size_t colon = h.find(':');
    const std::string_view name = h.substr(0, colon);
    if (name != "localhost" && name != "127.0.0.1") return false;
    h.remove_prefix(name.size());
  }
  if (h.empty()) return true;
  if (h[0] != ':' || h.size() == 1) return false;
  return h.substr(1).find_first_not_of("0123456789") == std::string_view::npos;
}

}  // namespace mocapnoise::server::web
