#pragma once
// The bytes of one C3D file as the reader sees them (internal to core/io): numbers in the
// file's processor format, every access bounds-checked against the buffer.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "io/c3d_numbers.h"
#include "mocapnoise/error.h"
#include "mocapnoise/recording.h"

namespace mocapnoise::c3d {

class C3dBytes {
 public:
  C3dBytes(std::span<const uint8_t> bytes, const std::string& name) : b_(bytes), name_(name) {}

  void set_processor(C3dProcessor p) { proc_ = p; }
  C3dProcessor processor() const { return proc_; }
  uint64_t size() const { return b_.size(); }
  std::span<const uint8_t> bytes() const { return b_; }
  const std::string& name() const { return name_; }

  // Throws InputError unless [offset, offset + count) is inside the file.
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
    return LoadU16(b_.data() + off, proc_);
  }
  int16_t I16(uint64_t off) const { return static_cast<int16_t>(U16(off)); }
  double F32(uint64_t off) const {
    Need(off, 4, "a 32-bit float");
    return LoadF32(b_.data() + off, proc_);
  }
  std::string Chars(uint64_t off, uint64_t n) const {
    Need(off, n, "characters");
    return std::string(reinterpret_cast<const char*>(b_.data() + off), n);
  }

 private:
  std::span<const uint8_t> b_;
  const std::string& name_;
  C3dProcessor proc_ = C3dProcessor::kIntel;
};

}  // namespace mocapnoise::c3d
