// What the headers promise, checked against what the code does (issue 17 defect 8: a comment
// said runtime_error where the code threw invalid_argument, Recording::format listed four of
// the six strings that occurred, JobStateName was declared in one library and defined in
// another).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "auth.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/model.h"
#include "mocapnoise/simulate.h"
#include "store/job_store.h"

namespace mocapnoise {
namespace {

std::filesystem::path WriteTemp(const std::string& name, const std::string& content) {
  auto path = std::filesystem::temp_directory_path() /
              ("mocapnoise_contracts_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << content;
  return path;
}

// auth.h: "Throws ConfigError naming the file and the entry that is wrong".
TEST(DocumentedContracts, TokenTableLoadThrowsConfigErrorNamingFileAndEntry) {
  const std::pair<std::string, std::string> cases[] = {
      {"not json", "not valid JSON"},
      {R"({"tokens": [{"room": "a", "roles": ["read"], "sha256": ")" + std::string(64, 'a') +
           R"("}, 7]})",
       "tokens[1]: expected an object"},
      {R"({"tokens": [{"room": "", "roles": ["read"]}]})", "tokens[0]: \"room\""},
      {R"({"tokens": [{"room": "a", "colour": "red"}]})", "unknown key 'colour'"},
  };
  for (const auto& [content, expected] : cases) {
    auto path = WriteTemp("tokens.json", content);
    try {
      server::TokenTable::Load(path.string());
      ADD_FAILURE() << "accepted: " << content;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
    std::filesystem::remove(path);
  }
  EXPECT_THROW(server::TokenTable::Load("/nonexistent/tokens.json"), ConfigError);
}

// recording.h: every reader states where its recording came from, and every origin has its
// own name (the analysis JSON's input.format).
TEST(DocumentedContracts, EveryReaderSetsItsRecordingFormat) {
  NoiseModel white;
  white.h_0 = 1e-6;
  SimulationOptions o;
  o.duration_s = 2;
  Recording sim = SimulateRecording(white, o);
  EXPECT_EQ(sim.format, RecordingFormat::kSimulated);

  std::vector<uint8_t> c3d = EncodeC3d(sim);
  EXPECT_EQ(ReadC3d(c3d, "sim.c3d").format, RecordingFormat::kC3d);
  auto vicon = std::filesystem::temp_directory_path() /
               ("mocapnoise_contracts_" + std::to_string(::getpid()) + "_vicon.csv");
  WriteViconCsv(sim, vicon.string());
  EXPECT_EQ(ReadRecording(vicon.string()).format, RecordingFormat::kCsv);
  std::filesystem::remove(vicon);

  ReadOptions rate;
  rate.rate_hz = 10;
  EXPECT_EQ(ReadCsv("a,b\n1,2\n3,4\n5,6\n", "plain.csv", rate).format, RecordingFormat::kCsv);
  EXPECT_EQ(ReadSeries("1\n2\n3\n4\n", "phase.dat", rate).format, RecordingFormat::kSeries);
  std::string trc =
      "PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t3\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n"
      "1\t0.00\t1\t2\t3\n2\t0.01\t1\t2\t3\n3\t0.02\t1\t2\t3\n";
  EXPECT_EQ(ReadTrc(trc, "t.trc").format, RecordingFormat::kTrc);

  std::set<std::string> names;
  for (auto f : {RecordingFormat::kC3d, RecordingFormat::kCsv, RecordingFormat::kTrc,
                 RecordingFormat::kSeries, RecordingFormat::kFrames, RecordingFormat::kStream,
                 RecordingFormat::kSimulated}) {
    names.insert(RecordingFormatName(f));
  }
  EXPECT_EQ(names.size(), 7u);
  EXPECT_EQ(names.count("unknown"), 0u);
}

// The store's state names (job_store.h, defined in store/job_state.cc) are the API's.
TEST(DocumentedContracts, StoreStateNamesAreTheApiNames) {
  using server::JobState;
  const std::pair<JobState, v1::JobState> pairs[] = {
      {JobState::kReceiving, v1::JOB_STATE_RECEIVING},
      {JobState::kQueued, v1::JOB_STATE_QUEUED},
      {JobState::kRunning, v1::JOB_STATE_RUNNING},
      {JobState::kSucceeded, v1::JOB_STATE_SUCCEEDED},
      {JobState::kFailed, v1::JOB_STATE_FAILED},
      {JobState::kCancelled, v1::JOB_STATE_CANCELLED},
  };
  for (auto [store, api] : pairs) {
    EXPECT_EQ(server::JobStateName(store), api::JobStateName(api));
    EXPECT_EQ(server::ParseJobState(api::JobStateName(api)), store);
  }
  EXPECT_FALSE(server::ParseJobState("DONE").has_value());
}

}  // namespace
}  // namespace mocapnoise
