// What the headers promise, checked against what the code does (issue 17 defect 8: a comment
// said runtime_error where the code threw invalid_argument, Recording::format listed four of
// the six strings that occurred, JobStateName was declared in one library and defined in
// another).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <regex>
#include <set>
#include <string>

#include "auth.h"
#include "convert.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/model.h"
#include "mocapnoise/simulate.h"
#include "require_role.h"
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

// auth.h: "Roles: read (get, list, watch, wait, results, status), submit (upload, stream,
// cancel; own room), admin (everything, every room)", checked in one place (RequireRole).
TEST(DocumentedContracts, RequireRoleGivesAdminBothRolesAndNamesTheMissingOne) {
  using server::Role;
  server::Identity none, reader, submitter, admin;
  reader.read = true;
  submitter.submit = true;
  admin.admin = admin.read = admin.submit = true;  // as TokenTable::Load sets an admin token
  EXPECT_TRUE(server::RequireRole(reader, Role::kRead).ok());
  EXPECT_TRUE(server::RequireRole(submitter, Role::kSubmit).ok());
  EXPECT_TRUE(server::RequireRole(admin, Role::kRead).ok());
  EXPECT_TRUE(server::RequireRole(admin, Role::kSubmit).ok());
  const grpc::Status denied = server::RequireRole(reader, Role::kSubmit);
  EXPECT_EQ(denied.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(denied.error_message(), "this token lacks the 'submit' role");
  EXPECT_EQ(server::RequireRole(none, Role::kRead).error_message(),
            "this token lacks the 'read' role");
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

// The store's state names (job_store.h, defined in store/job_state.cc) are the API's. (Defect
// 8 was a link-time one, JobStateName declared in one library and defined in another, which
// no test linking both libraries can see; this one and the next check what can go wrong.)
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

// The store's states are exactly those of the proto enum (its descriptor, not a list written
// here), StateToProto maps each to its own value, and the README's list of states a job
// shows (`state` (`QUEUED|RUNNING|…`, `RECEIVING` …)) names them all. Fails when a state is
// added to the proto but not to the store or the README, or when a mapping is crossed.
TEST(DocumentedContracts, StoreStatesAreTheProtoEnumAndTheReadmeList) {
  const google::protobuf::EnumDescriptor* d = v1::JobState_descriptor();
  std::set<std::string> proto_names;
  for (int i = 0; i < d->value_count(); ++i) {
    const google::protobuf::EnumValueDescriptor* v = d->value(i);
    if (v->number() == v1::JOB_STATE_UNSPECIFIED) continue;
    const std::string prefix = "JOB_STATE_";
    ASSERT_EQ(v->name().rfind(prefix, 0), 0u) << v->name();
    const std::string name = v->name().substr(prefix.size());
    proto_names.insert(name);
    const std::optional<server::JobState> store = server::ParseJobState(name);
    ASSERT_TRUE(store.has_value()) << name << " is a state of the proto the store does not know";
    EXPECT_EQ(server::JobStateName(*store), name);
    EXPECT_EQ(static_cast<int>(server::StateToProto(*store)), v->number()) << name;
  }
  // The store's enum, walked until JobStateName no longer knows the value.
  std::set<std::string> store_names;
  for (int i = 0; i < 64; ++i) {
    const std::string name = server::JobStateName(static_cast<server::JobState>(i));
    if (name == "UNKNOWN") break;
    store_names.insert(name);
  }
  EXPECT_EQ(store_names, proto_names);
  std::set<std::string> api_names;
  for (v1::JobState s : api::JobStates()) api_names.insert(api::JobStateName(s));
  EXPECT_EQ(api_names, proto_names);

  std::ifstream readme("README.md");
  ASSERT_TRUE(readme) << "run from the source directory (ctest does)";
  const std::string text((std::istreambuf_iterator<char>(readme)), {});
  const size_t at = text.find("`state` (`");
  ASSERT_NE(at, std::string::npos) << "README: the list of job states is gone";
  const std::string list = text.substr(at, text.find(')', at) - at);
  std::set<std::string> documented;
  const std::regex word("[A-Z]{4,}");
  for (std::sregex_iterator it(list.begin(), list.end(), word), end; it != end; ++it) {
    documented.insert(it->str());
  }
  EXPECT_EQ(documented, proto_names) << "README: " << list;
}

}  // namespace
}  // namespace mocapnoise
