#include "store/sqlite_read_pool.h"

#include "store/job_store.h"

namespace mocapnoise::server {

SqliteReadPool::Connection SqliteReadPool::Acquire() {
  {
    std::lock_guard lock(mu_);
    if (!idle_.empty()) {
      std::unique_ptr<SqliteConnection> db = std::move(idle_.back());
      idle_.pop_back();
      return Connection(*this, std::move(db));
    }
  }
  sqlite3* db = nullptr;
  // NOMUTEX: a connection is used by one thread at a time (the pool hands it out).
  if (sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw StoreError("cannot open " + path_ + " for reading: " + msg);
  }
  sqlite3_busy_timeout(db, 5000);
  return Connection(*this, std::make_unique<SqliteConnection>(db));
}

void SqliteReadPool::Release(std::unique_ptr<SqliteConnection> db) {
  std::lock_guard lock(mu_);
  idle_.push_back(std::move(db));
}

}  // namespace mocapnoise::server
