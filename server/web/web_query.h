#pragma once
// The query of a web request, read from the raw request target. A label filter is
// `label=key=value`: the first '=' ends the parameter's name, every later one is part of the
// value, so `?label=site=lab1` and `?label=site%3Dlab1` are the same filter (httplib's own
// parser keeps only the text after the last '=', which lost the key).

#include <string>
#include <string_view>
#include <vector>

namespace mocapnoise::server::web {

// `text` with %XX decoded and '+' as a space (application/x-www-form-urlencoded, as
// URLSearchParams writes it); a '%' not followed by two hex digits stays as it is.
std::string UrlDecoded(std::string_view text);

// The values of parameter `name` in the query of `target` ("/path?a=1&b=2"), in order,
// decoded; a parameter without '=' has the value "".
std::vector<std::string> QueryValues(std::string_view target, std::string_view name);

// Whether a Host header names this machine: localhost, 127.0.0.1 or [::1], with an optional
// numeric port. Host names are case-insensitive (RFC 3986 §3.2.2): LOCALHOST is localhost.
bool IsLoopbackHost(std::string_view host);

}  // namespace mocapnoise::server::web
