#pragma once
// A prepared SQLite statement (RAII, 1-based binds) and the row readers of the job tables,
// shared by the files of SqliteJobStore. Statements come from the connection's cache
// (SqliteConnection) and go back to it reset, so each SQL text is parsed once per connection.

#include <sqlite3.h>

#include <string>

#include "store/job_store.h"
#include "store/sqlite_connection.h"

namespace mocapnoise::server {

// RAII prepared statement with 1-based binds.
class SqliteStatement {
 public:
  SqliteStatement(SqliteConnection& conn, const char* sql)
      : db_(conn.get()), cached_(conn.Take(sql)) {
    if (cached_) {
      stmt_ = cached_->stmt;
    } else if (sqlite3_prepare_v2(db_, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw StoreError(std::string("sqlite prepare: ") + sqlite3_errmsg(db_) + " in: " + sql);
    }
  }
  // A cached statement is reset (ending its read transaction: WAL readers would otherwise
  // keep an old snapshot) and its values unbound before the next use.
  ~SqliteStatement() {
    if (!cached_) {
      sqlite3_finalize(stmt_);
      return;
    }
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    cached_->in_use = false;
  }
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;
  SqliteStatement& Bind(int i, int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  SqliteStatement& Bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  SqliteStatement& Bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  SqliteStatement& BindBlob(int i, const std::string& v) {
    sqlite3_bind_blob(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  // True while a row is available.
  bool Step() {
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("sqlite step: ") + sqlite3_errmsg(db_));
  }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Real(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string Text(int col) const {
    const void* p = sqlite3_column_blob(stmt_, col);
    int n = sqlite3_column_bytes(stmt_, col);
    return p ? std::string(static_cast<const char*>(p), n) : std::string();
  }
  int Changes() const { return sqlite3_changes(db_); }

  // Columns upload_id, room, header, spool_path, create_ms, job_id.
  UploadRecord Upload() const { return {Text(0), Text(1), Text(2), Text(3), Int(4), Int(5)}; }

  JobRecord Job() const {
    JobRecord j;
    j.id = Int(0);
    j.room = Text(1);
    j.request_id = Text(2);
    j.request_hash = Text(3);
    j.state = ParseJobState(Text(4)).value_or(JobState::kFailed);
    j.attempt = static_cast<int>(Int(5));
    j.max_attempts = static_cast<int>(Int(6));
    j.cancel_requested = Int(7) != 0;
    j.progress = Real(8);
    j.stage = Text(9);
    j.error_code = Text(10);
    j.error_message = Text(11);
    j.create_ms = Int(12);
    j.start_ms = Int(13);
    j.end_ms = Int(14);
    j.recording_path = Text(15);
    j.size_bytes = static_cast<uint64_t>(Int(16));
    j.meta = Text(17);
    return j;
  }

 private:
  sqlite3* db_;
  SqliteConnection::Cached* cached_;  // null: stmt_ is this object's own
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace mocapnoise::server
