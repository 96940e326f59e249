// The frames file (frames_file.h) as the stream writes it: every bit sent comes back from
// version 3, whatever mixes of float32-exact and other values the batches carry, and its
// segments take 4 bytes a value exactly where every value of a block is a float32; versions 1
// and 2 still read; a newer version, a truncated or a corrupt segment is refused naming the
// byte.

#include "frames_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "block_spooler.h"
#include "frame_blocks.h"
#include "mocapnoise/error.h"
#include "spool_file.h"

namespace mocapnoise::server {
namespace {

namespace fs = std::filesystem;

bool SameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

class FramesFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::current_path() / ("frames_file_test." + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "f.mnframes").string();
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void Write(const std::string& bytes) const {
    std::ofstream(path_, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  }
  fs::path dir_;
  std::string path_;
};

// A stream's values: positions near 1 m that are float32 values (as a C3D's), NaN occlusions
// and -0; in some batches some values are made doubles no float32 holds (the next double
// above a float32, or a NaN with a payload below float32's bits). *inexact[f] is set for
// the frames that hold one: the truth the file's segment widths are checked against.
std::vector<double> StreamValues(std::mt19937_64& rng, uint64_t frames, size_t markers,
                                 std::vector<bool>* inexact) {
  std::normal_distribution<double> noise(0.0, 0.05);
  const size_t per_frame = 3 * markers;
  std::vector<double> v(frames * per_frame);
  inexact->assign(frames, false);
  for (size_t i = 0; i < v.size(); ++i) {
    v[i] = static_cast<double>(static_cast<float>(1000.0 * double(i % 3) + noise(rng)));
    if (rng() % 1000 == 0) v[i] = std::numeric_limits<double>::quiet_NaN();
    if (rng() % 5000 == 0) v[i] = -0.0;
  }
  // Runs of frames with inexact values, at random places (some blocks get none).
  for (int run = 0, runs = int(rng() % 4); run < runs; ++run) {
    const uint64_t f0 = rng() % frames, n = 1 + rng() % 3000;
    for (uint64_t f = f0; f < std::min(frames, f0 + n); ++f) {
      if (rng() % 3 != 0) continue;
      double& x = v[f * per_frame + rng() % per_frame];
      x = rng() % 10 == 0 ? std::bit_cast<double>(uint64_t{0x7ff8000000000001})
                          : std::nextafter(x, std::numeric_limits<double>::infinity());
      (*inexact)[f] = true;
    }
  }
  return v;
}

// As the stream's call does it (stream_reactor.cc): the head, batches appended (float32 ones
// where every value of the batch is one, as the client sends them, else doubles, exact float32
// values among them too), whole blocks written by the spooler, the rest at the close, the
// frame count patched.
TEST_F(FramesFileTest, Version3ReturnsEveryBitSentAndNarrowsExactlyTheFloatBlocks) {
  int blocks_f32 = 0, blocks_f64 = 0;
  for (uint64_t seed = 1; seed <= 16; ++seed) {
    std::mt19937_64 rng(seed);
    const size_t markers = 1 + rng() % 6;
    const size_t per_frame = 3 * markers;
    FrameBlocks blocks(markers);
    const uint64_t fpb = blocks.frames_per_block();
    const uint64_t frames = 3 + fpb * (rng() % 4) + rng() % 9000;
    std::vector<bool> inexact;
    const std::vector<double> all = StreamValues(rng, frames, markers, &inexact);
    std::vector<std::string> names;
    for (size_t k = 0; k < markers; ++k) names.push_back("M" + std::to_string(k));
    uint64_t count_at = 0;
    const std::string head = FramesFileHead(names, 240.0, 0, &count_at);
    const std::string part = (dir_ / "s.part").string();
    SpoolFile file = SpoolFile::Create(part);
    ASSERT_EQ(file.Append(head.data(), head.size()), 0);
    uint64_t written = 0;
    {
      BlockSpooler spooler(file, blocks, 0);
      for (uint64_t done = 0; done < frames;) {
        const uint64_t n = std::min<uint64_t>(frames - done, 1 + rng() % 9000);
        const double* d = all.data() + done * per_frame;
        bool batch_exact = true;
        for (uint64_t f = done; f < done + n; ++f) batch_exact &= !inexact[f];
        if (batch_exact && rng() % 2 == 0) {
          const std::vector<float> f32(d, d + n * per_frame);
          blocks.Append(f32.data(), n);
        } else {
          blocks.Append(d, n);
        }
        done += n;
        ASSERT_EQ(spooler.Stored(done), 0);
      }
      ASSERT_EQ(spooler.Finish(&written), 0);
    }
    ASSERT_EQ(written, frames / fpb * fpb);
    const FrameBlocks::View v = blocks.Snapshot();
    ASSERT_EQ(AppendFrameSegments(file, v, written, frames), 0);
    ASSERT_EQ(file.Patch(count_at, &frames, sizeof frames), 0);
    ASSERT_EQ(file.Commit(path_), 0);

    // Size: the head, and per segment its head and 4 bytes a value unless a frame of it
    // was made inexact.
    uint64_t expected = head.size();
    for (uint64_t f0 = 0; f0 < frames; f0 += fpb) {
      const uint64_t n = std::min(fpb, frames - f0);
      bool f32 = true;
      for (uint64_t f = f0; f < f0 + n; ++f) f32 &= !inexact[f];
      ++(f32 ? blocks_f32 : blocks_f64);
      expected += kFramesFileAlignBytes + n * per_frame * (f32 ? 4 : 8);
    }
    EXPECT_EQ(fs::file_size(path_), expected) << "seed " << seed;

    const Recording rec = ReadFramesFile(path_);
    ASSERT_EQ(rec.frames, frames);
    EXPECT_EQ(rec.rate_hz, 240.0);
    ASSERT_EQ(rec.markers.size(), markers);
    for (uint64_t f = 0; f < frames; ++f) {
      for (size_t k = 0; k < markers; ++k) {
        const double* p = all.data() + f * per_frame + 3 * k;
        const MarkerTrack& t = rec.markers[k];
        ASSERT_TRUE(SameBits(t.x[f], p[0]) && SameBits(t.y[f], p[1]) && SameBits(t.z[f], p[2]))
            << "seed " << seed << " frame " << f << " marker " << k;
        ASSERT_EQ(t.valid(f), std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
      }
    }
  }
  EXPECT_GT(blocks_f32, 10);  // both kinds were exercised
  EXPECT_GT(blocks_f64, 10);
}

// The head of a version-1 or 2 file, as servers before version 3 wrote it.
std::string OldHead(uint32_t version, const std::vector<std::string>& markers, double rate_hz,
                    uint64_t frames) {
  std::string bytes = "MNFRAMES";
  auto put = [&](auto v) { bytes.append(reinterpret_cast<const char*>(&v), sizeof v); };
  put(version);
  put(rate_hz);
  put(uint32_t(markers.size()));
  for (const std::string& m : markers) {
    put(uint32_t(m.size()));
    bytes += m;
  }
  put(frames);
  if (version == 2) bytes.resize((bytes.size() + 4095) / 4096 * 4096, '\0');
  return bytes;
}

TEST_F(FramesFileTest, Version2FilesAreStillRead) {
  std::mt19937_64 rng(9);
  const std::vector<std::string> markers = {"LASI", "RASI", "with space"};
  const uint64_t frames = 50000;
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> all(frames * 9);
  for (double& x : all) x = 1000.0 + noise(rng);  // not float32 values
  all[7] = std::numeric_limits<double>::quiet_NaN();
  std::string bytes = OldHead(2, markers, 119.88, frames);
  bytes.append(reinterpret_cast<const char*>(all.data()), all.size() * sizeof(double));
  Write(bytes);
  const Recording rec = ReadFramesFile(path_);
  ASSERT_EQ(rec.frames, frames);
  EXPECT_EQ(rec.rate_hz, 119.88);
  ASSERT_EQ(rec.markers.size(), 3u);
  EXPECT_EQ(rec.markers[2].label, "with space");
  for (uint64_t f = 0; f < frames; ++f) {
    for (size_t k = 0; k < 3; ++k) {
      const double* p = all.data() + (f * 3 + k) * 3;
      ASSERT_TRUE(SameBits(rec.markers[k].x[f], p[0]) && SameBits(rec.markers[k].y[f], p[1]) &&
                  SameBits(rec.markers[k].z[f], p[2]))
          << "frame " << f << " marker " << k;
    }
  }
  EXPECT_FALSE(rec.markers[2].valid(0));  // value 7: frame 0, marker 2, y
  EXPECT_TRUE(rec.markers[1].valid(0));
}

TEST_F(FramesFileTest, Version1FilesAreStillRead) {
  std::string bytes = OldHead(1, {"A"}, 100.0, 4);
  for (int i = 0; i < 12; ++i) {
    const double v = 0.5 * i;
    bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  Write(bytes);
  const Recording rec = ReadFramesFile(path_);
  ASSERT_EQ(rec.frames, 4u);
  EXPECT_EQ(rec.markers[0].z[3], 0.5 * 11);
}

// Expects ReadFramesFile(path_) to throw an InputError at byte `at` whose text has `words`.
void ExpectRefused(const std::string& path, uint64_t at, const std::string& words) {
  try {
    ReadFramesFile(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.position().kind, FilePosition::Kind::kByte);
    EXPECT_EQ(e.position().byte_offset, at) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST_F(FramesFileTest, ANewerVersionIsRefusedNamingIt) {
  std::string bytes = OldHead(2, {"A"}, 100.0, 4);
  const uint32_t five = 5;
  std::memcpy(bytes.data() + 8, &five, sizeof five);
  bytes.append(4 * 24, '\0');
  Write(bytes);
  ExpectRefused(path_, 8, "version 1 to 4 (got 5");
}

// Version 4 keeps the stream's resolution (StreamHeader.resolution_mm): none, a value, a
// stated value, or the smallest step of all the positions (rows of text, as their CSV's
// reader finds it); an unknown kind or a negative step is refused at its byte.
TEST_F(FramesFileTest, Version4KeepsTheStreamsResolution) {
  const std::vector<double> values = {10.0, 20.0, 30.0,  10.1, 20.0, 30.0,
                                      10.0, 20.0, 30.25, 10.1, 20.0, 30.0};
  using Kind = FramesResolution::Kind;
  struct Case {
    FramesResolution in;
    double resolution;
    bool stated;
  };
  for (const Case& c :
       {Case{{Kind::kNone, 0}, 0, false}, Case{{Kind::kValue, 0.01}, 0.01, false},
        Case{{Kind::kStated, 0.02}, 0.02, true}, Case{{Kind::kFromValues, 0}, 0.1, false}}) {
    uint64_t count_at = 0;
    std::string head = FramesFileHead({"A"}, 100.0, 4, &count_at, c.in);
    std::string segment;
    ASSERT_EQ(EmitSegment(values.data(), false, 4, 3,
                          [&](const char* p, size_t n) {
                            segment.append(p, n);
                            return 0;
                          }),
              0);
    Write(head + segment);
    const Recording rec = ReadFramesFile(path_);
    // The smallest step of x: 0.1 (in rounding: 10.1 - 10.0), z's 0.25 is larger.
    EXPECT_NEAR(rec.resolution, c.resolution, 1e-12) << int(c.in.kind);
    EXPECT_EQ(rec.resolution_stated, c.stated) << int(c.in.kind);
    EXPECT_EQ(rec.markers[0].z[2], 30.25);
    if (c.in.kind != Kind::kFromValues) continue;
    std::string bad_kind = head;
    const uint32_t nine = 9;
    std::memcpy(bad_kind.data() + count_at + 16, &nine, sizeof nine);
    Write(bad_kind + segment);
    ExpectRefused(path_, count_at + 16, "a resolution kind of 0 to 3");
    std::string bad_step = head;
    const double negative = -1;
    std::memcpy(bad_step.data() + count_at + 8, &negative, sizeof negative);
    Write(bad_step + segment);
    ExpectRefused(path_, count_at + 8, "a resolution of 0 or more mm");
  }
}

TEST_F(FramesFileTest, ATruncatedOrCorruptSegmentNamesTheByte) {
  uint64_t count_at = 0;
  std::string head = FramesFileHead({"A"}, 100.0, 0, &count_at);
  const uint64_t frames = 10;
  std::memcpy(head.data() + count_at, &frames, sizeof frames);
  std::vector<double> values(30, 1.0 / 3.0);  // not float32: an f64 segment
  std::string segment;
  ASSERT_EQ(EmitSegment(values.data(), false, frames, 3,
                        [&](const char* p, size_t n) {
                          segment.append(p, n);
                          return 0;
                        }),
            0);
  ASSERT_EQ(segment.size(), 4096u + 240u);
  Write(head + segment.substr(0, segment.size() - 24));  // one frame short
  ExpectRefused(path_, 2 * 4096, "10 frames of 1 markers (8 bytes a value)");
  std::string bad = segment;
  bad[0] = 'X';
  Write(head + bad);
  ExpectRefused(path_, 4096, "a segment head (MNSEGMNT) after frame 0");
  Write(head + segment + segment);  // more than the head declares
  ExpectRefused(path_, 2 * 4096 + 240, "the end of the file after 10 frames");
  Write(head + segment);
  EXPECT_EQ(ReadFramesFile(path_).markers[0].z[9], 1.0 / 3.0);
}

}  // namespace
}  // namespace mocapnoise::server
