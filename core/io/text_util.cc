#include "io/text_util.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

namespace mocapnoise::io_internal {

std::string_view DropByteOrderMark(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  return text;
}

std::vector<std::string_view> SplitLines(std::string_view text) {
  text = DropByteOrderMark(text);
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<std::string_view> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    size_t end = line.find(delimiter, start);
    if (end == std::string_view::npos) {
      fields.push_back(line.substr(start));
      break;
    }
    fields.push_back(line.substr(start, end - start));
    start = end + 1;
  }
  return fields;
}

std::optional<std::vector<std::string>> SplitQuotedFields(std::string_view line, char delimiter,
                                                          uint64_t* bad_column) {
  std::vector<std::string> fields;
  size_t i = 0;
  for (;;) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::string field;
    if (i < line.size() && line[i] == '"') {
      const size_t open = i++;
      for (;;) {
        if (i >= line.size()) {
          *bad_column = open + 1;
          return std::nullopt;
        }
        if (line[i] == '"' && i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          i += 2;
        } else if (line[i] == '"') {
          ++i;
          break;
        } else {
          field += line[i++];
        }
      }
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i < line.size() && line[i] != delimiter) {
        *bad_column = i + 1;
        return std::nullopt;
      }
    } else {
      const size_t end = std::min(line.find(delimiter, i), line.size());
      field = std::string(line.substr(i, end - i));
      i = end;
    }
    fields.push_back(std::move(field));
    if (i >= line.size()) return fields;
    ++i;  // the delimiter
  }
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string Lower(std::string_view s) {
  std::string out;
  for (char c : s) out.push_back(char(std::tolower(static_cast<unsigned char>(c))));
  return out;
}

bool StartsWithNoCase(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[i])) !=
        std::tolower(static_cast<unsigned char>(prefix[i]))) {
      return false;
    }
  }
  return true;
}

bool IsBlank(std::string_view line, char delimiter) {
  for (char c : line) {
    if (c != delimiter && !std::isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

std::optional<double> ParseNumber(std::string_view field) {
  field = Trim(field);
  if (field.empty()) return std::nullopt;
  if (field.front() == '+') field.remove_prefix(1);
  double v;
  auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
  if (ec == std::errc() && ptr == field.data() + field.size()) {
    if (std::isfinite(v)) return v;
    if (std::isnan(v)) return std::numeric_limits<double>::quiet_NaN();
    return std::nullopt;  // infinities are not data
  }
  if (field.size() <= 4) {
    std::string lower = Lower(field);
    if (lower == "nan" || lower == "-nan") return std::numeric_limits<double>::quiet_NaN();
  }
  return std::nullopt;
}

uint64_t ColumnOfField(std::string_view line, char delimiter, size_t index) {
  uint64_t col = 1;
  for (size_t i = 0, f = 0; i < line.size() && f < index; ++i, ++col) {
    if (line[i] == delimiter) ++f;
  }
  return col;
}

std::string Quote(std::string_view s, size_t max_chars) {
  std::string out = "\"";
  for (char c : s.substr(0, max_chars)) {
    out += (std::isprint(static_cast<unsigned char>(c)) ? c : '?');
  }
  if (s.size() > max_chars) out += "...";
  return out + "\"";
}

std::optional<double> Cell(const std::string& name, std::string_view line, char delim,
                           const std::vector<std::string_view>& fields, size_t i, size_t line_no) {
  if (i >= fields.size()) return std::nullopt;
  std::string_view f = Trim(fields[i]);
  if (f.empty()) return std::nullopt;
  auto v = ParseNumber(f);
  if (!v) {
    throw InputError(name, FilePosition::Line(line_no, ColumnOfField(line, delim, i)),
                     "a number or an empty cell", Quote(f));
  }
  return v;
}

void CheckRate(const std::string& name, double rate, FilePosition pos) {
  if (!std::isfinite(rate) || rate <= 0) {
    throw InputError(name, pos, "a positive sample rate in Hz", std::to_string(rate));
  }
}

}  // namespace mocapnoise::io_internal
