// SpoolFile: the bytes on disk are exactly the bytes appended, whatever the chunking, on file
// systems with and without O_DIRECT; resume re-reads them; errors come back as errno.

#include "spool_file.h"

#include <gtest/gtest.h>
#include <signal.h>  // NOLINT(modernize-deprecated-headers): POSIX signals, not <csignal>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include "support/read_file.h"

namespace mocapnoise::server {
namespace {

namespace fs = std::filesystem;

using mocapnoise::testing::ReadAll;

std::string RandomBytes(std::mt19937_64& rng, size_t n) {
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(rng());
  return s;
}

class SpoolFileTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    const fs::path base = GetParam() == "build" ? fs::current_path() : fs::path("/dev/shm");
    if (!fs::is_directory(base)) GTEST_SKIP() << base << " does not exist on this machine";
    dir_ = base / ("spool_file_test." + std::to_string(::getpid()));
    fs::create_directories(dir_ / "uploads");
    fs::create_directories(dir_ / "recordings");
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

// Chunk sizes that mix whole blocks, a client's 1 MiB chunks, odd sizes and tiny tails.
size_t ChunkSize(std::mt19937_64& rng) {
  switch (rng() % 5) {
    case 0:
      return size_t{1} << 20;
    case 1:
      return 4096 * (1 + rng() % 300);
    case 2:
      return 1 + rng() % 100;
    case 3:
      return (size_t{1} << 20) + 4096;  // larger than the staging buffer
    default:
      return 1 + rng() % (3 << 19);
  }
}

TEST_P(SpoolFileTest, CommittedBytesEqualAppendedBytesForManyChunkings) {
  for (uint64_t seed = 1; seed <= 24; ++seed) {
    std::mt19937_64 rng(seed);
    const fs::path spool = dir_ / "uploads" / "x.part";
    const fs::path final_path = dir_ / "recordings" / ("x" + std::to_string(seed) + ".bin");
    SpoolFile f = SpoolFile::Create(spool.string());
    std::string expected;
    const int chunks = 1 + static_cast<int>(rng() % 12);
    for (int i = 0; i < chunks; ++i) {
      std::string chunk = RandomBytes(rng, ChunkSize(rng));
      ASSERT_EQ(f.Append(chunk.data(), chunk.size()), 0) << "seed " << seed;
      expected += chunk;
      ASSERT_EQ(f.size_bytes(), expected.size());
    }
    ASSERT_EQ(f.Commit(final_path.string()), 0);
    EXPECT_FALSE(fs::exists(spool));
    EXPECT_FALSE(f.is_open());
    ASSERT_EQ(fs::file_size(final_path), expected.size()) << "seed " << seed;
    EXPECT_TRUE(ReadAll(final_path) == expected) << "seed " << seed;
  }
}

TEST_P(SpoolFileTest, AlignedChunksStayDirectWhereTheFileSystemAllowsIt) {
  SpoolFile f = SpoolFile::Create((dir_ / "uploads" / "d.part").string());
  const bool direct_at_start = f.writes_direct();  // tmpfs takes O_DIRECT from Linux 6.6 on
  std::mt19937_64 rng(7);
  const std::string mib = RandomBytes(rng, size_t{1} << 20);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(f.Append(mib.data(), mib.size()), 0);
  EXPECT_EQ(f.writes_direct(), direct_at_start);
  ASSERT_EQ(f.Append(mib.data(), 1000), 0);  // the unaligned tail ends direct writing
  EXPECT_FALSE(f.writes_direct());
  ASSERT_EQ(f.Append(mib.data(), mib.size()), 0);
  const fs::path out = dir_ / "recordings" / "d.bin";
  ASSERT_EQ(f.Commit(out.string()), 0);
  EXPECT_TRUE(ReadAll(out) == mib + mib + mib + mib.substr(0, 1000) + mib);
}

TEST_P(SpoolFileTest, ResumeRereadsTheBytesAndAppendsAfterThem) {
  std::mt19937_64 rng(11);
  const std::string a = RandomBytes(rng, (size_t{1} << 20) + 123);
  const std::string b = RandomBytes(rng, 5000);
  const fs::path spool = dir_ / "uploads" / "r.part";
  {
    SpoolFile f = SpoolFile::Create(spool.string());
    ASSERT_EQ(f.Append(a.data(), a.size()), 0);
  }  // the call broke: closed, not committed
  std::string seen;
  SpoolFile f =
      SpoolFile::Resume(spool.string(), [&](const char* p, size_t n) { seen.append(p, n); });
  EXPECT_TRUE(seen == a);
  EXPECT_EQ(f.size_bytes(), a.size());
  ASSERT_EQ(f.Append(b.data(), b.size()), 0);
  const fs::path out = dir_ / "recordings" / "r.bin";
  ASSERT_EQ(f.Commit(out.string()), 0);
  EXPECT_TRUE(ReadAll(out) == a + b);
}

TEST_P(SpoolFileTest, CommitIntoAMissingDirectoryReportsItAndKeepsTheSpool) {
  const fs::path spool = dir_ / "uploads" / "m.part";
  SpoolFile f = SpoolFile::Create(spool.string());
  ASSERT_EQ(f.Append("abc", 3), 0);
  EXPECT_EQ(f.Commit((dir_ / "no-such-dir" / "m.bin").string()), ENOENT);
  EXPECT_TRUE(fs::exists(spool));
}

TEST_P(SpoolFileTest, AWriteThatCannotCompleteReturnsItsErrno) {
  // A file-size limit stands in for a full disk: the write fails with EFBIG instead of ENOSPC.
  ::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  ::getrlimit(RLIMIT_FSIZE, &old);
  rlimit lim = old;
  lim.rlim_cur = 3 << 20;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &lim), 0);
  SpoolFile f = SpoolFile::Create((dir_ / "uploads" / "f.part").string());
  std::mt19937_64 rng(3);
  const std::string mib = RandomBytes(rng, size_t{1} << 20);
  int err = 0;
  for (int i = 0; i < 5 && err == 0; ++i) err = f.Append(mib.data(), mib.size());
  ::setrlimit(RLIMIT_FSIZE, &old);
  EXPECT_EQ(err, EFBIG);
  EXPECT_LE(f.size_bytes(), uint64_t{3} << 20);
}

TEST(SpoolFile, CreateInAMissingDirectoryThrowsNamingThePath) {
  try {
    SpoolFile::Create("/nonexistent-dir-for-test/x.part");
    FAIL() << "no exception";
  } catch (const std::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir-for-test/x.part"), std::string::npos);
  }
}

// A write that failed part way (a full disk) is cut back to what was committed: later
// appends continue from there, direct or buffered, and the file holds exactly those bytes.
TEST_P(SpoolFileTest, TruncateCutsBackToTheCommittedBytesAndAppendsContinueThere) {
  for (uint64_t seed = 0; seed < 6; ++seed) {
    std::mt19937_64 rng(seed);
    const std::string kept = RandomBytes(rng, 4096 * (1 + seed) + seed * 777);
    const std::string dropped = RandomBytes(rng, 70000 + seed * 4096);
    const std::string rest = RandomBytes(rng, 300000 + seed);
    const fs::path spool = dir_ / "uploads" / ("t" + std::to_string(seed) + ".part");
    SpoolFile f = SpoolFile::Create(spool.string());
    ASSERT_EQ(f.Append(kept.data(), kept.size()), 0);
    ASSERT_EQ(f.Append(dropped.data(), dropped.size()), 0);
    ASSERT_EQ(f.Truncate(kept.size()), 0);
    EXPECT_EQ(f.size_bytes(), kept.size());
    EXPECT_EQ(fs::file_size(spool), kept.size());
    ASSERT_EQ(f.Append(rest.data(), rest.size()), 0);
    const fs::path out = dir_ / "recordings" / ("t" + std::to_string(seed) + ".bin");
    ASSERT_EQ(f.Commit(out.string()), 0);
    EXPECT_EQ(ReadAll(out), kept + rest) << "seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(FileSystems, SpoolFileTest, ::testing::Values("build", "tmpfs"));

}  // namespace
}  // namespace mocapnoise::server
