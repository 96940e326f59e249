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

namespace {

// A frames file read front to back; every failure names the byte it stopped at.
class FramesFileReader {
 public:
  explicit FramesFileReader(const std::string& path)
      : path_(path), in_(path, std::ios::binary | std::ios::ate) {
    if (!in_) throw Error("cannot read " + path);
    size_ = static_cast<uint64_t>(in_.tellg());
    in_.seekg(0);
  }

  [[noreturn]] void Fail(const std::string& expected) const {
    throw InputError(path_, FilePosition::Byte(pos_), expected, "something else");
  }
  void Read(void* out, uint64_t n) {
    if (size_ - pos_ < n || !in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n))) {
      Fail("more bytes (the file is truncated)");
    }
    pos_ += n;
  }
  void SkipTo(uint64_t at) {
    if (at > size_) Fail("the head's padding to a multiple of 4096 bytes");
    in_.seekg(static_cast<std::streamoff>(at));
    pos_ = at;
  }
  // Steps back over what was just read, so that the failure names its start.
  void Back(uint64_t n) { pos_ -= n; }
  uint64_t pos() const { return pos_; }
  uint64_t left() const { return size_ - pos_; }

 private:
  std::string path_;
  std::ifstream in_;
  uint64_t size_ = 0;
  uint64_t pos_ = 0;
};

struct FramesHead {
  uint32_t version = 0;
  double rate_hz = 0;
  std::vector<std::string> markers;
  uint64_t frames = 0;
  double resolution_mm = 0;
  uint32_t resolution_kind = 0;
};

FramesHead ReadHead(FramesFileReader& r) {
  FramesHead h;
  char magic[sizeof kMagic];
  if (r.left() < sizeof kMagic) r.Fail("the MNFRAMES signature");
  r.Read(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) {
    r.Back(sizeof magic);
    r.Fail("the MNFRAMES signature");
  }
  r.Read(&h.version, sizeof h.version);
  if (h.version < 1 || h.version > kVersion) {
    r.Back(sizeof h.version);
    r.Fail("version 1 to 4 (got " + std::to_string(h.version) + "; a newer server wrote it?)");
  }
  r.Read(&h.rate_hz, sizeof h.rate_hz);
  if (!(h.rate_hz > 0) || !std::isfinite(h.rate_hz)) r.Fail("a positive rate in Hz");
  uint32_t count = 0;
  r.Read(&count, sizeof count);
  if (count == 0 || count > 100000) r.Fail("a marker count of 1 to 100000");
  h.markers.resize(count);
  for (std::string& name : h.markers) {
    uint32_t len = 0;
    r.Read(&len, sizeof len);
    if (len > r.left()) r.Fail("a marker name inside the file");
    name.resize(len);
    r.Read(name.data(), len);
  }
  r.Read(&h.frames, sizeof h.frames);
  if (h.version >= 4) {
    r.Read(&h.resolution_mm, sizeof h.resolution_mm);
    if (!(h.resolution_mm >= 0) || !std::isfinite(h.resolution_mm)) {
      r.Back(sizeof h.resolution_mm);
      r.Fail("a resolution of 0 or more mm");
    }
    r.Read(&h.resolution_kind, sizeof h.resolution_kind);
    if (h.resolution_kind > uint32_t(FramesResolution::Kind::kFromValues)) {
      r.Back(sizeof h.resolution_kind);
      r.Fail("a resolution kind of 0 to 3");
    }
  }
  if (h.version >= 2) r.SkipTo(AlignUp(r.pos()));
  return h;
}

std::string FramesOfMarkers(uint64_t frames, size_t markers) {
  return std::to_string(frames) + " frames of " + std::to_string(markers) + " markers";
}

// Versions 1 and 2: doubles, frame-major, to the end of the file.
void ReadDoubles(FramesFileReader& r, Recording& rec) {
  const uint64_t per_frame = 3 * uint64_t{rec.markers.size()};  // values
  if (r.left() != rec.frames * per_frame * sizeof(double)) {
    r.Fail(FramesOfMarkers(rec.frames, rec.markers.size()));
  }
  constexpr uint64_t kChunkFrames = 1 << 14;
  std::vector<double> chunk;
  for (uint64_t f = 0; f < rec.frames; f += kChunkFrames) {
    const uint64_t n = std::min(kChunkFrames, rec.frames - f);
    chunk.resize(n * per_frame);
    r.Read(chunk.data(), n * per_frame * sizeof(double));
    Fill(rec, f, n, chunk.data());
  }
}

// Version 3 on: segments of float or double frames, each behind an aligned head.
void ReadSegments(FramesFileReader& r, Recording& rec) {
  const uint64_t frames = rec.frames;
  const uint64_t per_frame = 3 * uint64_t{rec.markers.size()};  // values
  std::vector<double> f64;
  std::vector<float> f32;
  for (uint64_t f = 0; f < frames;) {
    char seg_magic[sizeof kSegmentMagic];
    uint32_t value_bytes = 0, zero = 0;
    uint64_t n = 0;
    const uint64_t seg_at = r.pos();
    r.Read(seg_magic, sizeof seg_magic);
    if (std::memcmp(seg_magic, kSegmentMagic, sizeof kSegmentMagic) != 0) {
      r.Back(sizeof seg_magic);
      r.Fail("a segment head (MNSEGMNT) after frame " + std::to_string(f));
    }
    r.Read(&value_bytes, sizeof value_bytes);
    if (value_bytes != 4 && value_bytes != 8) r.Fail("4 or 8 bytes a value");
    r.Read(&zero, sizeof zero);
    r.Read(&n, sizeof n);
    if (n == 0 || n > frames - f) {
      r.Fail("a segment of 1 to " + std::to_string(frames - f) + " frames (the head declares " +
             std::to_string(frames) + ")");
    }
    r.SkipTo(seg_at + kFramesFileAlignBytes);
    if (n * per_frame > r.left() / value_bytes) {
      r.Fail(FramesOfMarkers(n, rec.markers.size()) + " (" + std::to_string(value_bytes) +
             " bytes a value)");
    }
    if (value_bytes == 4) {
      f32.resize(n * per_frame);
      r.Read(f32.data(), n * per_frame * sizeof(float));
      Fill(rec, f, n, f32.data());
    } else {
      f64.resize(n * per_frame);
      r.Read(f64.data(), n * per_frame * sizeof(double));
      Fill(rec, f, n, f64.data());
    }
    f += n;
  }
  if (r.left() != 0) r.Fail("the end of the file after " + std::to_string(frames) + " frames");
}

void SetResolution(const FramesHead& h, Recording& rec) {
  switch (FramesResolution::Kind(h.resolution_kind)) {
    case FramesResolution::Kind::kNone:
      break;
    case FramesResolution::Kind::kValue:
    case FramesResolution::Kind::kStated:
      rec.resolution = h.resolution_mm;
      rec.resolution_stated = h.resolution_kind == uint32_t(FramesResolution::Kind::kStated);
      break;
    case FramesResolution::Kind::kFromValues:
      rec.resolution = MarkersSmallestStep(rec.markers);  // as the CSV of the rows gives it
      break;
  }
}

}  // namespace

Recording ReadFramesFile(const std::string& path) {
  FramesFileReader r(path);
  const FramesHead h = ReadHead(r);
  // Even at 4 bytes a value, the file must hold every frame it declares (before allocating).
  if (h.frames > r.left() / (12 * uint64_t{h.markers.size()})) {
    r.Fail(FramesOfMarkers(h.frames, h.markers.size()));
  }
  Recording rec = SizedRecording(h.markers, h.rate_hz, h.frames);
  if (h.version < 3) {
    ReadDoubles(r, rec);
  } else {
    ReadSegments(r, rec);
  }
  SetResolution(h, rec);
  rec.path = path;
  rec.format = RecordingFormat::kFrames;
  return rec;
}

}  // namespace mocapnoise::server
