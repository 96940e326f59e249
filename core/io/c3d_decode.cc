// C3D point decoding: blocks of frames, one marker at a time into small scratch arrays that
// are appended to the tracks (reserved once, marked for huge pages), so the output is written
// once and the frames of a block stay in cache while each marker reads its words.

#include "io/c3d_decode.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>

#include "io/c3d_numbers.h"
#include "mocapnoise/channels.h"
#include "mocapnoise/static_check.h"
#include "util/large_buffer.h"

namespace mocapnoise::c3d {
namespace {

constexpr size_t kBlockFrames = 1024;

struct Scratch {
  std::array<double, kBlockFrames> x, y, z;
  std::array<float, kBlockFrames> residual;
  std::array<uint8_t, kBlockFrames> flags;
};

// A sample is valid when its fourth word is non-negative and its coordinates finite; the
// low byte of that word is the residual in scale units, 0 meaning modelled.
template <C3dProcessor P, C3dStorage S>
void DecodeBlock(const uint8_t* first, uint64_t frame_bytes, size_t n, double scale, Scratch& s,
                 DecodeCounts& counts) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t f = 0; f < n; ++f) {
    const uint8_t* q = first + f * frame_bytes;
    double x, y, z;
    int32_t w;
    bool w_ok = true;
    if constexpr (S == C3dStorage::kInt16) {
      x = int16_t(LoadU16(q, P)) * scale;
      y = int16_t(LoadU16(q + 2, P)) * scale;
      z = int16_t(LoadU16(q + 4, P)) * scale;
      w = int16_t(LoadU16(q + 6, P));
    } else {
      x = LoadF32(q, P);
      y = LoadF32(q + 4, P);
      z = LoadF32(q + 8, P);
      // lround(wf) >= 0 exactly when wf > -0.5 (NaN and infinities fail the comparisons), and
      // then lround(wf) is trunc(wf + 0.5): wf is a float, so the sum is exact in double.
      const double wf = LoadF32(q + 12, P);
      w_ok = wf > -0.5 && wf < 32768;
      // NOLINTNEXTLINE(bugprone-incorrect-roundings): exact for these values (above).
      w = w_ok ? std::min(int32_t(wf + 0.5), int32_t{32767}) : -1;
    }
    const bool valid = w_ok && w >= 0 && std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
    if (valid) {
      const uint32_t residual_units = uint32_t(w) & 0xff;
      s.x[f] = x;
      s.y[f] = y;
      s.z[f] = z;
      s.residual[f] = float(residual_units * scale);
      s.flags[f] = kSampleValid | (residual_units == 0 ? kSampleModelled : 0);
      counts.modelled += residual_units == 0 ? 1 : 0;
    } else {
      s.x[f] = s.y[f] = s.z[f] = nan;
      s.residual[f] = -1.0f;
      s.flags[f] = 0;
      ++counts.invalid;
    }
  }
}

template <typename T>
void Reserve(std::vector<T>& v, size_t n) {
  v.clear();
  v.reserve(n);
  util::AdviseHugePages(v.data(), n * sizeof(T));
}

template <typename T, size_t N>
void Append(std::vector<T>& v, const std::array<T, N>& from, size_t n) {
  v.insert(v.end(), from.begin(), from.begin() + ptrdiff_t(n));
}

template <C3dProcessor P, C3dStorage S>
DecodeCounts DecodeAll(std::span<const uint8_t> bytes, const FrameLayout& l,
                       const std::vector<uint8_t>& want, std::vector<MarkerTrack>& markers,
                       const std::function<void(uint64_t, uint64_t)>& done_with) {
  DecodeCounts counts;
  const uint64_t point_bytes = S == C3dStorage::kFloat ? 16 : 8;
  auto scratch = std::make_unique<Scratch>();
  std::vector<StillnessBuilder> still(l.points, StillnessBuilder(l.rate_hz));
  for (uint32_t p = 0; p < l.points; ++p) {
    if (want[p] != 0 && (want[p] != kAllAxes || !l.store_axes)) {
      still[p].ReserveFrames(size_t(l.frames));
    }
  }
  uint64_t released = l.data_start;
  for (uint64_t f0 = 0; f0 < l.frames; f0 += kBlockFrames) {
    const size_t n = size_t(std::min<uint64_t>(kBlockFrames, l.frames - f0));
    const uint8_t* block = bytes.data() + l.data_start + f0 * l.frame_bytes;
    for (uint32_t p = 0; p < l.points; ++p) {
      if (want[p] == 0) continue;
      DecodeBlock<P, S>(block + p * point_bytes, l.frame_bytes, n, l.scale, *scratch, counts);
      MarkerTrack& m = markers[p];
      const uint8_t stored = l.store_axes ? want[p] : 0;
      for (size_t f = 0; f < n && stored != kAllAxes; ++f) {
        still[p].Add((scratch->flags[f] & kSampleValid) != 0, scratch->x[f], scratch->y[f],
                     scratch->z[f]);
      }
      if (stored & kAxisX) Append(m.x, scratch->x, n);
      if (stored & kAxisY) Append(m.y, scratch->y, n);
      if (stored & kAxisZ) Append(m.z, scratch->z, n);
      if (l.residuals) Append(m.residual, scratch->residual, n);
      Append(m.flags, scratch->flags, n);
    }
    const uint64_t decoded_end = l.data_start + (f0 + n) * l.frame_bytes;
    if (done_with && (decoded_end - released >= l.done_bytes || f0 + n == l.frames)) {
      done_with(released, decoded_end - released);
      released = decoded_end;
    }
  }
  for (uint32_t p = 0; p < l.points; ++p) {
    // A whole track: CheckStatic computes the same figures from it, when it is asked.
    if (want[p] != 0 && (want[p] != kAllAxes || !l.store_axes)) {
      markers[p].stillness = still[p].Finish();
    }
  }
  return counts;
}

template <C3dProcessor P>
DecodeCounts DecodeFor(std::span<const uint8_t> bytes, const FrameLayout& l,
                       const std::vector<uint8_t>& want, std::vector<MarkerTrack>& markers,
                       const std::function<void(uint64_t, uint64_t)>& done_with) {
  if (l.storage == C3dStorage::kFloat) {
    return DecodeAll<P, C3dStorage::kFloat>(bytes, l, want, markers, done_with);
  }
  return DecodeAll<P, C3dStorage::kInt16>(bytes, l, want, markers, done_with);
}

}  // namespace

DecodeCounts DecodePoints(std::span<const uint8_t> bytes, const FrameLayout& layout,
                          const std::vector<uint8_t>& want, std::vector<MarkerTrack>& markers,
                          const std::function<void(uint64_t, uint64_t)>& done_with) {
  const size_t frames = size_t(layout.frames);
  for (uint32_t p = 0; p < layout.points; ++p) {
    MarkerTrack& m = markers[p];
    if (want[p] == 0) continue;
    // One more: the analysis takes an axis over and appends a phase point in place.
    const uint8_t stored = layout.store_axes ? want[p] : 0;
    if (stored & kAxisX) Reserve(m.x, frames + 1);
    if (stored & kAxisY) Reserve(m.y, frames + 1);
    if (stored & kAxisZ) Reserve(m.z, frames + 1);
    if (layout.residuals) Reserve(m.residual, frames);
    Reserve(m.flags, frames);
  }
  switch (layout.processor) {
    case C3dProcessor::kDec:
      return DecodeFor<C3dProcessor::kDec>(bytes, layout, want, markers, done_with);
    case C3dProcessor::kMips:
      return DecodeFor<C3dProcessor::kMips>(bytes, layout, want, markers, done_with);
    case C3dProcessor::kIntel:
      break;
  }
  return DecodeFor<C3dProcessor::kIntel>(bytes, layout, want, markers, done_with);
}

namespace {

template <C3dProcessor P, C3dStorage S>
void DecodeRangeAs(std::span<const uint8_t> bytes, const FrameLayout& l, uint32_t point,
                   uint64_t begin, uint64_t end, uint8_t axes, double* const out[3]) {
  const uint64_t point_bytes = S == C3dStorage::kFloat ? 16 : 8;
  Scratch scratch;  // on the stack: ~30 KB
  DecodeCounts counts;
  for (uint64_t f0 = begin; f0 < end; f0 += kBlockFrames) {
    const size_t n = size_t(std::min<uint64_t>(kBlockFrames, end - f0));
    const uint8_t* first = bytes.data() + l.data_start + f0 * l.frame_bytes + point * point_bytes;
    DecodeBlock<P, S>(first, l.frame_bytes, n, l.scale, scratch, counts);
    const size_t at = size_t(f0 - begin);
    if (axes & kAxisX) std::copy_n(scratch.x.begin(), n, out[0] + at);
    if (axes & kAxisY) std::copy_n(scratch.y.begin(), n, out[1] + at);
    if (axes & kAxisZ) std::copy_n(scratch.z.begin(), n, out[2] + at);
  }
}

template <C3dProcessor P>
void DecodeRangeFor(std::span<const uint8_t> bytes, const FrameLayout& l, uint32_t point,
                    uint64_t begin, uint64_t end, uint8_t axes, double* const out[3]) {
  if (l.storage == C3dStorage::kFloat) {
    DecodeRangeAs<P, C3dStorage::kFloat>(bytes, l, point, begin, end, axes, out);
  } else {
    DecodeRangeAs<P, C3dStorage::kInt16>(bytes, l, point, begin, end, axes, out);
  }
}

}  // namespace

void DecodeRange(std::span<const uint8_t> bytes, const FrameLayout& layout, uint32_t point,
                 uint64_t begin, uint64_t end, uint8_t axes, double* const out[3]) {
  switch (layout.processor) {
    case C3dProcessor::kDec:
      return DecodeRangeFor<C3dProcessor::kDec>(bytes, layout, point, begin, end, axes, out);
    case C3dProcessor::kMips:
      return DecodeRangeFor<C3dProcessor::kMips>(bytes, layout, point, begin, end, axes, out);
    case C3dProcessor::kIntel:
      break;
  }
  DecodeRangeFor<C3dProcessor::kIntel>(bytes, layout, point, begin, end, axes, out);
}

}  // namespace mocapnoise::c3d
