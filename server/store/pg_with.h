#pragma once
// What the files of PgJobStore share: the pooled connection, the one-transaction runner, and
// the monitoring rows read with every job (pg_monitor_store.cc).

#include <pqxx/pqxx>
#include <string>
#include <type_traits>
#include <vector>

#include "store/pg_job_store.h"

namespace mocapnoise::server {

// Declares on `c` the statements every GetJob runs (the job's row, labels and check), so the
// server parses them once per connection, not on every status query.
void PrepareJobReads(pqxx::connection& c);

struct PgJobStore::Conn {
  explicit Conn(const std::string& dsn) : c(dsn) { PrepareJobReads(c); }
  pqxx::connection c;
};

// Runs f(transaction) on a pooled connection in one transaction, committing when it returns.
template <typename F>
auto PgJobStore::With(F&& f) {
  auto conn = Acquire();
  bool healthy = true;
  try {
    pqxx::work t(conn->c);
    if constexpr (std::is_void_v<decltype(f(t))>) {
      f(t);
      t.commit();
      Release(std::move(conn), true);
    } else {
      auto out = f(t);
      t.commit();
      Release(std::move(conn), true);
      return out;
    }
  } catch (const pqxx::broken_connection& e) {
    healthy = false;
    Release(std::move(conn), healthy);
    throw StoreError(std::string("PostgreSQL connection lost: ") + e.what());
  } catch (const StoreError&) {
    Release(std::move(conn), healthy);
    throw;
  } catch (const std::exception& e) {
    Release(std::move(conn), healthy);
    throw StoreError(std::string("PostgreSQL: ") + e.what());
  }
}

// Schema migration 2: baselines and job checks.
extern const char* const kPgMonitorMigration;
// Schema migration 3: each check's recording digest, indexed per baseline.
extern const char* const kPgCheckDigestMigration;

// The SQL of a job's check by job id ($1), prepared as "check_of_job" (PrepareJobReads).
std::string PgCheckOfJobSql();

// Each job's check, when it has one.
void LoadChecks(pqxx::transaction_base& t, const std::vector<JobRecord*>& jobs);
// Inside the transaction that completes job_id.
void InsertCheck(pqxx::transaction_base& t, int64_t job_id, const CheckRecord& check);

}  // namespace mocapnoise::server
