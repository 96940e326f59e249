#pragma once
// One SQLite connection and the statements prepared on it, kept for the connection's life:
// a status query otherwise spends most of its time in SQLite's parser (profiled: ~23 % of an
// idle server's samples while GetJob was polled). Used by one thread at a time.

#include <sqlite3.h>

#include <string>
#include <unordered_map>

namespace mocapnoise::server {

class SqliteConnection {
 public:
  explicit SqliteConnection(sqlite3* db) : db_(db) {}
  ~SqliteConnection();  // finalizes the statements, then closes the connection
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  sqlite3* get() const { return db_; }

  struct Cached {
    sqlite3_stmt* stmt = nullptr;
    bool in_use = false;
  };
  // The statement prepared for `sql` on this connection (preparing it the first time), marked
  // in use; nullptr while that statement is in use already (a nested use: the caller prepares
  // its own). Throws StoreError when `sql` does not prepare.
  Cached* Take(const char* sql);

 private:
  sqlite3* db_;
  // Keys are the SQL texts, a fixed set (no statement embeds a value); node-based, so a
  // Cached* stays valid while others are added.
  std::unordered_map<std::string, Cached> cache_;
};

}  // namespace mocapnoise::server
