// Read throughput of ReadRecording against the physical baselines of the same bytes, measured
// in the same process: read(2) of the file into a reused buffer (the page cache's speed) and a
// memcpy of the file's bytes. All in CPU seconds (user + system) of this process.
// Usage: read_timing FILE [REPEATS] [CHANNELS] — CHANNELS as --channels (comma list).
// Prints one JSON line: bytes, best seconds and GB/s of each, peak RSS.

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "mocapnoise/io.h"

namespace {

// CPU time of the process, user + system (page faults and copies from the page cache are
// system time): the machine is shared, and wall time would count other processes' turns.
double Now() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// One read(2) pass over the file into `buf` (sized once): page cache to user memory.
double ReadPass(const char* path, std::vector<char>& buf) {
  const double t0 = Now();
  const int fd = ::open(path, O_RDONLY);
  if (fd < 0) return 0;
  for (;;) {
    const ssize_t got = ::read(fd, buf.data(), buf.size());
    if (got <= 0) break;
  }
  ::close(fd);
  return Now() - t0;
}

double PeakRssMib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: read_timing FILE [REPEATS] [CHANNELS]\n");
    return 2;
  }
  const char* path = argv[1];
  const int repeats = argc > 2 ? std::stoi(argv[2]) : 5;
  mocapnoise::ReadOptions options;
  if (argc > 3) {
    std::stringstream list(argv[3]);
    for (std::string c; std::getline(list, c, ',');) options.channels.push_back(c);
  }
  double ours = 1e300, cat = 1e300, copy = 1e300;
  size_t bytes = 0, frames = 0;
  {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    bytes = size_t(in.tellg());
  }
  std::vector<char> buf(size_t{1} << 20);  // cat's block size order
  std::vector<char> src(bytes, 1), dst(bytes, 0);
  for (int r = 0; r < repeats; ++r) {
    cat = std::min(cat, ReadPass(path, buf));
    double t0 = Now();
    std::memcpy(dst.data(), src.data(), bytes);
    copy = std::min(copy, Now() - t0);
    t0 = Now();
    const mocapnoise::Recording rec = mocapnoise::ReadRecording(path, options);
    ours = std::min(ours, Now() - t0);
    frames = rec.frames;
  }
  src = {};
  dst = {};
  const double gb = double(bytes) / 1e9;
  std::printf(
      "{\"bytes\": %zu, \"frames\": %zu, \"read_s\": %.4f, \"read_GBps\": %.3f, "
      "\"cat_s\": %.4f, \"cat_GBps\": %.3f, \"memcpy_s\": %.4f, \"memcpy_GBps\": %.3f, "
      "\"ratio_to_cat\": %.3f, \"peak_rss_mib\": %.1f}\n",
      bytes, frames, ours, gb / ours, cat, gb / cat, copy, gb / copy, cat / ours, PeakRssMib());
}
