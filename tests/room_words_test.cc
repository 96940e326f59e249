// Issue 13, outside tester's finding 2 (server/baseline_members.h EffectiveWords): a job and a
// baseline are compared by the options' values the analyses used, so `--unit mm` / `--rate 100`
// given on a file that says mm and 100 Hz, and `--totdev-bias-correction` with `--alpha 0` (the
// correction applies at alpha <= -1 only), no longer switch a room check off.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "baseline_members.h"

namespace mocapnoise::server {
namespace {

// CurveWords' words of a job with the given flags, the others at their defaults.
std::vector<std::string> Words(const std::string& unit, const std::string& rate,
                               const std::string& alpha, bool totdev_correction,
                               const std::string& max_gap = "0.000000",
                               const std::string& resample = "(not given)") {
  return {"--taus octave",
          "--data-type freq",
          "--hampel 1s,5",
          "--confidence 0.683000",
          std::string("--totdev-bias-correction ") + (totdev_correction ? "on" : "off"),
          "--alpha " + alpha,
          "--unit " + unit,
          "--rate " + rate,
          "--resample " + resample,
          "--max-gap " + max_gap};
}

const nlohmann::json kFileMm100 = {{"input", {{"unit", "mm"}, {"rate_hz", 100.0}}}};

std::string Differs(const std::vector<std::string>& job, const std::vector<std::string>& base,
                    Estimator e) {
  return DifferingWord(FingerprintWords(EffectiveWords(job, kFileMm100), e),
                       FingerprintWords(EffectiveWords(base, kFileMm100), e), "the baseline has");
}

TEST(EffectiveWords, AFlagEqualToTheFilesOwnValueIsNoDifference) {
  const auto none = Words("(from the file)", "(not given)", "(identified)", false);
  for (Estimator e : {Estimator::kOadev, Estimator::kTotdev}) {
    EXPECT_EQ(Differs(Words("mm", "(not given)", "(identified)", false), none, e), "");
    EXPECT_EQ(Differs(Words("(from the file)", "100.000000", "(identified)", false), none, e), "");
    EXPECT_EQ(Differs(Words("mm", "100.000000", "(identified)", false), none, e), "");
    EXPECT_EQ(Differs(none, Words("mm", "100.000000", "(identified)", false), e), "");
  }
  // A value that differs from what the baseline's analyses used still does.
  const nlohmann::json cm120 = {{"input", {{"unit", "cm"}, {"rate_hz", 120.0}}}};
  const std::string d = DifferingWord(
      FingerprintWords(EffectiveWords(Words("cm", "120.000000", "(identified)", false), cm120),
                       Estimator::kOadev),
      FingerprintWords(EffectiveWords(none, kFileMm100), Estimator::kOadev), "the baseline has");
  EXPECT_EQ(d, "--unit cm where the baseline has --unit mm");
}

TEST(EffectiveWords, TotdevBiasCorrectionAtAlphaZeroIsOff) {
  const auto corrected = Words("(from the file)", "(not given)", "0.000000", true);
  const auto plain = Words("(from the file)", "(not given)", "(identified)", false);
  EXPECT_EQ(Differs(corrected, plain, Estimator::kTotdev), "");
  // At alpha -2 the correction moves the totdev curve: a check against uncorrected members is off.
  EXPECT_NE(Differs(Words("(from the file)", "(not given)", "-2.000000", true), plain,
                    Estimator::kTotdev),
            "");
  // --max-gap bridges resampled cells only.
  EXPECT_EQ(Differs(Words("(from the file)", "(not given)", "(identified)", false, "0.500000"),
                    plain, Estimator::kOadev),
            "");
}

// Issue 13 (outside tester, 6 and 7): why a job is left out of a baseline (--last) or not
// checked, in the words of what happened: a C3D recorded at 120 Hz, not a --rate nobody gave,
// and a unit against members whose files name none.
TEST(AnalysedDifferently, ARateFromTheFileIsSaidAsRecorded) {
  const auto none = Words("(from the file)", "(not given)", "(identified)", false);
  const nlohmann::json c3d120 = {{"input", {{"unit", "mm"}, {"rate_hz", 120.0}}}};
  const auto job = FingerprintWords(EffectiveWords(none, c3d120), Estimator::kOadev);
  const auto members = FingerprintWords(EffectiveWords(none, kFileMm100), Estimator::kOadev);
  EXPECT_EQ(AnalysedDifferently(job, members, "the members have", "the members", false),
            "recorded at 120 Hz; the members are 100 Hz (a check compares sessions of one rate)");
  // A --rate given is the flag that differs.
  EXPECT_EQ(AnalysedDifferently(job, members, "the members have", "the members", true),
            "analysed with --rate 120 where the members have --rate 100");
  EXPECT_EQ(AnalysedDifferently(members, members, "the members have", "the members", false), "");
}

TEST(AnalysedDifferently, AUnitAgainstMembersWithoutOneIsSaidPlainly) {
  const auto none = Words("(from the file)", "(not given)", "(identified)", false);
  // A series file names no unit: its analysis has none, the word stays as given.
  const nlohmann::json series = {{"input", {{"unit", ""}, {"rate_hz", 100.0}}}};
  const auto members = FingerprintWords(EffectiveWords(none, series), Estimator::kOadev);
  const auto job = FingerprintWords(
      EffectiveWords(Words("mm", "(not given)", "(identified)", false), kFileMm100),
      Estimator::kOadev);
  const std::string why =
      AnalysedDifferently(job, members, "the baseline has", "the members", false);
  EXPECT_EQ(why,
            "the members name no unit (their files give none and no --unit was given); this job "
            "is in mm (--unit or its file): analyse both alike");
  EXPECT_EQ(why.find("(from the file)"), std::string::npos) << why;
  EXPECT_EQ(AnalysedDifferently(members, job, "the baseline has", "the members", false),
            "this job's file names no unit (and no --unit was given); the members are in mm "
            "(give --unit mm)");
  // Two named units: the flags.
  const nlohmann::json cm = {{"input", {{"unit", "cm"}, {"rate_hz", 100.0}}}};
  EXPECT_EQ(AnalysedDifferently(FingerprintWords(EffectiveWords(none, cm), Estimator::kOadev), job,
                                "the baseline has", "the members", false),
            "analysed with --unit cm where the baseline has --unit mm");
}

}  // namespace
}  // namespace mocapnoise::server
