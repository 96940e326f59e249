// Plain CSV headers as RFC 4180 quotes them, as our own CSV output writes names with commas or
// quotes: the reader takes them back, and a broken quote is an error at its line and column.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/recording.h"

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

// Outside tester, issue 15: "M1.x [m]" and "M1.x (m)" were loose columns, so --body found no
// marker. A unit in brackets, in parentheses or as a suffix now forms the marker, in mm.
TEST(CsvHeader, MarkerAxesWithALengthUnitFormMarkersInMm) {
  const std::string forms[][2] = {{"M1.x [m]", "[m]"}, {"M1.x (m)", "(m)"}, {"M1.x_m", "_m"}};
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    for (const auto& form : forms) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> noise_m(0.0, 2e-5);
      const std::string suffix = form[1] == "_m" ? "_m" : " " + form[1];
      std::string body = "t_s";
      for (const char* m : {"M1", "M2"}) {
        for (const char* a : {".x", ".y", ".z"}) body += std::string(",") + m + a + suffix;
      }
      body += ",P.x [mm],acc_x_g,acc_y_g,acc_z_g\n";
      std::vector<double> written_m;
      for (int i = 0; i < 300; ++i) {
        body += std::to_string(i * 0.01);
        for (int k = 0; k < 6; ++k) {
          const double v = 0.05 * k + noise_m(rng);  // written to 1e-9 m: 5e-7 mm
          written_m.push_back(v);
          char cell[32];
          std::snprintf(cell, sizeof cell, ",%.9f", v);
          body += cell;
        }
        body += ",1.5,0.1,0.2,9.8\n";
      }
      const Recording rec = ReadRecording(WriteCsv("units.csv", body));
      ASSERT_EQ(rec.markers.size(), 2u) << form[0] << " seed " << seed;
      EXPECT_EQ(rec.unit, "mm");
      EXPECT_EQ(rec.markers[0].label, "M1");
      EXPECT_EQ(rec.markers[1].label, "M2");
      for (size_t i = 0; i < 300; ++i) {
        EXPECT_NEAR(rec.markers[0].x[i], 1000 * written_m[6 * i], 6e-7);
        EXPECT_NEAR(rec.markers[1].z[i], 1000 * written_m[6 * i + 5], 6e-7);
      }
      // A lone axis and axes in a unit that is no length stay columns.
      ASSERT_EQ(rec.columns.size(), 4u);
      EXPECT_EQ(rec.columns[0].name, "P.x [mm]");
      EXPECT_EQ(rec.columns[1].unit, "g");
    }
  }
}

// Outside tester, issue 15: "M1.x,M2.x,M1.y,M2.y,M1.z,M2.z" formed no marker (only adjacent
// x, y, z did) and said nothing. Axes in any column order form the same markers as the
// adjacent layout of the same values; a name with an axis missing or repeated is loose columns,
// with a warning.
TEST(CsvHeader, MarkerAxesInAnyColumnOrderFormTheSameMarkers) {
  const std::vector<std::string> names = {"M1.x", "M1.y", "M1.z", "M2.x", "M2.y",
                                          "M2.z", "R.x",  "R.y",  "R.z"};
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::vector<std::vector<double>> values(names.size());
    for (auto& column : values) {
      for (int i = 0; i < 200; ++i) column.push_back(std::round(1e4 * noise(rng)) / 1e4);
    }
    auto write = [&](const std::vector<size_t>& order, const std::string& file) {
      std::string body = "t_s";
      for (size_t c : order) body += "," + names[c];
      body += ",extra\n";
      for (int i = 0; i < 200; ++i) {
        body += std::to_string(i * 0.01);
        for (size_t c : order) body += "," + std::to_string(values[c][size_t(i)]);
        body += ",7\n";
      }
      return ReadRecording(WriteCsv(file, body));
    };
    std::vector<size_t> adjacent(names.size());
    for (size_t c = 0; c < adjacent.size(); ++c) adjacent[c] = c;
    std::vector<size_t> shuffled = adjacent;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    const Recording want = write(adjacent, "adjacent.csv");
    const Recording got = write(shuffled, "shuffled.csv");
    ASSERT_EQ(want.markers.size(), 3u);
    ASSERT_EQ(got.markers.size(), 3u) << "seed " << seed;
    ASSERT_EQ(got.columns.size(), 1u) << "seed " << seed;
    EXPECT_EQ(got.columns[0].name, "extra");
    for (const MarkerTrack& w : want.markers) {
      const auto g = std::find_if(got.markers.begin(), got.markers.end(),
                                  [&](const MarkerTrack& m) { return m.label == w.label; });
      ASSERT_NE(g, got.markers.end()) << w.label << " seed " << seed;
      EXPECT_EQ(g->x, w.x);
      EXPECT_EQ(g->y, w.y);
      EXPECT_EQ(g->z, w.z);
    }
  }
  // M1's z is missing, M2's y repeated: both stay loose columns, and the reader says why.
  std::string body = "t_s,M1.x,M2.x,M2.y,M1.y,M2.z,M2.y,N.x,N.y,N.z\n";
  for (int i = 0; i < 50; ++i) body += std::to_string(i * 0.01) + ",1,2,3,4,5,6,7,8,9\n";
  const Recording rec = ReadRecording(WriteCsv("broken_axes.csv", body));
  ASSERT_EQ(rec.markers.size(), 1u);
  EXPECT_EQ(rec.markers[0].label, "N");
  EXPECT_EQ(rec.columns.size(), 6u);
  const auto warned = std::find_if(rec.warnings.begin(), rec.warnings.end(), [](const auto& w) {
    return w.find("M1.x/.y/.z do not name each axis once") != std::string::npos &&
           w.find("1 more") != std::string::npos;
  });
  EXPECT_NE(warned, rec.warnings.end());
}

TEST(CsvHeader, ALengthHeaderBesideANonLengthUnitIsAnErrorAtTheHeader) {
  const std::string path =
      WriteCsv("deg.csv", "t_s,M1.x [m],M1.y [m],M1.z [m]\n0,1,2,3\n0.01,1,2,3\n0.02,1,2,3\n");
  ReadOptions options;
  options.unit = "deg";
  try {
    ReadRecording(path, options);
    FAIL() << "read markers in m as deg";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("line 1"), std::string::npos) << what;
    EXPECT_NE(what.find("M1.x [m]"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace mocapnoise
