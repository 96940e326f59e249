#pragma once
// Small helpers shared by the text readers (internal to core/io).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/error.h"

namespace mocapnoise::io_internal {

// Drops a leading UTF-8 byte-order mark.
std::string_view DropByteOrderMark(std::string_view text);

// Splits text into lines (LF or CRLF), dropping a UTF-8 byte-order mark. Line i of the result
// is line i+1 of the file.
std::vector<std::string_view> SplitLines(std::string_view text);

// Splits on one delimiter character; keeps empty fields.
std::vector<std::string_view> SplitFields(std::string_view line, char delimiter);

// Splits a header row as RFC 4180 quotes it: a field may be quoted ("pos,a [mm]"), with ""
// for a quote inside; white space around a quoted field is dropped. Returns nullopt and sets
// *bad_column (1-based) at an unterminated quote or text after a closing quote.
std::optional<std::vector<std::string>> SplitQuotedFields(std::string_view line, char delimiter,
                                                          uint64_t* bad_column);

std::string_view Trim(std::string_view s);

// ASCII lower case (header names, file extensions).
std::string Lower(std::string_view s);

bool StartsWithNoCase(std::string_view s, std::string_view prefix);

// True when the line holds only delimiters and white space.
bool IsBlank(std::string_view line, char delimiter);

// Parses a whole field as a finite or NaN double ("nan", "NaN" accepted); nullopt otherwise.
std::optional<double> ParseNumber(std::string_view field);

// 1-based column of field `index` in a delimited line, for error positions.
uint64_t ColumnOfField(std::string_view line, char delimiter, size_t index);

std::string Quote(std::string_view s, size_t max_chars = 40);

// Field i of a row as a number, or nullopt when it is missing or empty (an occlusion);
// anything else throws InputError at its line and column.
std::optional<double> Cell(const std::string& name, std::string_view line, char delim,
                           const std::vector<std::string_view>& fields, size_t i, size_t line_no);

// Throws InputError at `pos` unless `rate` is positive and finite.
void CheckRate(const std::string& name, double rate, FilePosition pos);

}  // namespace mocapnoise::io_internal
