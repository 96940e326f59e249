// The PostgreSQL schema of PgJobStore and its migrations, applied in order at start-up by one
// replica at a time.

#include <spdlog/spdlog.h>

#include <iterator>
#include <pqxx/pqxx>

#include "store/pg_job_store.h"
#include "store/pg_with.h"

namespace mocapnoise::server {

namespace {

const char* const kMigrations[] = {
    // 1: the schema of the SQLite store, with leases on the database clock.
    R"sql(
CREATE TABLE jobs (
  id BIGSERIAL PRIMARY KEY,
  room TEXT NOT NULL,
  request_id TEXT NOT NULL,
  request_hash TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN
    ('RECEIVING','QUEUED','RUNNING','SUCCEEDED','FAILED','CANCELLED')),
  attempt INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL,
  lease_owner TEXT,
  lease_expires TIMESTAMPTZ,
  cancel_requested BOOLEAN NOT NULL DEFAULT false,
  progress DOUBLE PRECISION NOT NULL DEFAULT 0,
  stage TEXT NOT NULL DEFAULT '',
  error_code TEXT NOT NULL DEFAULT '',
  error_message TEXT NOT NULL DEFAULT '',
  create_ms BIGINT NOT NULL,
  start_ms BIGINT NOT NULL DEFAULT 0,
  end_ms BIGINT NOT NULL DEFAULT 0,
  recording_path TEXT NOT NULL DEFAULT '',
  size_bytes BIGINT NOT NULL DEFAULT 0,
  meta_hex TEXT NOT NULL,
  UNIQUE (room, request_id));
CREATE INDEX jobs_queued ON jobs (id) WHERE state = 'QUEUED';
CREATE INDEX jobs_running ON jobs (lease_expires) WHERE state = 'RUNNING';
CREATE TABLE job_labels (
  job_id BIGINT NOT NULL REFERENCES jobs(id),
  key TEXT NOT NULL, value TEXT NOT NULL,
  PRIMARY KEY (job_id, key));
CREATE INDEX job_labels_kv ON job_labels (key, value);
CREATE TABLE results (
  job_id BIGINT PRIMARY KEY REFERENCES jobs(id),
  result TEXT NOT NULL);
CREATE TABLE uploads (
  upload_id TEXT PRIMARY KEY,
  room TEXT NOT NULL,
  header_hex TEXT NOT NULL,
  spool_path TEXT NOT NULL,
  create_ms BIGINT NOT NULL,
  job_id BIGINT NOT NULL DEFAULT 0);
)sql",
    // 2: room baselines and job checks (pg_monitor_store.cc).
    kPgMonitorMigration,
    // 3: the checks' recording digests (pg_monitor_store.cc).
    kPgCheckDigestMigration,
    // 4: streams' jobs hold a lease too (KeepReceiving); RescueExpired looks for expired ones.
    "CREATE INDEX IF NOT EXISTS jobs_receiving ON jobs (lease_expires) WHERE state = 'RECEIVING'",
};

constexpr int64_t kMigrationLock = 0x6d6f6361706e6f;  // "mocapno"

}  // namespace

void PgJobStore::Migrate() {
  auto conn = Connect();
  try {
    int have = 0;
    {
      pqxx::nontransaction n(conn->c);
      // One replica migrates; the others wait here (session lock) and then find nothing to do.
      n.exec_params("SELECT pg_advisory_lock($1)", kMigrationLock);
      n.exec("CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY)");
      have = n.exec("SELECT coalesce(max(version), 0) FROM schema_migrations")[0][0].as<int>();
    }
    const int want = static_cast<int>(std::size(kMigrations));
    for (int v = have + 1; v <= want; ++v) {
      pqxx::work t(conn->c);
      t.exec(kMigrations[v - 1]);
      t.exec_params("INSERT INTO schema_migrations (version) VALUES ($1)", v);
      t.commit();
      spdlog::info("PostgreSQL schema migrated to version {}", v);
    }
    pqxx::nontransaction n(conn->c);
    n.exec_params("SELECT pg_advisory_unlock($1)", kMigrationLock);
  } catch (const std::exception& e) {
    throw StoreError(std::string("PostgreSQL migration failed: ") + e.what());
  }
}

}  // namespace mocapnoise::server
