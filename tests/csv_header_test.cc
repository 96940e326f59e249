// Plain CSV headers as RFC 4180 quotes them, as our own CSV output writes names with commas or
// quotes: the reader takes them back, and a broken quote is an error at its line and column.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {
namespace {

std::string WriteCsv(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("mocapnoise_csv_header_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path.string();
}

TEST(CsvHeader, QuotedNamesWithCommasAndQuotesAreOneColumnEach) {
  std::string body = "t_s,\"pos,a [mm]\", \"say \"\"hi\"\" [mm]\" ,plain [mm]\n";
  for (int i = 0; i < 50; ++i) {
    body += std::to_string(i * 0.01) + "," + std::to_string(1.0 + i) + "," +
            std::to_string(2.0 * i) + "," + std::to_string(-1.0 * i) + "\n";
  }
  const Recording rec = ReadRecording(WriteCsv("quoted.csv", body));
  ASSERT_EQ(rec.columns.size(), 3u);
  EXPECT_EQ(rec.columns[0].name, "pos,a [mm]");
  EXPECT_EQ(rec.columns[0].unit, "mm");
  EXPECT_EQ(rec.columns[1].name, "say \"hi\" [mm]");
  EXPECT_EQ(rec.columns[2].name, "plain [mm]");
  EXPECT_DOUBLE_EQ(rec.columns[0].values[7], 8.0);
  EXPECT_DOUBLE_EQ(rec.columns[2].values[7], -7.0);
  EXPECT_NEAR(rec.rate_hz, 100.0, 1e-9);
}

TEST(CsvHeader, AnUnterminatedQuoteNamesTheLineAndColumn) {
  const std::string path = WriteCsv("broken.csv", "# comment\nt_s,\"pos [mm]\n0,1\n0.01,2\n");
  try {
    ReadRecording(path);
    FAIL() << "read a header with an unterminated quote";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("line 2, column 5"), std::string::npos) << what;
    EXPECT_NE(what.find("unterminated quote"), std::string::npos) << what;
  }
  EXPECT_THROW(ReadRecording(WriteCsv("after.csv", "t_s,\"a\"b\n0,1\n0.01,2\n")), InputError);
}

}  // namespace
}  // namespace mocapnoise
