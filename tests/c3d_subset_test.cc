// Reading only the markers and axes some channels need (ReadOptions::channels) gives exactly the
// values of reading them all, and the same static-check figures, for every C3D processor and
// storage: files made by our writer, and the real files of ../shared/refdata/c3d/ (each
// processor type is among them).

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "mocapnoise/channels.h"
#include "mocapnoise/io.h"
#include "mocapnoise/static_check.h"
#include "support/refdata.h"

namespace mocapnoise {
namespace {

// Bitwise, so that NaN gaps compare equal.
template <typename T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

void ExpectSameCheck(const StaticCheck& a, const StaticCheck& b, const std::string& what) {
  EXPECT_EQ(a.verdict, b.verdict) << what;
  EXPECT_EQ(a.reason, b.reason) << what;
  EXPECT_EQ(a.worst_marker, b.worst_marker) << what;
  EXPECT_EQ(a.max_displacement_mm, b.max_displacement_mm) << what;
  ASSERT_EQ(a.markers.size(), b.markers.size()) << what;
  for (size_t i = 0; i < a.markers.size(); ++i) {
    EXPECT_EQ(a.markers[i].label, b.markers[i].label) << what;
    EXPECT_EQ(a.markers[i].valid, b.markers[i].valid) << what;
    EXPECT_EQ(a.markers[i].displacement_mm, b.markers[i].displacement_mm) << what;
    EXPECT_EQ(a.markers[i].drift_mm_per_s, b.markers[i].drift_mm_per_s) << what;
    EXPECT_EQ(a.markers[i].excursion_mm, b.markers[i].excursion_mm) << what;
  }
}

void ExpectSubsetMatches(const Recording& all, const std::vector<std::string>& channels,
                         const Recording& some, const std::string& what) {
  ASSERT_EQ(all.markers.size(), some.markers.size()) << what;
  ASSERT_EQ(all.frames, some.frames) << what;
  std::vector<std::string> labels;
  for (const MarkerTrack& m : all.markers) labels.push_back(m.label);
  const std::vector<bool> need = MarkersNeeded(labels, channels);
  const std::vector<uint8_t> axes = AxesNeeded(labels, channels);
  int decoded = 0;
  for (size_t p = 0; p < all.markers.size(); ++p) {
    const MarkerTrack &a = all.markers[p], &s = some.markers[p];
    EXPECT_EQ(a.label, s.label) << what;
    EXPECT_EQ(need[p], axes[p] != 0) << what;
    if (!need[p]) {
      EXPECT_TRUE(s.x.empty() && s.y.empty() && s.z.empty() && s.flags.empty()) << what;
      EXPECT_FALSE(s.stillness.has_value()) << what;
      continue;
    }
    ++decoded;
    // An axis no channel reads is left empty; the others are the full read's, bit for bit.
    EXPECT_TRUE(SameBits((axes[p] & kAxisX) ? a.x : std::vector<double>(), s.x) &&
                SameBits((axes[p] & kAxisY) ? a.y : std::vector<double>(), s.y) &&
                SameBits((axes[p] & kAxisZ) ? a.z : std::vector<double>(), s.z))
        << what << " " << a.label;
    EXPECT_TRUE(SameBits(a.flags, s.flags) && SameBits(a.residual, s.residual)) << what;
    // The reader computes the static check's figures where it leaves an axis out (checked
    // against CheckStatic on the whole tracks below); a whole track needs none.
    EXPECT_FALSE(a.stillness.has_value()) << what;
    EXPECT_EQ(s.stillness.has_value(), axes[p] != kAllAxes) << what;
  }
  EXPECT_GT(decoded, 0) << what;
  for (const std::string& c : ResolveChannels(all, channels)) {
    EXPECT_TRUE(SameBits(ExtractChannel(all, c), ExtractChannel(some, c))) << what << " " << c;
  }
  // The static check of the subset: the decoded markers' figures of the full read.
  Recording decoded_only = all;
  std::erase_if(decoded_only.markers, [&](const MarkerTrack& m) {
    return !need[size_t(&m - decoded_only.markers.data())];
  });
  ExpectSameCheck(CheckStatic(decoded_only, {}), CheckStatic(some, {}), what);
}

// Channel lists that need one axis, two axes of one marker, a pair (dist), a whole marker and
// the last marker.
std::vector<std::vector<std::string>> SubsetsOf(const Recording& rec) {
  const size_t n = rec.markers.size();
  const std::string& first = rec.markers[0].label;
  const std::string& last = rec.markers[n - 1].label;
  std::vector<std::vector<std::string>> out = {
      {first + ".x"}, {first + ".z", first + ".y"}, {last}, {last + ".z", first + ".y"}};
  if (n > 2) out.push_back({"dist(" + rec.markers[1].label + ", " + last + ")"});
  return out;
}

Recording Synthetic(size_t markers, size_t frames) {
  Recording rec;
  rec.rate_hz = 100;
  rec.frames = frames;
  for (size_t p = 0; p < markers; ++p) {
    MarkerTrack m;
    m.label = "M" + std::to_string(p + 1);
    for (size_t f = 0; f < frames; ++f) {
      const bool gap = (f * 7 + p) % 13 == 0;
      const double v = gap ? std::nan("") : 10.0 * double(p) + 0.01 * double((f * 31 + p) % 997);
      m.x.push_back(v);
      m.y.push_back(gap ? v : -v);
      m.z.push_back(gap ? v : v + 100);
      m.flags.push_back(gap ? 0 : (f % 5 == 0 ? kSampleValid | kSampleModelled : kSampleValid));
      m.residual.push_back(gap ? -1.0f : (f % 5 == 0 ? 0.0f : 0.5f));
    }
    rec.markers.push_back(std::move(m));
  }
  return rec;
}

// Calls f(bytes, what) with the source written by our writer for every processor type and
// storage.
template <typename F>
void ForEachEncoding(const Recording& source, F f) {
  for (C3dProcessor proc : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kMips}) {
    for (C3dStorage storage : {C3dStorage::kInt16, C3dStorage::kFloat}) {
      C3dWriteOptions w;
      w.processor = proc;
      w.storage = storage;
      const std::vector<uint8_t> bytes = EncodeC3d(source, w);
      const std::string what =
          "processor " + std::to_string(int(proc)) + " storage " + std::to_string(int(storage));
      f(bytes, what);
    }
  }
}

TEST(C3dSubset, EveryProcessorAndStorageFromOurWriter) {
  const Recording source = Synthetic(5, 3001);  // more than one block of frames
  ForEachEncoding(source, [](const std::vector<uint8_t>& bytes, const std::string& what) {
    const Recording all = ReadC3d(bytes, what);
    for (const auto& channels : SubsetsOf(all)) {
      ReadOptions o;
      o.channels = channels;
      ExpectSubsetMatches(all, channels, ReadC3d(bytes, what, o), what);
    }
  });
}

TEST(C3dSubset, RealFilesThroughTheMappedReader) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  int files = 0;
  bool seen_proc[3] = {false, false, false}, seen_storage[2] = {false, false};
  for (const auto& e : std::filesystem::directory_iterator(root / "c3d")) {
    if (e.path().extension() != ".c3d" || e.path().filename() == "bad_parameter_section.c3d") {
      continue;
    }
    const std::string path = e.path().string();
    const Recording all = ReadRecording(path);
    ASSERT_TRUE(all.c3d.has_value());
    seen_proc[int(all.c3d->processor)] = true;
    seen_storage[int(all.c3d->storage)] = true;
    for (const auto& channels : SubsetsOf(all)) {
      ReadOptions o;
      o.channels = channels;
      ExpectSubsetMatches(all, channels, ReadRecording(path, o), path);
    }
    ++files;
  }
  EXPECT_GE(files, 10);
  EXPECT_TRUE(seen_proc[0] && seen_proc[1] && seen_proc[2]);
  EXPECT_TRUE(seen_storage[0] && seen_storage[1]);
}

// Without residuals (ReadOptions::residuals, as analyze reads): the same coordinates, flags,
// counts and warnings, and empty residual tracks, for every processor and storage.
TEST(C3dSubset, WithoutResidualsTheRestIsTheSame) {
  const Recording source = Synthetic(4, 2500);
  ForEachEncoding(source, [](const std::vector<uint8_t>& bytes, const std::string& what) {
    const Recording all = ReadC3d(bytes, what);
    for (const std::vector<std::string>& channels :
         std::vector<std::vector<std::string>>{{}, {"M2.y"}}) {
      ReadOptions o;
      o.channels = channels;
      // The sample counts cover the decoded markers: compared with the same channels.
      const Recording with = ReadC3d(bytes, what, o);
      o.residuals = false;
      const Recording some = ReadC3d(bytes, what, o);
      ASSERT_EQ(all.markers.size(), some.markers.size()) << what;
      EXPECT_EQ(all.warnings, some.warnings) << what;
      ASSERT_TRUE(with.c3d && some.c3d) << what;
      EXPECT_EQ(with.c3d->modelled_samples, some.c3d->modelled_samples) << what;
      EXPECT_EQ(with.c3d->invalid_samples, some.c3d->invalid_samples) << what;
      const std::vector<bool> need = MarkersNeeded(
          [&] {
            std::vector<std::string> labels;
            for (const MarkerTrack& m : all.markers) labels.push_back(m.label);
            return labels;
          }(),
          channels);
      for (size_t p = 0; p < all.markers.size(); ++p) {
        const MarkerTrack &a = with.markers[p], &s = some.markers[p];
        EXPECT_TRUE(s.residual.empty()) << what;
        if (!need[p]) continue;
        EXPECT_FALSE(a.residual.empty()) << what;
        EXPECT_TRUE(SameBits(a.x, s.x) && SameBits(a.y, s.y) && SameBits(a.z, s.z) &&
                    SameBits(a.flags, s.flags))
            << what << " " << a.label;
      }
    }
  });
}

// The mapped reader and the in-memory one agree (same values, same warnings).
TEST(C3dSubset, MappedAndInMemoryReadersAgree) {
  const Recording source = Synthetic(3, 70000);  // long trial words
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "mocapnoise_c3d_subset_test.c3d";
  WriteC3d(source, path.string());
  const std::vector<uint8_t> bytes = EncodeC3d(source);
  const Recording mapped = ReadRecording(path.string());
  const Recording memory = ReadC3d(bytes, path.string());
  std::filesystem::remove(path);
  ExpectSubsetMatches(memory, {}, mapped, "mapped");
  EXPECT_EQ(mapped.warnings, memory.warnings);
}

}  // namespace
}  // namespace mocapnoise
