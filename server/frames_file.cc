#include "frames_file.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "mocapnoise/error.h"
#include "mocapnoise/signal.h"

namespace mocapnoise::server {

namespace {
constexpr char kMagic[8] = {'M', 'N', 'F', 'R', 'A', 'M', 'E', 'S'};
constexpr char kSegmentMagic[8] = {'M', 'N', 'S', 'E', 'G', 'M', 'N', 'T'};
constexpr uint32_t kVersion = 4;

template <typename T>
void Put(std::string& out, T v) {
  static_assert(std::endian::native == std::endian::little);
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

uint64_t AlignUp(uint64_t n) {
  return (n + kFramesFileAlignBytes - 1) / kFramesFileAlignBytes * kFramesFileAlignBytes;
}

// Frames [first, first + n) of `rec` from frame-major values (f32 ones widen exactly).
template <typename T>
void Fill(Recording& rec, uint64_t first, uint64_t n, const T* p) {
  const size_t nm = rec.markers.size();
  for (uint64_t f = first; f < first + n; ++f) {  // frame-major: one pass over the positions
    for (size_t k = 0; k < nm; ++k, p += 3) {
      MarkerTrack& t = rec.markers[k];
      t.x[f] = p[0];
      t.y[f] = p[1];
      t.z[f] = p[2];
      const bool ok = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      t.flags[f] = ok ? kSampleValid : 0;
    }
  }
}

}  // namespace

std::string FramesFileHead(const std::vector<std::string>& markers, double rate_hz, uint64_t frames,
                           uint64_t* frames_offset, FramesResolution resolution) {
  std::string head(kMagic, sizeof kMagic);
  Put<uint32_t>(head, kVersion);
  Put<double>(head, rate_hz);
  Put<uint32_t>(head, static_cast<uint32_t>(markers.size()));
  for (const std::string& m : markers) {
    Put<uint32_t>(head, static_cast<uint32_t>(m.size()));
    head += m;
  }
  *frames_offset = head.size();
  Put<uint64_t>(head, frames);
  Put<double>(head, resolution.mm);
  Put<uint32_t>(head, static_cast<uint32_t>(resolution.kind));
  head.resize(AlignUp(head.size()), '\0');
  return head;
}

bool AllExactFloat(const double* values, size_t n) {
  // One pass without an early exit, on the bits (it vectorises; -0 and NaN are compared
  // exactly, not by ==).
  bool exact = true;
  for (size_t i = 0; i < n; ++i) {
    const auto back = static_cast<double>(static_cast<float>(values[i]));
    exact &= std::bit_cast<uint64_t>(back) == std::bit_cast<uint64_t>(values[i]);
  }
  return exact;
}

int EmitSegment(const void* values, bool f32, uint64_t frames, size_t values_per_frame,
                const std::function<int(const char*, size_t)>& emit) {
  std::string head(kSegmentMagic, sizeof kSegmentMagic);
  Put<uint32_t>(head, f32 ? 4 : 8);
  Put<uint32_t>(head, 0);
  Put<uint64_t>(head, frames);
  head.resize(kFramesFileAlignBytes, '\0');
  if (int err = emit(head.data(), head.size()); err != 0) return err;
  return emit(static_cast<const char*>(values),
              frames * values_per_frame * (f32 ? sizeof(float) : sizeof(double)));
}

Recording SizedRecording(const std::vector<std::string>& markers, double rate_hz, uint64_t frames) {
  Recording rec;
  rec.rate_hz = rate_hz;
  rec.frames = frames;
  rec.markers.resize(markers.size());
  for (size_t k = 0; k < markers.size(); ++k) {
    MarkerTrack& t = rec.markers[k];
    t.label = markers[k];
    t.x.resize(frames);
    t.y.resize(frames);
    t.z.resize(frames);
    t.flags.resize(frames);
  }
  return rec;
}

void FillFrames(Recording& rec, uint64_t first, uint64_t n, const float* values) {
  Fill(rec, first, n, values);
}
void FillFrames(Recording& rec, uint64_t first, uint64_t n, const double* values) {
  Fill(rec, first, n, values);
}

Recording ReadFramesFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error("cannot read " + path);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  uint64_t pos = 0;
  auto fail = [&](const std::string& expected) -> void {
    throw InputError(path, FilePosition::Byte(pos), expected, "something else");
  };
  auto read = [&](void* out, uint64_t n) {
    if (size - pos < n || !in.read(static_cast<char*>(out), static_cast<std::streamsize>(n))) {
      fail("more bytes (the file is truncated)");
    }
    pos += n;
  };
  auto skip_to = [&](uint64_t at) {
    if (at > size) fail("the head's padding to a multiple of 4096 bytes");
    in.seekg(static_cast<std::streamoff>(at));
    pos = at;
  };
  char magic[sizeof kMagic];
  if (size < sizeof kMagic) fail("the MNFRAMES signature");
  read(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) {
    pos = 0;
    fail("the MNFRAMES signature");
  }
  uint32_t version = 0, count = 0;
  double rate_hz = 0;
  read(&version, sizeof version);
  if (version < 1 || version > kVersion) {
    pos -= sizeof version;
    fail("version 1 to 4 (got " + std::to_string(version) + "; a newer server wrote it?)");
  }
  read(&rate_hz, sizeof rate_hz);
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) fail("a positive rate in Hz");
  read(&count, sizeof count);
  if (count == 0 || count > 100000) fail("a marker count of 1 to 100000");
  std::vector<std::string> markers(count);
  for (std::string& name : markers) {
    uint32_t len = 0;
    read(&len, sizeof len);
    if (len > size - pos) fail("a marker name inside the file");
    name.resize(len);
    read(name.data(), len);
  }
  uint64_t frames = 0;
  read(&frames, sizeof frames);
  double resolution_mm = 0;
  uint32_t resolution_kind = 0;
  if (version >= 4) {
    read(&resolution_mm, sizeof resolution_mm);
    if (!(resolution_mm >= 0) || !std::isfinite(resolution_mm)) {
      pos -= sizeof resolution_mm;
      fail("a resolution of 0 or more mm");
    }
    read(&resolution_kind, sizeof resolution_kind);
    if (resolution_kind > uint32_t(FramesResolution::Kind::kFromValues)) {
      pos -= sizeof resolution_kind;
      fail("a resolution kind of 0 to 3");
    }
  }
  if (version >= 2) skip_to(AlignUp(pos));
  const uint64_t per_frame = 3 * uint64_t{count};  // values
  // Even at 4 bytes a value, the file must hold every frame it declares (before allocating).
  if (frames > (size - pos) / (4 * per_frame)) {
    fail(std::to_string(frames) + " frames of " + std::to_string(count) + " markers");
  }
  Recording rec = SizedRecording(markers, rate_hz, frames);
  if (version < 3) {
    if (size - pos != frames * per_frame * sizeof(double)) {
      fail(std::to_string(frames) + " frames of " + std::to_string(count) + " markers");
    }
    constexpr uint64_t kChunkFrames = 1 << 14;
    std::vector<double> chunk;
    for (uint64_t f = 0; f < frames; f += kChunkFrames) {
      const uint64_t n = std::min(kChunkFrames, frames - f);
      chunk.resize(n * per_frame);
      read(chunk.data(), n * per_frame * sizeof(double));
      Fill(rec, f, n, chunk.data());
    }
  } else {
    std::vector<double> f64;
    std::vector<float> f32;
    for (uint64_t f = 0; f < frames;) {
      char seg_magic[sizeof kSegmentMagic];
      uint32_t value_bytes = 0, zero = 0;
      uint64_t n = 0;
      const uint64_t seg_at = pos;
      read(seg_magic, sizeof seg_magic);
      if (std::memcmp(seg_magic, kSegmentMagic, sizeof kSegmentMagic) != 0) {
        pos = seg_at;
        fail("a segment head (MNSEGMNT) after frame " + std::to_string(f));
      }
      read(&value_bytes, sizeof value_bytes);
      if (value_bytes != 4 && value_bytes != 8) fail("4 or 8 bytes a value");
      read(&zero, sizeof zero);
      read(&n, sizeof n);
      if (n == 0 || n > frames - f) {
        fail("a segment of 1 to " + std::to_string(frames - f) + " frames (the head declares " +
             std::to_string(frames) + ")");
      }
      skip_to(seg_at + kFramesFileAlignBytes);
      if (n * per_frame > (size - pos) / value_bytes) {
        fail(std::to_string(n) + " frames of " + std::to_string(count) + " markers (" +
             std::to_string(value_bytes) + " bytes a value)");
      }
      if (value_bytes == 4) {
        f32.resize(n * per_frame);
        read(f32.data(), n * per_frame * sizeof(float));
        Fill(rec, f, n, f32.data());
      } else {
        f64.resize(n * per_frame);
        read(f64.data(), n * per_frame * sizeof(double));
        Fill(rec, f, n, f64.data());
      }
      f += n;
    }
    if (pos != size) fail("the end of the file after " + std::to_string(frames) + " frames");
  }
  switch (FramesResolution::Kind(resolution_kind)) {
    case FramesResolution::Kind::kNone:
      break;
    case FramesResolution::Kind::kValue:
    case FramesResolution::Kind::kStated:
      rec.resolution = resolution_mm;
      rec.resolution_stated = resolution_kind == uint32_t(FramesResolution::Kind::kStated);
      break;
    case FramesResolution::Kind::kFromValues:
      rec.resolution = MarkersSmallestStep(rec.markers);  // as the CSV of the rows gives it
      break;
  }
  rec.path = path;
  rec.format = RecordingFormat::kFrames;
  return rec;
}

}  // namespace mocapnoise::server
