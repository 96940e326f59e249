#include "frames_file.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "mocapnoise/error.h"

namespace mocapnoise::server {

namespace {
constexpr char kMagic[8] = {'M', 'N', 'F', 'R', 'A', 'M', 'E', 'S'};
constexpr uint64_t kAlignBytes = 4096;  // version 2: positions start on this boundary

template <typename T>
void Put(std::string& out, T v) {
  static_assert(std::endian::native == std::endian::little);
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}
}  // namespace

std::string FramesFileHead(const std::vector<std::string>& markers, double rate_hz, uint64_t frames,
                           uint64_t* frames_offset) {
  std::string head(kMagic, sizeof kMagic);
  Put<uint32_t>(head, 2);
  Put<double>(head, rate_hz);
  Put<uint32_t>(head, static_cast<uint32_t>(markers.size()));
  for (const std::string& m : markers) {
    Put<uint32_t>(head, static_cast<uint32_t>(m.size()));
    head += m;
  }
  *frames_offset = head.size();
  Put<uint64_t>(head, frames);
  head.resize((head.size() + kAlignBytes - 1) / kAlignBytes * kAlignBytes, '\0');
  return head;
}

Recording FramesToRecording(const std::vector<std::string>& markers, double rate_hz,
                            uint64_t frames, const std::function<const double*(uint64_t)>& frame) {
  Recording rec;
  rec.rate_hz = rate_hz;
  rec.frames = frames;
  const size_t nm = markers.size();
  rec.markers.resize(nm);
  for (size_t k = 0; k < nm; ++k) {
    MarkerTrack& t = rec.markers[k];
    t.label = markers[k];
    t.x.resize(frames);
    t.y.resize(frames);
    t.z.resize(frames);
    t.flags.resize(frames);
  }
  for (uint64_t f = 0; f < frames; ++f) {  // frame-major: one pass over the positions
    const double* p = frame(f);
    for (size_t k = 0; k < nm; ++k, p += 3) {
      MarkerTrack& t = rec.markers[k];
      t.x[f] = p[0];
      t.y[f] = p[1];
      t.z[f] = p[2];
      const bool ok = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      t.flags[f] = ok ? kSampleValid : 0;
    }
  }
  return rec;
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
  if (version != 1 && version != 2) fail("version 1 or 2");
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
  if (version == 2) {
    const uint64_t data_at = (pos + kAlignBytes - 1) / kAlignBytes * kAlignBytes;
    if (data_at > size) fail("the head's padding to a multiple of 4096 bytes");
    in.seekg(static_cast<std::streamoff>(data_at));
    pos = data_at;
  }
  const uint64_t per_frame = 24 * uint64_t{count};
  if (frames > (size - pos) / per_frame || size - pos != frames * per_frame) {
    fail(std::to_string(frames) + " frames of " + std::to_string(count) + " markers");
  }
  std::vector<double> positions(frames * 3 * count);
  read(positions.data(), frames * per_frame);
  const size_t per_frame_doubles = 3 * size_t{count};
  Recording rec = FramesToRecording(markers, rate_hz, frames, [&](uint64_t f) {
    return positions.data() + f * per_frame_doubles;
  });
  rec.path = path;
  rec.format = RecordingFormat::kFrames;
  return rec;
}

}  // namespace mocapnoise::server
