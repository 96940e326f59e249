// C3D writer: EncodeC3d and WriteC3d (layout constants: c3d_format.h).

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "io/c3d_format.h"
#include "io/c3d_numbers.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {
namespace {

using namespace c3d;

// Appends numbers in one processor's format; Put* patch bytes already written.
class C3dEncoder {
 public:
  explicit C3dEncoder(C3dProcessor p) : proc_(p) {}
  std::vector<uint8_t>& bytes() { return out_; }

  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) {
    uint8_t b[2];
    StoreU16(v, proc_, b);
    out_.insert(out_.end(), b, b + 2);
  }
  void PutU16(size_t at, uint16_t v) { StoreU16(v, proc_, &out_[at]); }
  void F32(double value) {
    uint8_t b[4];
    StoreF32(value, proc_, b);
    out_.insert(out_.end(), b, b + 4);
  }
  void PutF32(size_t at, double value) { StoreF32(value, proc_, &out_[at]); }
  void Chars(const std::string& s) { out_.insert(out_.end(), s.begin(), s.end()); }
  void PadTo(size_t multiple) {
    while (out_.size() % multiple) out_.push_back(0);
  }

 private:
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
    e_.U8(kTypeInt16);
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
    e_.U8(kTypeFloat);
    e_.U8(0);
    e_.F32(value);
    e_.U8(0);
  }
  void Strings(int group, const std::string& name, const std::vector<std::string>& values,
               size_t width) {
    Begin(group, name);
    e_.U8(uint8_t(kTypeChar));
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
    e_.U8(uint8_t(kTypeChar));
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

void CheckEncodable(const Recording& rec, const C3dWriteOptions& options) {
  if (rec.markers.empty()) throw SpecError("EncodeC3d: no markers to write");
  if (rec.markers.size() > kMaxWord) throw SpecError("EncodeC3d: over 65535 markers");
  if (!(rec.rate_hz > 0)) throw SpecError("EncodeC3d: rate_hz must be positive");
  if (options.storage == C3dStorage::kInt16 && !(options.scale > 0)) {
    throw SpecError("EncodeC3d: int16 storage needs a positive scale");
  }
  for (const MarkerTrack& m : rec.markers) {
    if (m.x.size() != rec.frames || m.y.size() != rec.frames || m.z.size() != rec.frames ||
        m.flags.size() != rec.frames) {
      throw SpecError("EncodeC3d: track " + m.label + " length != frames");
    }
  }
}

uint8_t ProcessorCode(C3dProcessor p) {
  return p == C3dProcessor::kIntel ? kProcessorIntel
         : p == C3dProcessor::kDec ? kProcessorDec
                                   : kProcessorMips;
}

// Writes the parameter section from block 2 on (block 1, the header, left zero) and returns
// the data section's block number.
uint16_t WriteParameters(C3dEncoder& e, const Recording& rec, C3dProcessor processor,
                         double stored_scale, uint64_t first_number, uint64_t last_number) {
  const size_t frames = rec.frames;
  const size_t points = rec.markers.size();
  e.bytes().assign(kBlockBytes, 0);
  e.U8(1);
  e.U8(kKeyByte);
  size_t nblocks_at = e.bytes().size();
  e.U8(0);  // patched: number of parameter blocks
  e.U8(ProcessorCode(processor));
  ParameterWriter pw(e);
  pw.Group(1, "POINT");
  pw.Int16(1, "USED", {uint16_t(points)}, true);
  pw.Float(1, "SCALE", stored_scale);
  pw.Float(1, "RATE", rec.rate_hz);
  size_t data_start_at = pw.Int16(1, "DATA_START", {0}, true);  // patched below
  pw.Int16(1, "FRAMES", {uint16_t(std::min<size_t>(frames, kLongTrialFrames))}, true);
  pw.String(1, "UNITS", rec.unit);
  size_t width = 1;
  for (const MarkerTrack& m : rec.markers) width = std::max(width, m.label.size());
  width = std::min<size_t>(width, kMaxByteCount);
  for (size_t first = 0, k = 1; first < points; first += kMaxByteCount, ++k) {
    std::vector<std::string> chunk;
    for (size_t i = first; i < std::min(points, first + kMaxByteCount); ++i)
      chunk.push_back(rec.markers[i].label);
    pw.Strings(1, k == 1 ? "LABELS" : "LABELS" + std::to_string(k), chunk, width);
  }
  pw.Group(2, "TRIAL");
  pw.Int16(2, "ACTUAL_START_FIELD", {uint16_t(first_number & 0xffff), uint16_t(first_number >> 16)},
           false);
  pw.Int16(2, "ACTUAL_END_FIELD", {uint16_t(last_number & 0xffff), uint16_t(last_number >> 16)},
           false);
  pw.Finish();
  e.PadTo(kBlockBytes);
  size_t param_blocks = e.bytes().size() / kBlockBytes - 1;
  if (param_blocks > kMaxByteCount) {
    throw SpecError("EncodeC3d: parameter section too large");
  }
  e.bytes()[nblocks_at] = uint8_t(param_blocks);
  uint16_t data_block = uint16_t(2 + param_blocks);
  e.PutU16(data_start_at, data_block);
  return data_block;
}

void WriteHeader(C3dEncoder& e, const Recording& rec, double stored_scale, uint16_t data_block,
                 uint64_t first_number, uint64_t last_number) {
  std::vector<uint8_t>& out = e.bytes();
  out[header::kParameterBlock] = 2;
  out[header::kKey] = kKeyByte;
  e.PutU16(header::kPoints, uint16_t(rec.markers.size()));
  e.PutU16(header::kAnalogTotal, 0);
  e.PutU16(header::kFirstFrame, uint16_t(std::min<uint64_t>(first_number, kMaxWord)));
  e.PutU16(header::kLastFrame, uint16_t(std::min<uint64_t>(last_number, kMaxWord)));
  e.PutU16(header::kMaxGap, 0);
  e.PutF32(header::kScale, stored_scale);
  e.PutU16(header::kDataStart, data_block);
  e.PutU16(header::kAnalogPerFrame, 0);
  e.PutF32(header::kRate, rec.rate_hz);
}

// The fourth word: -1 invalid, 0 modelled, else the residual in scale units (1..255).
int FourthWord(const MarkerTrack& m, size_t f, bool valid, double scale) {
  if (!valid) return -1;
  if (m.flags[f] & kSampleModelled) return 0;
  if (!m.residual.empty() && m.residual[f] > 0) {
    return int(std::clamp(std::lround(m.residual[f] / scale), 1L, 255L));
  }
  return 1;
}

void WriteFrames(C3dEncoder& e, const Recording& rec, bool as_float, double scale) {
  std::vector<uint8_t>& out = e.bytes();
  out.reserve(out.size() + rec.frames * rec.markers.size() * (as_float ? 16 : 8) + kBlockBytes);
  auto to_int16 = [&](double v, const std::string& label) -> uint16_t {
    double q = std::round(v / scale);
    if (!(q >= -32768 && q <= 32767)) {
      throw SpecError("EncodeC3d: " + label + " coordinate " + std::to_string(v) +
                      " does not fit int16 at scale " + std::to_string(scale));
    }
    return uint16_t(int16_t(q));
  };
  for (size_t f = 0; f < rec.frames; ++f) {
    for (const MarkerTrack& m : rec.markers) {
      bool valid = (m.flags[f] & kSampleValid) && std::isfinite(m.x[f]) && std::isfinite(m.y[f]) &&
                   std::isfinite(m.z[f]);
      int w = FourthWord(m, f, valid, scale);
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
  e.PadTo(kBlockBytes);
}

}  // namespace

std::vector<uint8_t> EncodeC3d(const Recording& rec, const C3dWriteOptions& options) {
  CheckEncodable(rec, options);
  C3dEncoder e(options.processor);
  const double stored_scale =
      options.storage == C3dStorage::kFloat ? -std::abs(options.scale) : options.scale;
  const double scale = double(float(std::abs(options.scale)));
  const uint64_t first_number = std::max<uint64_t>(1, rec.first_frame_number);
  const uint64_t last_number = first_number + rec.frames - 1;
  const uint16_t data_block =
      WriteParameters(e, rec, options.processor, stored_scale, first_number, last_number);
  WriteHeader(e, rec, stored_scale, data_block, first_number, last_number);
  WriteFrames(e, rec, options.storage == C3dStorage::kFloat, scale);
  return std::move(e.bytes());
}

void WriteC3d(const Recording& recording, const std::string& path, const C3dWriteOptions& options) {
  std::vector<uint8_t> bytes = EncodeC3d(recording, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out ||
      !out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()))) {
    throw Error("cannot write " + path);
  }
}

}  // namespace mocapnoise
