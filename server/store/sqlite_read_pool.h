#pragma once
// Read-only SQLite connections for concurrent readers. In WAL mode each connection reads the
// last commit without waiting for the writer; one connection per concurrent reader means a
// status query never queues behind another read (a long ListJobs, or a reader on a
// low-priority thread that was preempted while it held a shared connection).

#include <sqlite3.h>

#include <mutex>
#include <string>
#include <vector>

namespace mocapnoise::server {

class SqliteReadPool {
 public:
  explicit SqliteReadPool(std::string path) : path_(std::move(path)) {}
  ~SqliteReadPool();
  SqliteReadPool(const SqliteReadPool&) = delete;
  SqliteReadPool& operator=(const SqliteReadPool&) = delete;

  // A connection for the lifetime of this object, returned to the pool afterwards.
  class Connection {
   public:
    Connection(SqliteReadPool& pool, sqlite3* db) : pool_(pool), db_(db) {}
    ~Connection() { pool_.Release(db_); }
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;
    sqlite3* get() const { return db_; }

   private:
    SqliteReadPool& pool_;
    sqlite3* db_;
  };

  // Reuses an idle connection or opens one (as many as there are concurrent readers; idle
  // ones are kept). Throws StoreError when the database cannot be opened.
  Connection Acquire();

 private:
  void Release(sqlite3* db);
  const std::string path_;
  std::mutex mu_;
  std::vector<sqlite3*> idle_;
};

}  // namespace mocapnoise::server
