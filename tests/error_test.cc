// The error family (mocapnoise/error.h): the hierarchy, which errors the core's paths throw,
// KindOf, the exit status of each kind (ExitCodeFor, both programs) and the CLI's
// (client/exit_codes.h).

#include "mocapnoise/error.h"

#include <gtest/gtest.h>

#include <initializer_list>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "exit_codes.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/io.h"
#include "mocapnoise/report/model_json.h"
#include "mocapnoise/report/spec_args.h"

namespace mocapnoise {
namespace {

static_assert(std::is_base_of_v<std::runtime_error, Error>);
static_assert(std::is_base_of_v<Error, InputError>);
static_assert(std::is_base_of_v<Error, SpecError>);
static_assert(std::is_base_of_v<Error, ConfigError>);
static_assert(std::is_base_of_v<Error, Cancelled>);
// A SpecError must not be caught by a leftover catch of the standard library's type.
static_assert(!std::is_base_of_v<std::invalid_argument, SpecError>);

TEST(ErrorFamily, EachIsAnErrorAndARuntimeError) {
  auto caught_as_both = [](auto thrown) {
    bool as_error = false, as_runtime = false;
    try {
      throw thrown;
    } catch (const Error&) {
      as_error = true;
    }
    try {
      throw thrown;
    } catch (const std::runtime_error&) {
      as_runtime = true;
    }
    return as_error && as_runtime;
  };
  EXPECT_TRUE(caught_as_both(InputError("f.c3d", FilePosition::Byte(3), "a header", "EOF")));
  EXPECT_TRUE(caught_as_both(SpecError("--taus: bad")));
  EXPECT_TRUE(caught_as_both(ConfigError("workers (flag): expected a number")));
  EXPECT_TRUE(caught_as_both(Cancelled()));
}

TEST(ErrorFamily, MessagesAreKept) {
  EXPECT_STREQ(InputError("f.csv", FilePosition::Line(4, 3), "a number", "'x'").what(),
               "f.csv: line 4, column 3: expected a number, found 'x'");
  EXPECT_STREQ(SpecError("--fit must be auto").what(), "--fit must be auto");
  EXPECT_STREQ(Cancelled().what(), "analysis cancelled");
}

TEST(ErrorFamily, BuildSpecThrowsSpecErrorNamingTheFlag) {
  report::SpecArgs a;
  a.estimators = "adev,bogus";
  try {
    report::BuildSpec(a);
    FAIL() << "expected a SpecError";
  } catch (const SpecError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("--estimator: unknown estimator 'bogus'", 0), 0u)
        << e.what();
  }
  report::SpecArgs bad_taus;
  bad_taus.taus = "1,x";
  EXPECT_THROW(report::BuildSpec(bad_taus), SpecError);
  report::SpecArgs bad_fit;
  bad_fit.fit = "magic";
  EXPECT_THROW(report::BuildSpec(bad_fit), SpecError);
  report::SpecArgs invalid;  // passes the word checks, fails AnalysisSpec::IsValid
  invalid.confidence = 2;
  EXPECT_THROW(report::BuildSpec(invalid), SpecError);
}

TEST(ErrorFamily, DynamicWordsAreWindowThenStepWithNoPartLeftOut) {
  auto dynamic = [](const std::string& words) {
    report::SpecArgs a;
    a.dynamic = words;
    return report::BuildSpec(a).dynamic;
  };
  EXPECT_EQ(dynamic("600")->window_s, 600);
  EXPECT_EQ(dynamic(" 100 , 25s ")->step_s, 25);  // spaces around either number
  for (const char* bad : {",10", ",,10", "600,", "100,25,5", "0x10", "abc", "100,abc", " , "}) {
    EXPECT_THROW(dynamic(bad), SpecError) << bad;
  }
  try {
    dynamic(",10");
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("no number of seconds for the window"), std::string::npos)
        << e.what();
  }
}

TEST(ErrorFamily, AnalyzeThrowsSpecErrorForAnInvalidSpec) {
  AnalysisSpec spec;
  spec.estimators.clear();
  std::string why;
  ASSERT_FALSE(spec.IsValid(&why));
  ProgressSink sink;
  EXPECT_THROW(Analyze(Recording{}, spec, sink), SpecError);
}

TEST(ErrorFamily, AnUnreadableFileIsAnInputError) {
  EXPECT_THROW(ReadRecording("tests/data/no_such_file.c3d"), InputError);
}

TEST(ErrorFamily, KindOfClassifiesEachKind) {
  EXPECT_EQ(KindOf(InputError("f", FilePosition::None(), "x", "y")), ErrorKind::kInput);
  EXPECT_EQ(KindOf(SpecError("s")), ErrorKind::kSpec);
  EXPECT_EQ(KindOf(ConfigError("c")), ErrorKind::kConfig);
  EXPECT_EQ(KindOf(Cancelled()), ErrorKind::kCancelled);
  EXPECT_EQ(KindOf(std::bad_alloc()), ErrorKind::kOutOfMemory);
  EXPECT_EQ(KindOf(std::runtime_error("disk")), ErrorKind::kOther);
  EXPECT_EQ(KindOf(Error("an Error of no kind")), ErrorKind::kOther);
  // Not ours: the standard library's type is not taken for a spec error.
  EXPECT_EQ(KindOf(std::invalid_argument("stoi")), ErrorKind::kOther);
}

TEST(ErrorFamily, ExitCodeForGivesTheReadmeStatuses) {
  using cli::ExitCodeFor;
  EXPECT_EQ(ExitCodeFor(InputError("f", FilePosition::None(), "x", "y")), cli::kExitUsage);
  EXPECT_EQ(ExitCodeFor(SpecError("s")), cli::kExitUsage);
  EXPECT_EQ(ExitCodeFor(Cancelled()), cli::kExitFailure);
  EXPECT_EQ(ExitCodeFor(std::bad_alloc()), cli::kExitFailure);
  EXPECT_EQ(ExitCodeFor(std::runtime_error("cannot write x")), cli::kExitFailure);
  EXPECT_EQ(ExitCodeFor(cli::RemoteError(cli::kExitBusy, "busy")), cli::kExitBusy);
  EXPECT_EQ(ExitCodeFor(cli::RemoteError(cli::kExitUnreachable, "down")), cli::kExitUnreachable);
}

// A model file (simulate --model) is the caller's choice: what is wrong with it is a SpecError,
// so both programs give it the usage status (it was a std::runtime_error: kOther, status 1).
// The messages are as they were.
TEST(ErrorFamily, ABadModelJsonIsASpecError) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"h_0": "x"})", R"(h_0 must be a number, got "x")"},
      {R"({"colour": 1})", "unknown model field 'colour'"},
      {R"({"gauss_markov": [{"qc": 1}]})", "gauss_markov[0]. needs qc and tc_s"},
      {R"({"sinusoids": [{"f0_hz": 1}]})", "sinusoids[0]. needs amplitude and f0_hz"},
      {R"({"channels": [{"name": "M1.x"}]})",
       "the analysis JSON has no fitted channel (run analyze --fit)"},
      {R"({"fit": 3})", "a model must be a JSON object"},
      {R"({"h_0": -1})", "invalid model: "},
  };
  for (const auto& [text, message] : cases) {
    try {
      report::ModelFromJson(nlohmann::json::parse(text));
      ADD_FAILURE() << "accepted " << text;
    } catch (const std::exception& e) {
      EXPECT_EQ(KindOf(e), ErrorKind::kSpec) << text;
      EXPECT_EQ(ExitCodeFor(KindOf(e)), kExitUsage) << text;
      EXPECT_EQ(std::string(e.what()).rfind(message, 0), 0u) << e.what();
    }
  }
}

// The one mapping of an error kind to an exit status, which mocapnoised (main.cc) and the CLI
// (exit_codes.h) both use: README "Exit status" (2 invalid input or usage, 1 other failure)
// and mocapnoised's "2 bad configuration, 1 other failure". The server used to map an
// InputError to 1 where the CLI gave 2.
TEST(ErrorFamily, OneExitStatusPerKindForBothPrograms) {
  EXPECT_EQ(kExitOk, 0);
  EXPECT_EQ(kExitFailure, 1);
  EXPECT_EQ(kExitUsage, 2);
  const std::pair<ErrorKind, int> expected[] = {
      {ErrorKind::kInput, 2},     {ErrorKind::kSpec, 2},        {ErrorKind::kConfig, 2},
      {ErrorKind::kCancelled, 1}, {ErrorKind::kOutOfMemory, 1}, {ErrorKind::kOther, 1},
  };
  for (const auto& [kind, status] : expected) {
    EXPECT_EQ(ExitCodeFor(kind), status) << static_cast<int>(kind);
  }
  // The CLI's mapping is this one for every error that is not a remote call's.
  const InputError input("f", FilePosition::None(), "x", "y");
  const ConfigError config("workers (flag): expected 0..256");
  for (const std::exception* e : std::initializer_list<const std::exception*>{&input, &config}) {
    EXPECT_EQ(cli::ExitCodeFor(*e), ExitCodeFor(KindOf(*e))) << e->what();
  }
  EXPECT_EQ(ExitCodeFor(KindOf(input)), kExitUsage);
  EXPECT_EQ(ExitCodeFor(KindOf(config)), kExitUsage);
}

}  // namespace
}  // namespace mocapnoise
