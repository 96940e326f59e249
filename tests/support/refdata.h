#pragma once
// Test helpers: locating ../shared/refdata and reading its Stable32 tables and data files.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocapnoise::testing {

// ../shared/refdata relative to the repository root (ctest runs tests from there), or
// nullopt when the folder is absent.
std::optional<std::filesystem::path> RefdataRoot();

// Binds `var` to the reference data folder. When it is absent the test skips, or fails in a
// build configured with -DMOCAPNOISE_REQUIRE_REFDATA=ON (CI).
#if MOCAPNOISE_REFDATA_REQUIRED
#define MOCAPNOISE_REFDATA_ABSENT() \
  GTEST_FAIL() << "../shared/refdata is absent (required: MOCAPNOISE_REQUIRE_REFDATA=ON)"
#else
#define MOCAPNOISE_REFDATA_ABSENT() \
  GTEST_SKIP() << "../shared/refdata is absent; reference test skipped"
#endif
#define MOCAPNOISE_REQUIRE_REFDATA(var)                  \
  auto var##_opt = ::mocapnoise::testing::RefdataRoot(); \
  if (!var##_opt) MOCAPNOISE_REFDATA_ABSENT();           \
  const std::filesystem::path var = *var##_opt

struct Stable32Row {
  int64_t m = 0;
  double tau_s = 0;
  int64_t terms = 0;
  int alpha = 0;
  double lo = 0, dev = 0, hi = 0;
};

struct Stable32Table {
  std::vector<Stable32Row> rows;
  bool frequency_data = false;  // header says "Frequency Data Points"
};

Stable32Table ReadStable32Table(const std::filesystem::path& path);

// Numbers of a data file (one per line, '#' comments), transparently gunzipped for .gz.
std::vector<double> ReadNumbers(const std::filesystem::path& path);

// Whole file as text (gunzipped for .gz).
std::string ReadText(const std::filesystem::path& path);

}  // namespace mocapnoise::testing
