#pragma once
// The fixture of the JobStore contract suite (store_contract_test.cc and
// store_contract_monitor_test.cc): each test runs on SQLite and, when MOCAPNOISE_TEST_PG_DSN
// names a server, on PostgreSQL.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <pqxx/pqxx>
#include <string>
#include <vector>

#include "store/pg_job_store.h"
#include "store/sqlite_job_store.h"

namespace mocapnoise::server::testing_support {

inline constexpr double kLeaseS = 1.0;

inline std::string PgDsn() {
  const char* dsn = std::getenv("MOCAPNOISE_TEST_PG_DSN");
  return dsn ? dsn : "";
}

// The prefix of this process's test directories in the temporary directory.
inline std::string TempPrefix() {
  return "mocapnoise-contract-" + std::to_string(::getpid()) + "-";
}

class StoreContract : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "postgres") {
      if (PgDsn().empty()) GTEST_SKIP() << "MOCAPNOISE_TEST_PG_DSN is not set (no PostgreSQL)";
      pqxx::connection c(PgDsn());
      pqxx::nontransaction n(c);
      n.exec("DROP SCHEMA public CASCADE");
      n.exec("CREATE SCHEMA public");
    } else {
      // One directory per test, named without the '/' of "Test/sqlite": with it the test
      // made a nested directory and removed only the inner one, leaving the outer behind.
      std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
      std::replace(name.begin(), name.end(), '/', '-');
      dir_ = std::filesystem::temp_directory_path() / (TempPrefix() + name);
      std::filesystem::remove_all(dir_);
      std::filesystem::create_directories(dir_);
    }
  }
  // Runs after a failed assertion too (gtest calls TearDown whatever the test body did).
  void TearDown() override {
    store_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }

  JobStore& Store(int max_attempts = 3) {
    if (GetParam() == "postgres") {
      store_ = std::make_unique<PgJobStore>(PgDsn(), "test", max_attempts, kLeaseS);
    } else {
      store_ = std::make_unique<SqliteJobStore>((dir_ / "jobs.db").string(), max_attempts, kLeaseS);
    }
    return *store_;
  }

  static NewJob Job(const std::string& request_id, const std::string& room = "room-a",
                    const std::string& hash = "h1") {
    NewJob n;
    n.job.room = room;
    n.job.request_id = request_id;
    n.job.request_hash = hash;
    n.job.state = JobState::kQueued;
    n.job.recording_path = "/data/" + request_id;
    n.job.size_bytes = 42;
    n.job.labels = {{"camera_set", "T40x10"}};
    n.job.meta = std::string("\0\x01\xff meta", 8);
    return n;
  }

  std::filesystem::path dir_;
  std::unique_ptr<JobStore> store_;
};

// Registered once by the suite: fails the run if a test left a directory of this process in
// the temporary directory (hundreds had piled up), and removes what it finds.
class NoTempLeftovers : public ::testing::Environment {
 public:
  void TearDown() override {
    std::vector<std::filesystem::path> left;
    std::error_code ec;
    for (const auto& e :
         std::filesystem::directory_iterator(std::filesystem::temp_directory_path(), ec)) {
      if (e.path().filename().string().rfind(TempPrefix(), 0) == 0) {
        left.push_back(e.path());
      }
    }
    for (const auto& p : left) {
      ADD_FAILURE() << "a store contract test left " << p << " behind";
      std::filesystem::remove_all(p, ec);
    }
  }
};

}  // namespace mocapnoise::server::testing_support
