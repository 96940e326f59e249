// C3D reader and writer. Format facts: ../shared/refdata/c3d/FORMAT.md (c3d.org User Guide,
// cross-checked against ezc3d, BTK and py-c3d on the c3d.org samples).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {
namespace {

constexpr uint64_t kBlock = 512;

// Decodes the numbers of one file in its processor's byte order and float format, with every
// access bounds-checked against the buffer.
class C3dBytes {
 public:
  C3dBytes(std::span<const uint8_t> bytes, const std::string& name) : b_(bytes), name_(name) {}

  void set_processor(C3dProcessor p) { proc_ = p; }
  C3dProcessor processor() const { return proc_; }
  uint64_t size() const { return b_.size(); }
  const std::string& name() const { return name_; }

  void Need(uint64_t offset, uint64_t count, std::string_view what) const {
    if (offset > b_.size() || count > b_.size() - offset) {
      throw InputError(name_, FilePosition::Byte(offset),
                       std::string(what) + " (" + std::to_string(count) + " bytes)",
                       "end of file (file is " + std::to_string(b_.size()) + " bytes)");
    }
  }
  uint8_t U8(uint64_t off) const {
    Need(off, 1, "a byte");
    return b_[off];
  }
  int8_t I8(uint64_t off) const { return static_cast<int8_t>(U8(off)); }
  uint16_t U16(uint64_t off) const {
    Need(off, 2, "a 16-bit word");
    if (proc_ == C3dProcessor::kMips) return static_cast<uint16_t>(b_[off] << 8 | b_[off + 1]);
    return static_cast<uint16_t>(b_[off] | b_[off + 1] << 8);
  }
  int16_t I16(uint64_t off) const { return static_cast<int16_t>(U16(off)); }
  double F32(uint64_t off) const {
    Need(off, 4, "a 32-bit float");
    const uint8_t* p = b_.data() + off;
    if (proc_ == C3dProcessor::kDec) return DecodeVax(p);
    uint32_t bits =
        proc_ == C3dProcessor::kMips
            ? (uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3])
            : (uint32_t{p[3]} << 24 | uint32_t{p[2]} << 16 | uint32_t{p[1]} << 8 | p[0]);
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }
  std::string Chars(uint64_t off, uint64_t n) const {
    Need(off, n, "characters");
    return std::string(reinterpret_cast<const char*>(b_.data() + off), n);
  }

  // VAX F-float: two little-endian words, w0 = sign | exponent(8, bias 128) | fraction high 7,
  // w1 = fraction low 16; value = (0.5 + f/2^24) * 2^(e-128), zero when e == 0 (FORMAT.md §3).
  static double DecodeVax(const uint8_t* p) {
    uint32_t w0 = p[0] | p[1] << 8, w1 = p[2] | p[3] << 8;
    int e = (w0 >> 7) & 0xff;
    if (e == 0) return 0.0;
    double frac = static_cast<double>(((w0 & 0x7f) << 16) | w1) / 16777216.0;
    double v = std::ldexp(0.5 + frac, e - 128);  // mantissa 0.1fff... in binary
    return (w0 & 0x8000) ? -v : v;
  }

 private:
  std::span<const uint8_t> b_;
  const std::string& name_;
  C3dProcessor proc_ = C3dProcessor::kIntel;
};

struct Parameter {
  int group_id = 0;
  std::string name;
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  uint64_t data_offset = 0;
  uint64_t data_bytes = 0;
};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

bool IsNameChar(uint8_t c) { return c >= 0x20 && c < 0x7f; }  // printable ASCII

class ParameterTable {
 public:
  ParameterTable(const C3dBytes& b) : b_(b) {}

  // Walks the parameter records of [start, end). Stops at a zero name length, a zero next
  // offset or a pointer outside the section; every step moves strictly forward, so the walk
  // is bounded by the section size.
  // Returns the end of the last record read.
  uint64_t Parse(uint64_t start, uint64_t end, std::vector<std::string>* warnings) {
    uint64_t pos = start + 4;
    uint64_t records_end = pos;
    std::map<int, std::string> group_names;
    std::vector<Parameter> params;
    while (pos + 2 <= end) {
      int name_len = b_.I8(pos);
      if (name_len == 0) break;
      int id = b_.I8(pos + 1);
      int n = std::abs(name_len);
      b_.Need(pos + 2, n + 2, "a parameter name and next-record offset");
      std::string name = b_.Chars(pos + 2, n);
      for (size_t i = 0; i < name.size(); ++i) {
        if (!IsNameChar(static_cast<uint8_t>(name[i]))) {
          throw InputError(b_.name(), FilePosition::Byte(pos + 2 + i),
                           "a group or parameter name of printable ASCII (the parameter chain is "
                           "corrupt here)",
                           "byte 0x" + HexByte(static_cast<uint8_t>(name[i])));
        }
      }
      if (id == 0) {
        throw InputError(b_.name(), FilePosition::Byte(pos + 1),
                         "a nonzero group id (negative) or parameter group (positive)", "0");
      }
      name = Upper(TrimRight(name));
      uint64_t off_pos = pos + 2 + n;
      uint16_t offset = b_.U16(off_pos);
      uint64_t body = off_pos + 2;
      if (id < 0) {
        group_names.emplace(-id, name);  // duplicate group ids: keep the first name
      } else {
        Parameter p;
        p.group_id = id;
        p.name = name;
        p.type = b_.I8(body);
        if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4) {
          throw InputError(b_.name(), FilePosition::Byte(body),
                           "parameter type -1, 1, 2 or 4 for " + name, std::to_string(p.type));
        }
        int ndims = b_.U8(body + 1);
        if (ndims > 7) {
          throw InputError(b_.name(), FilePosition::Byte(body + 1),
                           "at most 7 dimensions for " + name, std::to_string(ndims));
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
                           std::to_string(p.data_bytes) + " bytes of data for parameter " + name +
                               " inside the parameter section",
                           "the section ends at byte " + std::to_string(end));
        }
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

  const Parameter* Find(const std::string& key) const {
    auto it = table_.find(key);
    return it == table_.end() ? nullptr : &it->second;
  }

  // Element i as a number. int16 is read unsigned when `unsigned_int` (counts, pointers).
  std::optional<double> Number(const std::string& key, size_t i = 0,
                               bool unsigned_int = true) const {
    const Parameter* p = Find(key);
    if (!p || p->type == -1) return std::nullopt;
    uint64_t size = std::abs(p->type);
    if ((i + 1) * size > p->data_bytes) return std::nullopt;
    uint64_t off = p->data_offset + i * size;
    switch (p->type) {
      case 1:
        return unsigned_int ? double(b_.U8(off)) : double(b_.I8(off));
      case 2:
        return unsigned_int ? double(b_.U16(off)) : double(b_.I16(off));
      default:
        return b_.F32(off);
    }
  }

  std::vector<std::string> Strings(const std::string& key) const {
    std::vector<std::string> out;
    const Parameter* p = Find(key);
    if (!p || p->type != -1) return out;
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

 private:
  static std::string TrimRight(std::string s) {
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    size_t nul = s.find('\0');
    if (nul != std::string::npos) s.resize(nul);
    return s;
  }
  static std::string HexByte(uint8_t v) {
    const char* d = "0123456789ABCDEF";
    return std::string{d[v >> 4], d[v & 15]};
  }

  const C3dBytes& b_;
  std::map<std::string, Parameter> table_;
};

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void MakeLabelsUnique(std::vector<MarkerTrack>& markers, std::vector<std::string>* warnings) {
  std::map<std::string, int> seen;
  for (size_t i = 0; i < markers.size(); ++i) {
    std::string& label = markers[i].label;
    if (label.empty()) {
      label = "P" + std::to_string(i + 1);
      warnings->push_back("point " + std::to_string(i) + " has a blank label; named " + label);
    }
    int& count = seen[label];
    if (++count > 1) {
      std::string unique = label + "#" + std::to_string(count);
      warnings->push_back("duplicate label " + label + " at point " + std::to_string(i) +
                          "; named " + unique);
      label = unique;
    }
  }
}

}  // namespace

Recording ReadC3d(std::span<const uint8_t> bytes, const std::string& name,
                  const ReadOptions& options) {
  C3dBytes b(bytes, name);
  Recording rec;
  rec.path = name;
  rec.format = "c3d";
  C3dInfo info;

  b.Need(0, kBlock, "a 512-byte C3D header block");
  int param_block = b.U8(0);
  if (b.U8(1) != 0x50) {
    throw InputError(name, FilePosition::Byte(1), "the C3D key byte 0x50 ('P')",
                     "0x" + std::to_string(b.U8(1)) + " (not a C3D file?)");
  }
  if (param_block < 2) {
    throw InputError(name, FilePosition::Byte(0), "a parameter-section block number >= 2",
                     std::to_string(param_block));
  }
  info.parameter_block = param_block;
  uint64_t param_start = (param_block - 1) * kBlock;
  b.Need(param_start, 4,
         "the parameter section header (header byte 0 points to block " +
             std::to_string(param_block) + ")");
  int proc_byte = b.U8(param_start + 3);
  switch (proc_byte) {
    case 84:
    case 1:
      info.processor = C3dProcessor::kIntel;
      break;
    case 85:
    case 2:
      info.processor = C3dProcessor::kDec;
      break;
    case 86:
    case 3:
      info.processor = C3dProcessor::kMips;
      break;
    default:
      throw InputError(name, FilePosition::Byte(param_start + 3),
                       "processor type 84 (Intel), 85 (DEC) or 86 (MIPS)",
                       std::to_string(proc_byte));
  }
  b.set_processor(info.processor);
  int param_blocks = b.U8(param_start + 2);
  uint64_t param_end = param_start + uint64_t(param_blocks) * kBlock;
  if (param_blocks == 0 || param_end > b.size()) {
    rec.warnings.push_back("parameter section size (" + std::to_string(param_blocks) +
                           " blocks) does not fit the file; reading to the end of the file");
    param_end = b.size();
  }
  ParameterTable params(b);
  const uint64_t records_end = params.Parse(param_start, param_end, &rec.warnings);

  // Header words, decoded now that the processor is known.
  uint32_t header_points = b.U16(2);
  uint32_t analog_total = b.U16(4);
  info.header_first_frame = b.U16(6);
  info.header_last_frame = b.U16(8);
  info.header_scale = b.F32(12);
  info.data_start_block = b.U16(16);
  info.analog_samples_per_frame = b.U16(18);
  double header_rate = b.F32(20);

  uint32_t points = header_points;
  if (auto used = params.Number("POINT:USED")) {
    if (uint32_t(*used) != header_points) {
      rec.warnings.push_back("POINT:USED " + Fmt(*used) + " differs from header word 2 (" +
                             std::to_string(header_points) + "); using POINT:USED");
    }
    points = uint32_t(*used);
  }
  if (points == 0) {
    throw InputError(name, FilePosition::Byte(2), "at least one 3D point per frame", "0 points");
  }

  if (!std::isfinite(info.header_scale) || info.header_scale == 0) {
    throw InputError(name, FilePosition::Byte(12),
                     "a nonzero finite 3D scale factor (its sign selects int16 or float storage)",
                     Fmt(info.header_scale));
  }
  info.storage = info.header_scale < 0 ? C3dStorage::kFloat : C3dStorage::kInt16;
  double scale = std::abs(info.header_scale);
  info.point_scale = info.header_scale;
  if (auto ps = params.Number("POINT:SCALE", 0, false)) {
    info.point_scale = *ps;
    if (std::isfinite(*ps) && *ps != 0) {
      if (std::abs(std::abs(*ps) - scale) > 1e-6 * scale) {
        rec.warnings.push_back("scale mismatch: header scale " + Fmt(info.header_scale) +
                               " differs from POINT:SCALE " + Fmt(*ps) +
                               "; coordinates use |POINT:SCALE|, storage follows the header sign");
      }
      scale = std::abs(*ps);
    }
  }

  if (auto ds = params.Number("POINT:DATA_START")) {
    if (int(*ds) != info.data_start_block) {
      rec.warnings.push_back("POINT:DATA_START " + Fmt(*ds) + " differs from header word 9 (" +
                             std::to_string(info.data_start_block) + "); using the header");
    }
  }
  uint64_t data_start = uint64_t(info.data_start_block) * kBlock;
  if (info.data_start_block < 2) {
    throw InputError(name, FilePosition::Byte(16), "a data-section block number >= 2",
                     std::to_string(info.data_start_block));
  }
  data_start = (uint64_t(info.data_start_block) - 1) * kBlock;
  if (data_start > param_start && data_start < records_end) {
    // The parameter records run into the data section: the chain or the header is corrupt.
    throw InputError(name, FilePosition::Byte(16),
                     "a data section that starts after the last parameter record (byte " +
                         std::to_string(records_end) + ")",
                     "data start block " + std::to_string(info.data_start_block) + " (byte " +
                         std::to_string(data_start) + ")");
  }
  if (data_start > b.size()) {
    throw InputError(name, FilePosition::Byte(16), "a data start block inside the file",
                     "block " + std::to_string(info.data_start_block) + " (byte " +
                         std::to_string(data_start) + ") past the end (" +
                         std::to_string(b.size()) + " bytes)");
  }

  double rate = header_rate;
  if (auto r = params.Number("POINT:RATE", 0, false)) rate = *r;
  if (options.rate_hz) rate = *options.rate_hz;
  if (!std::isfinite(rate) || rate <= 0) {
    throw InputError(name, FilePosition::Byte(20), "a positive 3D frame rate (POINT:RATE)",
                     Fmt(rate));
  }
  rec.rate_hz = rate;

  // Frame count (FORMAT.md §6): POINT:FRAMES by its type, TRIAL words past 65535.
  uint64_t frames = info.header_last_frame >= info.header_first_frame
                        ? uint64_t(info.header_last_frame) - info.header_first_frame + 1
                        : 0;
  uint64_t first_number = info.header_first_frame;
  if (auto f = params.Number("POINT:FRAMES")) frames = uint64_t(std::max(0.0, *f));
  if (frames == 65535 || info.header_last_frame == 65535) {
    auto s0 = params.Number("TRIAL:ACTUAL_START_FIELD", 0),
         s1 = params.Number("TRIAL:ACTUAL_START_FIELD", 1);
    auto e0 = params.Number("TRIAL:ACTUAL_END_FIELD", 0),
         e1 = params.Number("TRIAL:ACTUAL_END_FIELD", 1);
    if (s0 && s1 && e0 && e1) {
      uint64_t start = uint64_t(*s0) + (uint64_t(*s1) << 16);
      uint64_t stop = uint64_t(*e0) + (uint64_t(*e1) << 16);
      if (stop >= start) {
        frames = stop - start + 1;
        first_number = start;
      }
    } else if (auto lf = params.Number("POINT:LONG_FRAMES", 0, false)) {
      frames = uint64_t(std::max(0.0, *lf));
    }
  }
  const uint64_t word = info.storage == C3dStorage::kFloat ? 4 : 2;
  const uint64_t frame_bytes = uint64_t(points) * 4 * word + uint64_t(analog_total) * word;
  const uint64_t fit = (b.size() - data_start) / frame_bytes;
  if (frames > fit) {
    rec.warnings.push_back("file holds " + std::to_string(fit) + " complete frames but declares " +
                           std::to_string(frames) + "; reading " + std::to_string(fit));
    frames = fit;
  }
  if (frames > options.max_frames) {
    throw InputError(name, FilePosition::None(),
                     "at most " + std::to_string(options.max_frames) + " frames",
                     std::to_string(frames) + " frames");
  }
  if (frames == 0) {
    throw InputError(name, FilePosition::Byte(data_start), "at least one complete frame of data",
                     "none");
  }
  rec.frames = frames;
  rec.first_frame_number = first_number;

  if (auto au = params.Number("ANALOG:USED")) info.analog_channels = int(*au);
  if (auto ar = params.Number("ANALOG:RATE", 0, false)) info.analog_rate_hz = *ar;
  if (info.analog_channels == 0 && analog_total > 0 && info.analog_samples_per_frame > 0) {
    info.analog_channels = int(analog_total / info.analog_samples_per_frame);
  }
  if (info.analog_channels == 0) info.analog_rate_hz = 0;

  std::vector<std::string> labels = params.Strings("POINT:LABELS");
  for (int k = 2; labels.size() < points; ++k) {
    std::vector<std::string> more = params.Strings("POINT:LABELS" + std::to_string(k));
    if (more.empty()) break;
    labels.insert(labels.end(), more.begin(), more.end());
  }
  if (labels.size() < points) {
    rec.warnings.push_back("POINT:LABELS names " + std::to_string(labels.size()) + " of " +
                           std::to_string(points) + " points; the rest are named P<n>");
  }
  std::vector<std::string> units = params.Strings("POINT:UNITS");
  if (!units.empty() && !units[0].empty()) {
    rec.unit = units[0];
  } else {
    rec.warnings.push_back("POINT:UNITS is missing; assuming mm");
  }

  rec.markers.resize(points);
  for (uint32_t p = 0; p < points; ++p) {
    MarkerTrack& m = rec.markers[p];
    m.label = p < labels.size() ? labels[p] : std::string();
    m.x.resize(frames);
    m.y.resize(frames);
    m.z.resize(frames);
    m.flags.resize(frames);
    m.residual.resize(frames);
  }
  MakeLabelsUnique(rec.markers, &rec.warnings);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (uint64_t f = 0; f < frames; ++f) {
    uint64_t base = data_start + f * frame_bytes;
    for (uint32_t p = 0; p < points; ++p) {
      uint64_t off = base + uint64_t(p) * 4 * word;
      double x, y, z;
      int32_t w;
      bool w_ok = true;
      if (word == 2) {
        x = b.I16(off) * scale;
        y = b.I16(off + 2) * scale;
        z = b.I16(off + 4) * scale;
        w = b.I16(off + 6);
      } else {
        x = b.F32(off);
        y = b.F32(off + 4);
        z = b.F32(off + 8);
        double wf = b.F32(off + 12);
        w_ok = std::isfinite(wf) && wf > -32769 && wf < 32768;
        w = w_ok ? int32_t(std::lround(wf)) : -1;
        if (w > 32767) w = 32767;
      }
      MarkerTrack& m = rec.markers[p];
      bool valid = w_ok && w >= 0 && std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
      if (valid) {
        uint32_t residual_units = uint32_t(w) & 0xff;
        m.x[f] = x;
        m.y[f] = y;
        m.z[f] = z;
        m.residual[f] = float(residual_units * scale);
        m.flags[f] = kSampleValid | (residual_units == 0 ? kSampleModelled : 0);
        if (residual_units == 0) ++info.modelled_samples;
      } else {
        m.x[f] = m.y[f] = m.z[f] = nan;
        m.residual[f] = -1.0f;
        m.flags[f] = 0;
        ++info.invalid_samples;
      }
    }
  }
  rec.c3d = info;
  return rec;
}

// ---------------------------------------------------------------------------------------
// Writer

namespace {

class C3dEncoder {
 public:
  explicit C3dEncoder(C3dProcessor p) : proc_(p) {}
  std::vector<uint8_t>& bytes() { return out_; }

  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) {
    if (proc_ == C3dProcessor::kMips) {
      out_.push_back(uint8_t(v >> 8));
      out_.push_back(uint8_t(v));
    } else {
      out_.push_back(uint8_t(v));
      out_.push_back(uint8_t(v >> 8));
    }
  }
  void PutU16(size_t at, uint16_t v) {
    if (proc_ == C3dProcessor::kMips) {
      out_[at] = uint8_t(v >> 8);
      out_[at + 1] = uint8_t(v);
    } else {
      out_[at] = uint8_t(v);
      out_[at + 1] = uint8_t(v >> 8);
    }
  }
  void F32(double value) {
    uint8_t b[4];
    Float(value, b);
    out_.insert(out_.end(), b, b + 4);
  }
  void PutF32(size_t at, double value) { Float(value, &out_[at]); }
  void Chars(const std::string& s) { out_.insert(out_.end(), s.begin(), s.end()); }
  void PadTo(size_t multiple) {
    while (out_.size() % multiple) out_.push_back(0);
  }

 private:
  void Float(double value, uint8_t* b) const {
    float f = float(value);
    if (proc_ == C3dProcessor::kDec) {
      // Inverse of C3dBytes::DecodeVax.
      std::memset(b, 0, 4);
      if (f == 0) return;
      int e;
      double mant = std::frexp(double(std::abs(f)), &e);  // [0.5, 1)
      int ve = e + 128;
      if (ve < 1 || ve > 255) throw std::invalid_argument("value out of VAX F-float range");
      uint32_t frac = uint32_t(std::lround((mant - 0.5) * 2.0 * 8388608.0)) & 0x7fffff;
      uint16_t w0 = uint16_t((f < 0 ? 0x8000 : 0) | (ve << 7) | (frac >> 16));
      uint16_t w1 = uint16_t(frac & 0xffff);
      b[0] = uint8_t(w0);
      b[1] = uint8_t(w0 >> 8);
      b[2] = uint8_t(w1);
      b[3] = uint8_t(w1 >> 8);
      return;
    }
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    if (proc_ == C3dProcessor::kMips) {
      b[0] = uint8_t(bits >> 24);
      b[1] = uint8_t(bits >> 16);
      b[2] = uint8_t(bits >> 8);
      b[3] = uint8_t(bits);
    } else {
      b[0] = uint8_t(bits);
      b[1] = uint8_t(bits >> 8);
      b[2] = uint8_t(bits >> 16);
      b[3] = uint8_t(bits >> 24);
    }
  }

  C3dProcessor proc_;
  std::vector<uint8_t> out_;
};

// Writes parameter records; each record's next offset is patched when the next one starts.
class ParameterWriter {
 public:
  explicit ParameterWriter(C3dEncoder& e) : e_(e) {}

  void Group(int id, const std::string& name) {
    Begin(-id, name);
    e_.U8(0);  // description length
  }
  // Returns the byte offset of the first value, for patching.
  size_t Int16(int group, const std::string& name, const std::vector<uint16_t>& values,
               bool scalar) {
    Begin(group, name);
    e_.U8(2);
    if (scalar) {
      e_.U8(0);
    } else {
      e_.U8(1);
      e_.U8(uint8_t(values.size()));
    }
    size_t at = e_.bytes().size();
    for (uint16_t v : values) e_.U16(v);
    e_.U8(0);
    return at;
  }
  void Float(int group, const std::string& name, double value) {
    Begin(group, name);
    e_.U8(4);
    e_.U8(0);
    e_.F32(value);
    e_.U8(0);
  }
  void Strings(int group, const std::string& name, const std::vector<std::string>& values,
               size_t width) {
    Begin(group, name);
    e_.U8(uint8_t(-1));
    e_.U8(2);
    e_.U8(uint8_t(width));
    e_.U8(uint8_t(values.size()));
    for (const std::string& v : values) {
      std::string s = v.substr(0, width);
      s.resize(width, ' ');
      e_.Chars(s);
    }
    e_.U8(0);
  }
  void String(int group, const std::string& name, const std::string& value) {
    Begin(group, name);
    e_.U8(uint8_t(-1));
    e_.U8(1);
    e_.U8(uint8_t(value.size()));
    e_.Chars(value);
    e_.U8(0);
  }
  void Finish() {
    // The last record keeps offset 0; a zero name length ends the list for old readers.
    e_.U8(0);
    e_.U8(0);
  }

 private:
  void Begin(int id, const std::string& name) {
    size_t here = e_.bytes().size();
    if (last_offset_field_) e_.PutU16(last_offset_field_, uint16_t(here - last_offset_field_));
    e_.U8(uint8_t(name.size()));
    e_.U8(uint8_t(int8_t(id)));
    e_.Chars(name);
    last_offset_field_ = e_.bytes().size();
    e_.U16(0);
  }

  C3dEncoder& e_;
  size_t last_offset_field_ = 0;
};

}  // namespace

std::vector<uint8_t> EncodeC3d(const Recording& rec, const C3dWriteOptions& options) {
  if (rec.markers.empty()) throw std::invalid_argument("EncodeC3d: no markers to write");
  if (rec.markers.size() > 65535) throw std::invalid_argument("EncodeC3d: over 65535 markers");
  if (!(rec.rate_hz > 0)) throw std::invalid_argument("EncodeC3d: rate_hz must be positive");
  if (options.storage == C3dStorage::kInt16 && !(options.scale > 0)) {
    throw std::invalid_argument("EncodeC3d: int16 storage needs a positive scale");
  }
  const size_t frames = rec.frames;
  const size_t points = rec.markers.size();
  for (const MarkerTrack& m : rec.markers) {
    if (m.x.size() != frames || m.y.size() != frames || m.z.size() != frames ||
        m.flags.size() != frames) {
      throw std::invalid_argument("EncodeC3d: track " + m.label + " length != frames");
    }
  }
  C3dEncoder e(options.processor);
  const double stored_scale =
      options.storage == C3dStorage::kFloat ? -std::abs(options.scale) : options.scale;
  const double scale = double(float(std::abs(options.scale)));

  // Parameter section starts at block 2.
  e.bytes().assign(kBlock, 0);
  e.U8(1);
  e.U8(0x50);
  size_t nblocks_at = e.bytes().size();
  e.U8(0);  // patched: number of parameter blocks
  e.U8(options.processor == C3dProcessor::kIntel ? 84
       : options.processor == C3dProcessor::kDec ? 85
                                                 : 86);
  ParameterWriter pw(e);
  pw.Group(1, "POINT");
  pw.Int16(1, "USED", {uint16_t(points)}, true);
  pw.Float(1, "SCALE", stored_scale);
  pw.Float(1, "RATE", rec.rate_hz);
  size_t data_start_at = pw.Int16(1, "DATA_START", {0}, true);  // patched below
  pw.Int16(1, "FRAMES", {uint16_t(std::min<size_t>(frames, 65535))}, true);
  pw.String(1, "UNITS", rec.unit);
  size_t width = 1;
  for (const MarkerTrack& m : rec.markers) width = std::max(width, m.label.size());
  width = std::min<size_t>(width, 255);
  for (size_t first = 0, k = 1; first < points; first += 255, ++k) {
    std::vector<std::string> chunk;
    for (size_t i = first; i < std::min(points, first + 255); ++i)
      chunk.push_back(rec.markers[i].label);
    pw.Strings(1, k == 1 ? "LABELS" : "LABELS" + std::to_string(k), chunk, width);
  }
  uint64_t first_number = std::max<uint64_t>(1, rec.first_frame_number);
  uint64_t last_number = first_number + frames - 1;
  pw.Group(2, "TRIAL");
  pw.Int16(2, "ACTUAL_START_FIELD", {uint16_t(first_number & 0xffff), uint16_t(first_number >> 16)},
           false);
  pw.Int16(2, "ACTUAL_END_FIELD", {uint16_t(last_number & 0xffff), uint16_t(last_number >> 16)},
           false);
  pw.Finish();
  e.PadTo(kBlock);
  size_t param_blocks = e.bytes().size() / kBlock - 1;
  if (param_blocks > 255) throw std::invalid_argument("EncodeC3d: parameter section too large");
  e.bytes()[nblocks_at] = uint8_t(param_blocks);
  uint16_t data_block = uint16_t(2 + param_blocks);
  e.PutU16(data_start_at, data_block);

  // Header (block 1).
  std::vector<uint8_t>& out = e.bytes();
  out[0] = 2;
  out[1] = 0x50;
  e.PutU16(2, uint16_t(points));
  e.PutU16(4, 0);
  e.PutU16(6, uint16_t(std::min<uint64_t>(first_number, 65535)));
  e.PutU16(8, uint16_t(std::min<uint64_t>(last_number, 65535)));
  e.PutU16(10, 0);
  e.PutF32(12, stored_scale);
  e.PutU16(16, data_block);
  e.PutU16(18, 0);
  e.PutF32(20, rec.rate_hz);

  const bool as_float = options.storage == C3dStorage::kFloat;
  out.reserve(out.size() + frames * points * (as_float ? 16 : 8) + kBlock);
  auto to_int16 = [&](double v, const std::string& label) -> uint16_t {
    double q = std::round(v / scale);
    if (!(q >= -32768 && q <= 32767)) {
      throw std::invalid_argument("EncodeC3d: " + label + " coordinate " + std::to_string(v) +
                                  " does not fit int16 at scale " + std::to_string(scale));
    }
    return uint16_t(int16_t(q));
  };
  for (size_t f = 0; f < frames; ++f) {
    for (const MarkerTrack& m : rec.markers) {
      bool valid = (m.flags[f] & kSampleValid) && std::isfinite(m.x[f]) && std::isfinite(m.y[f]) &&
                   std::isfinite(m.z[f]);
      int w = -1;
      if (valid) {
        if (m.flags[f] & kSampleModelled) {
          w = 0;
        } else if (!m.residual.empty() && m.residual[f] > 0) {
          w = int(std::clamp(std::lround(m.residual[f] / scale), 1L, 255L));
        } else {
          w = 1;
        }
      }
      if (as_float) {
        e.F32(valid ? m.x[f] : 0);
        e.F32(valid ? m.y[f] : 0);
        e.F32(valid ? m.z[f] : 0);
        e.F32(w);
      } else {
        e.U16(valid ? to_int16(m.x[f], m.label) : 0);
        e.U16(valid ? to_int16(m.y[f], m.label) : 0);
        e.U16(valid ? to_int16(m.z[f], m.label) : 0);
        e.U16(uint16_t(int16_t(w)));
      }
    }
  }
  e.PadTo(kBlock);
  return std::move(e.bytes());
}

}  // namespace mocapnoise
