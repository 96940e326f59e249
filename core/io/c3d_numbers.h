#pragma once
// C3D numbers in each processor's byte order and float format (internal to core/io): Intel
// little-endian IEEE, DEC little-endian words with VAX F-float, MIPS big-endian IEEE. Inline:
// the reader decodes every coordinate through these.

#include <cmath>
#include <cstdint>
#include <cstring>

#include "mocapnoise/error.h"
#include "mocapnoise/recording.h"

namespace mocapnoise::c3d {

inline uint16_t LoadU16(const uint8_t* p, C3dProcessor proc) {
  if (proc == C3dProcessor::kMips) return static_cast<uint16_t>(p[0] << 8 | p[1]);
  return static_cast<uint16_t>(p[0] | p[1] << 8);
}

inline void StoreU16(uint16_t v, C3dProcessor proc, uint8_t* p) {
  if (proc == C3dProcessor::kMips) {
    p[0] = uint8_t(v >> 8);
    p[1] = uint8_t(v);
  } else {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
  }
}

// VAX F-float: two little-endian words, w0 = sign | exponent(8, bias 128) | fraction high 7,
// w1 = fraction low 16; value = (0.5 + f/2^24) * 2^(e-128), zero when e == 0 (docs/c3d-format.md
// §3).
inline double DecodeVax(const uint8_t* p) {
  uint32_t w0 = p[0] | p[1] << 8, w1 = p[2] | p[3] << 8;
  int e = (w0 >> 7) & 0xff;
  if (e == 0) return 0.0;
  double frac = static_cast<double>(((w0 & 0x7f) << 16) | w1) / 16777216.0;
  double v = std::ldexp(0.5 + frac, e - 128);  // mantissa 0.1fff... in binary
  return (w0 & 0x8000) ? -v : v;
}

// Inverse of DecodeVax for a float; throws SpecError outside the VAX range.
inline void EncodeVax(float f, uint8_t* b) {
  std::memset(b, 0, 4);
  if (f == 0) return;
  int e;
  double mant = std::frexp(double(std::abs(f)), &e);  // [0.5, 1)
  int ve = e + 128;
  if (ve < 1 || ve > 255) throw SpecError("value out of VAX F-float range");
  uint32_t frac = uint32_t(std::lround((mant - 0.5) * 2.0 * 8388608.0)) & 0x7fffff;
  uint16_t w0 = uint16_t((f < 0 ? 0x8000 : 0) | (ve << 7) | (frac >> 16));
  uint16_t w1 = uint16_t(frac & 0xffff);
  b[0] = uint8_t(w0);
  b[1] = uint8_t(w0 >> 8);
  b[2] = uint8_t(w1);
  b[3] = uint8_t(w1 >> 8);
}

inline double LoadF32(const uint8_t* p, C3dProcessor proc) {
  if (proc == C3dProcessor::kDec) return DecodeVax(p);
  uint32_t bits = proc == C3dProcessor::kMips
                      ? (uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3])
                      : (uint32_t{p[3]} << 24 | uint32_t{p[2]} << 16 | uint32_t{p[1]} << 8 | p[0]);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Stores `value` rounded to float; throws SpecError when DEC cannot hold it.
inline void StoreF32(double value, C3dProcessor proc, uint8_t* b) {
  float f = float(value);
  if (proc == C3dProcessor::kDec) return EncodeVax(f, b);
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  if (proc == C3dProcessor::kMips) {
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

}  // namespace mocapnoise::c3d
