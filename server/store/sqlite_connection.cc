#include "store/sqlite_connection.h"

#include "store/job_store.h"

namespace mocapnoise::server {

SqliteConnection::~SqliteConnection() {
  for (auto& [sql, c] : cache_) sqlite3_finalize(c.stmt);
  sqlite3_close(db_);
}

SqliteConnection::Cached* SqliteConnection::Take(const char* sql) {
  auto [it, added] = cache_.try_emplace(sql);
  Cached& c = it->second;
  if (!added) {
    if (c.in_use) return nullptr;
    c.in_use = true;
    return &c;
  }
  // PERSISTENT: SQLite's hint for a statement that is kept and reused many times.
  if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &c.stmt, nullptr) != SQLITE_OK) {
    std::string msg = std::string("sqlite prepare: ") + sqlite3_errmsg(db_) + " in: " + sql;
    cache_.erase(it);
    throw StoreError(msg);
  }
  c.in_use = true;
  return &c;
}

}  // namespace mocapnoise::server
