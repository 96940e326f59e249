#pragma once
// Text from a client (file names, labels, messages quoting a file) on its way to a log line or
// a terminal: control characters are written as escapes, so a name cannot forge a log line
// or send terminal control sequences.

#include <string>
#include <string_view>

namespace mocapnoise::report {

// Bytes below 0x20 and DEL as \n, \r, \t or \xHH, a backslash as \\ (so the escaping can be
// told apart from the text), and the UTF-8 C1 controls, line separators and bidirectional
// marks as \u{XXXX}; all other text, UTF-8 included, unchanged.
std::string Escaped(std::string_view text);

}  // namespace mocapnoise::report
