#include "frames_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mocapnoise/error.h"

namespace mocapnoise::server {

namespace {
constexpr char kMagic[8] = {'M', 'N', 'F', 'R', 'A', 'M', 'E', 'S'};

template <typename T>
void Put(std::string& out, T v) {
  static_assert(std::endian::native == std::endian::little);
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}
}  // namespace

void WriteFramesFile(const std::string& path, const std::vector<std::string>& markers,
                     double rate_hz, const std::vector<double>& positions_mm, uint64_t frames) {
  std::string head(kMagic, sizeof kMagic);
  Put<uint32_t>(head, 1);
  Put<double>(head, rate_hz);
  Put<uint32_t>(head, static_cast<uint32_t>(markers.size()));
  for (const std::string& m : markers) {
    Put<uint32_t>(head, static_cast<uint32_t>(m.size()));
    head += m;
  }
  Put<uint64_t>(head, frames);
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) throw std::runtime_error("cannot create " + path);
  auto write_all = [&](const char* p, size_t n) {
    while (n > 0) {
      ssize_t w = ::write(fd, p, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        ::close(fd);
        throw std::runtime_error("cannot write " + path);
      }
      p += w;
      n -= static_cast<size_t>(w);
    }
  };
  write_all(head.data(), head.size());
  write_all(reinterpret_cast<const char*>(positions_mm.data()),
            positions_mm.size() * sizeof(double));
  if (::fsync(fd) != 0) {
    ::close(fd);
    throw std::runtime_error("cannot fsync " + path);
  }
  ::close(fd);
}

Recording ReadFramesFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t pos = 0;
  auto fail = [&](const std::string& expected) -> void {
    throw InputError(path, FilePosition::Byte(pos), expected, "something else");
  };
  auto get = [&]<typename T>(T* v) {
    if (bytes.size() - pos < sizeof(T)) fail("more bytes (the file is truncated)");
    std::memcpy(v, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
  };
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    fail("the MNFRAMES signature");
  }
  pos = sizeof kMagic;
  uint32_t version = 0, markers = 0;
  double rate_hz = 0;
  get(&version);
  if (version != 1) fail("version 1");
  get(&rate_hz);
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) fail("a positive rate in Hz");
  get(&markers);
  if (markers == 0 || markers > 100000) fail("a marker count of 1 to 100000");
  Recording rec;
  rec.path = path;
  rec.format = "frames";
  rec.rate_hz = rate_hz;
  for (uint32_t k = 0; k < markers; ++k) {
    uint32_t len = 0;
    get(&len);
    if (len > bytes.size() - pos) fail("a marker name inside the file");
    MarkerTrack t;
    t.label = bytes.substr(pos, len);
    pos += len;
    rec.markers.push_back(std::move(t));
  }
  uint64_t frames = 0;
  get(&frames);
  if (frames > (bytes.size() - pos) / (24 * markers) ||
      (bytes.size() - pos) != frames * 24 * markers) {
    fail(std::to_string(frames) + " frames of " + std::to_string(markers) + " markers");
  }
  rec.frames = frames;
  const char* data = bytes.data() + pos;
  for (uint32_t k = 0; k < markers; ++k) {
    MarkerTrack& t = rec.markers[k];
    t.x.resize(frames);
    t.y.resize(frames);
    t.z.resize(frames);
    t.flags.resize(frames);
    for (uint64_t f = 0; f < frames; ++f) {
      double p[3];
      std::memcpy(p, data + (f * markers + k) * 24, 24);
      t.x[f] = p[0];
      t.y[f] = p[1];
      t.z[f] = p[2];
      bool ok = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      t.flags[f] = ok ? kSampleValid : 0;
    }
  }
  return rec;
}

}  // namespace mocapnoise::server
