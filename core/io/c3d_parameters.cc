#include "io/c3d_parameters.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "io/c3d_format.h"

namespace mocapnoise::c3d {
namespace {

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

bool IsNameChar(uint8_t c) { return c >= 0x20 && c < 0x7f; }  // printable ASCII

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  size_t nul = s.find('\0');
  if (nul != std::string::npos) s.resize(nul);
  return s;
}

std::string HexByte(uint8_t v) {
  const char* d = "0123456789ABCDEF";
  return std::string{d[v >> 4], d[v & 15]};
}

// The n-character group or parameter name at `off`, checked to be printable (a corrupt chain
// shows up as binary names first).
std::string ReadName(const C3dBytes& b, uint64_t off, int n) {
  std::string name = b.Chars(off, n);
  for (size_t i = 0; i < name.size(); ++i) {
    if (!IsNameChar(static_cast<uint8_t>(name[i]))) {
      throw InputError(b.name(), FilePosition::Byte(off + i),
                       "a group or parameter name of printable ASCII (the parameter chain is "
                       "corrupt here)",
                       "byte 0x" + HexByte(static_cast<uint8_t>(name[i])));
    }
  }
  return Upper(TrimRight(name));
}

}  // namespace

Parameter ParameterTable::ReadParameter(int group_id, std::string name, uint64_t body,
                                        uint64_t end) const {
  Parameter p;
  p.group_id = group_id;
  p.name = std::move(name);
  p.type = b_.I8(body);  // NOLINT(bugprone-signed-char-misuse): a signed byte by format
  if (p.type != kTypeChar && p.type != kTypeByte && p.type != kTypeInt16 && p.type != kTypeFloat) {
    throw InputError(b_.name(), FilePosition::Byte(body),
                     "parameter type -1, 1, 2 or 4 for " + p.name, std::to_string(p.type));
  }
  int ndims = b_.U8(body + 1);
  if (ndims > kMaxDimensions) {
    throw InputError(b_.name(), FilePosition::Byte(body + 1), "at most 7 dimensions for " + p.name,
                     std::to_string(ndims));
  }
  uint64_t count = 1;
  for (int d = 0; d < ndims; ++d) {
    p.dims.push_back(b_.U8(body + 2 + d));
    count *= p.dims.back();
  }
  p.data_offset = body + 2 + ndims;
  p.data_bytes = count * static_cast<uint64_t>(std::abs(p.type));
  if (p.data_offset > end || p.data_bytes > end - p.data_offset) {
    throw InputError(b_.name(), FilePosition::Byte(p.data_offset),
                     std::to_string(p.data_bytes) + " bytes of data for parameter " + p.name +
                         " inside the parameter section",
                     "the section ends at byte " + std::to_string(end));
  }
  return p;
}

uint64_t ParameterTable::Parse(uint64_t start, uint64_t end, std::vector<std::string>* warnings) {
  uint64_t pos = start + parameter_section::kFirstRecord;
  uint64_t records_end = pos;
  std::map<int, std::string> group_names;
  std::vector<Parameter> params;
  while (pos + 2 <= end) {
    int name_len = b_.I8(pos);  // NOLINT(bugprone-signed-char-misuse): < 0 = locked
    if (name_len == 0) break;
    int id = b_.I8(pos + 1);     // NOLINT(bugprone-signed-char-misuse): < 0 = a group
    int n = std::abs(name_len);  // negative: a locked parameter
    b_.Need(pos + 2, n + 2, "a parameter name and next-record offset");
    std::string name = ReadName(b_, pos + 2, n);
    if (id == 0) {
      throw InputError(b_.name(), FilePosition::Byte(pos + 1),
                       "a nonzero group id (negative) or parameter group (positive)", "0");
    }
    uint64_t off_pos = pos + 2 + n;
    uint16_t offset = b_.U16(off_pos);
    uint64_t body = off_pos + 2;
    if (id < 0) {
      group_names.emplace(-id, name);  // duplicate group ids: keep the first name
    } else {
      Parameter p = ReadParameter(id, name, body, end);
      records_end = std::max(records_end, p.data_offset + p.data_bytes);
      params.push_back(std::move(p));
    }
    records_end = std::max(records_end, body);
    if (offset == 0) break;
    uint64_t next = off_pos + offset;
    if (next >= end) {
      if (next > end) {
        warnings->push_back("parameter chain points past the parameter section at byte " +
                            std::to_string(off_pos) + "; stopped there");
      }
      break;
    }
    pos = next;
  }
  for (Parameter& p : params) {
    auto g = group_names.find(p.group_id);
    if (g == group_names.end()) continue;  // orphan parameter: no group to name it
    std::string key = g->second + ":" + p.name;
    table_.emplace(key, std::move(p));  // duplicates (two PROCESSING groups): keep first
  }
  return records_end;
}

const Parameter* ParameterTable::Find(const std::string& key) const {
  auto it = table_.find(key);
  return it == table_.end() ? nullptr : &it->second;
}

std::optional<double> ParameterTable::Number(const std::string& key, size_t i,
                                             bool unsigned_int) const {
  const Parameter* p = Find(key);
  if (!p || p->type == kTypeChar) return std::nullopt;
  uint64_t size = std::abs(p->type);
  if ((i + 1) * size > p->data_bytes) return std::nullopt;
  uint64_t off = p->data_offset + i * size;
  switch (p->type) {
    case kTypeByte:
      return unsigned_int ? double(b_.U8(off)) : double(b_.I8(off));
    case kTypeInt16:
      return unsigned_int ? double(b_.U16(off)) : double(b_.I16(off));
    default:
      return b_.F32(off);
  }
}

std::vector<std::string> ParameterTable::Strings(const std::string& key) const {
  std::vector<std::string> out;
  const Parameter* p = Find(key);
  if (!p || p->type != kTypeChar) return out;
  if (p->dims.empty()) {
    out.push_back(TrimRight(b_.Chars(p->data_offset, p->data_bytes)));
    return out;
  }
  uint64_t len = p->dims[0];
  if (len == 0) return out;
  uint64_t n = p->data_bytes / len;
  for (uint64_t i = 0; i < n; ++i)
    out.push_back(TrimRight(b_.Chars(p->data_offset + i * len, len)));
  return out;
}

}  // namespace mocapnoise::c3d
