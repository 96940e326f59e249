#pragma once
// Read-only SQLite connections for concurrent readers. In WAL mode each connection reads the
// last commit without waiting for the writer; one connection per concurrent reader means a
// status query never queues behind another read (a long ListJobs, or a reader on a
// low-priority thread that was preempted while it held a shared connection).

#include <sqlite3.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "store/sqlite_connection.h"

namespace mocapnoise::server {

class SqliteReadPool {
 public:
  explicit SqliteReadPool(std::string path) : path_(std::move(path)) {}
  SqliteReadPool(const SqliteReadPool&) = delete;
  SqliteReadPool& operator=(const SqliteReadPool&) = delete;

  // A connection for the lifetime of this object, returned to the pool afterwards.
  class Connection {
   public:
    Connection(SqliteReadPool& pool, std::unique_ptr<SqliteConnection> db)
        : pool_(pool), db_(std::move(db)) {}
    ~Connection() { pool_.Release(std::move(db_)); }
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;
    SqliteConnection& get() const { return *db_; }

   private:
    SqliteReadPool& pool_;
    std::unique_ptr<SqliteConnection> db_;
  };

  // Reuses an idle connection or opens one (as many as there are concurrent readers; idle
  // ones are kept). Throws StoreError when the database cannot be opened.
  Connection Acquire();

 private:
  void Release(std::unique_ptr<SqliteConnection> db);
  const std::string path_;
  std::mutex mu_;
  std::vector<std::unique_ptr<SqliteConnection>> idle_;  // each with its prepared statements
};

}  // namespace mocapnoise::server
