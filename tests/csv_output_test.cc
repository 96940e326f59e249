// The analysis CSV (core/report/analysis_csv.cc) as RFC 4180 text: channel names and units with
// commas, quotes or line breaks are quoted, so every record splits into its section's columns.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "table.h"

namespace mocapnoise {
namespace {

// RFC 4180 fields: commas, quotes and line breaks make a quoted field, inner quotes doubled;
// every row of an analysis with such channel names and units splits into its columns.
TEST(AnalysisCsv, QuotesNamesWithCommasAndQuotes) {
  EXPECT_EQ(cli::CsvField("M1.x"), "M1.x");
  EXPECT_EQ(cli::CsvField("dist(A,B)"), "\"dist(A,B)\"");
  EXPECT_EQ(cli::CsvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(cli::CsvField("a\nb"), "\"a\nb\"");
  EXPECT_EQ(cli::CsvField(""), "");
  nlohmann::json a = {
      {"channels",
       {{{"name", "dist(A,B)"},
         {"unit", "mm"},
         {"curves", {{"oadev", {{{"m", 1}, {"tau_s", 0.01}, {"dev", 1.5}, {"terms", 9}}}}}},
         {"fit",
          {{"h_0", 2.0},
           {"units", {{"h_0", "mm^2 s"}}},  // as the analysis states them (fit.units)
           {"gauss_markov", nlohmann::json::array()},
           {"sinusoids", nlohmann::json::array()}}},
         {"psd", {{"peaks", {{{"f_hz", 15.0}, {"amplitude", 0.1}}}}}}},
        {{"name", "gyro \"x\", raw"},
         {"unit", "deg,s"},
         {"curves", {{"oadev", {{{"m", 2}, {"tau_s", 0.02}, {"dev", 0.5}, {"terms", 8}}}}}},
         {"psd", {{"peaks", {{{"f_hz", 16.0}, {"amplitude", 0.2}}}}}}}}}};
  std::ostringstream out;
  cli::WriteAnalysisCsv(a, out);
  // A minimal RFC 4180 reader: the number of fields of each record.
  auto fields = [](const std::string& line) {
    size_t n = 1;
    bool quoted = false;
    for (char ch : line) {
      if (ch == '"') quoted = !quoted;
      if (ch == ',' && !quoted) ++n;
    }
    return n;
  };
  std::istringstream in(out.str());
  std::string line;
  size_t expected = 0;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line.starts_with("# ")) {
      expected = 0;
      continue;
    }
    if (expected == 0) {
      expected = fields(line);  // the section's header
      continue;
    }
    EXPECT_EQ(fields(line), expected) << line;
    ++rows;
  }
  EXPECT_GE(rows, 5);
  EXPECT_NE(out.str().find("\"dist(A,B)\",oadev,1,"), std::string::npos) << out.str();
  // The curve rows end in the channel's unit (quoted like any field).
  EXPECT_EQ(out.str().rfind("channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit\n", 0), 0U);
  EXPECT_NE(out.str().find("\"dist(A,B)\",oadev,1,0.01,1.5,,,9,,0,mm\n"), std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find(",oadev,2,0.02,0.5,,,8,,0,\"deg,s\"\n"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"gyro \"\"x\"\", raw\",oadev,2,"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"dist(A,B)\",h_0,2,mm^2 s,,"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("\"gyro \"\"x\"\", raw\",line,16,0.2,\"deg,s\""), std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find("\"dist(A,B)\",line,15,0.1,mm"), std::string::npos) << out.str();
}

}  // namespace
}  // namespace mocapnoise
