#pragma once
// Whether a HOST:PORT names this machine, for the server's "plaintext only on loopback" rule and
// the CLI's "a token travels in plaintext only to this machine" rule: one predicate for both.

#include <cstdint>
#include <optional>
#include <string>

namespace mocapnoise::api {

// True for "localhost:P", "[::1]:P" and a literal IPv4 address in 127.0.0.0/8 ("127.0.0.1:P").
// Host names are not resolved: "127.example.org:P" is false, because a name may resolve to any
// address. No port (no ':') is false.
bool IsLoopbackAddress(const std::string& host_port);

// The PORT of HOST:PORT: the decimal digits after the last ':' as a number, unbounded (a port
// of 99999 is returned as 99999, for the caller to refuse: gRPC would wrap it to 34463), or
// nullopt when there is no ':' or anything but 1 to 9 digits follows it.
std::optional<uint32_t> PortOf(const std::string& host_port);

}  // namespace mocapnoise::api
