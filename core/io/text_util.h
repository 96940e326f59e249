#pragma once
// Small helpers shared by the text readers (internal to core/io).

#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mocapnoise::io_internal {

// Splits text into lines (LF or CRLF), dropping a UTF-8 byte-order mark. Line i of the result
// is line i+1 of the file.
std::vector<std::string_view> SplitLines(std::string_view text);

// Splits on one delimiter character; keeps empty fields.
std::vector<std::string_view> SplitFields(std::string_view line, char delimiter);

std::string_view Trim(std::string_view s);

// Parses a whole field as a finite or NaN double ("nan", "NaN" accepted); nullopt otherwise.
std::optional<double> ParseNumber(std::string_view field);

// 1-based column of field `index` in a delimited line, for error positions.
uint64_t ColumnOfField(std::string_view line, char delimiter, size_t index);

std::string Quote(std::string_view s, size_t max_chars = 40);

}  // namespace mocapnoise::io_internal
