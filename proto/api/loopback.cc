#include "mocapnoise/api/loopback.h"

#include <arpa/inet.h>
#include <netinet/in.h>

namespace mocapnoise::api {

bool IsLoopbackAddress(const std::string& host_port) {
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos) return false;
  const std::string host = host_port.substr(0, colon);
  if (host == "localhost" || host == "[::1]") return true;
  // inet_pton alone takes only dotted-quad literals, but the digit check keeps the rule plain.
  in_addr a{};
  if (host.empty() || host.find_first_not_of("0123456789.") != std::string::npos ||
      inet_pton(AF_INET, host.c_str(), &a) != 1) {
    return false;
  }
  return (ntohl(a.s_addr) >> 24) == 127;
}

std::optional<uint32_t> PortOf(const std::string& host_port) {
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos) return std::nullopt;
  const std::string digits = host_port.substr(colon + 1);
  if (digits.empty() || digits.size() > 9 ||
      digits.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return static_cast<uint32_t>(std::stoul(digits));
}

}  // namespace mocapnoise::api
