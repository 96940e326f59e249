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
constexpr uint64_t kReleaseBytes = uint64_t{8} << 20;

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
  uint64_t released = l.data_start;
  for (uint64_t f0 = 0; f0 < l.frames; f0 += kBlockFrames) {
    const size_t n = size_t(std::min<uint64_t>(kBlockFrames, l.frames - f0));
    const uint8_t* block = bytes.data() + l.data_start + f0 * l.frame_bytes;
    for (uint32_t p = 0; p < l.points; ++p) {
      if (want[p] == 0) continue;
      DecodeBlock<P, S>(block + p * point_bytes, l.frame_bytes, n, l.scale, *scratch, counts);
      MarkerTrack& m = markers[p];
      for (size_t f = 0; f < n && want[p] != kAllAxes; ++f) {
        still[p].Add((scratch->flags[f] & kSampleValid) != 0, scratch->x[f], scratch->y[f],
                     scratch->z[f]);
      }
      if (want[p] & kAxisX) Append(m.x, scratch->x, n);
      if (want[p] & kAxisY) Append(m.y, scratch->y, n);
      if (want[p] & kAxisZ) Append(m.z, scratch->z, n);
      if (l.residuals) Append(m.residual, scratch->residual, n);
      Append(m.flags, scratch->flags, n);
    }
    // Released in pieces of at least kReleaseBytes: each release costs a TLB flush.
    const uint64_t decoded_end = l.data_start + (f0 + n) * l.frame_bytes;
    if (done_with && (decoded_end - released >= kReleaseBytes || f0 + n == l.frames)) {
      done_with(released, decoded_end - released);
      released = decoded_end;
    }
  }
  for (uint32_t p = 0; p < l.points; ++p) {
    // A whole track: CheckStatic computes the same figures from it, when it is asked.
    if (want[p] != 0 && want[p] != kAllAxes) markers[p].stillness = still[p].Finish();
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
    if (want[p] & kAxisX) Reserve(m.x, frames + 1);
    if (want[p] & kAxisY) Reserve(m.y, frames + 1);
    if (want[p] & kAxisZ) Reserve(m.z, frames + 1);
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

}  // namespace mocapnoise::c3d
