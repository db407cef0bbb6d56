// A thin RAII layer over the SQLite C API: a connection, prepared statements with typed
// binds and columns, and transactions that roll back unless committed. Every failure throws
// db::Error with SQLite's message and the statement it came from.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace db {

struct Error : std::runtime_error {
  explicit Error(const std::string& what, int code = SQLITE_ERROR) : std::runtime_error(what), code(code) {}
  int code;  // SQLite's primary result code
  // The store cannot take writes (a full disk or size limit, a read-only file or directory,
  // an I/O error, a lock held past the busy timeout): every job would fail the same way, so
  // the work should stop rather than try the next job.
  bool store_unwritable() const;
};

// How long a connection waits for another process's write lock before SQLITE_BUSY; set once
// at start-up (`regolith --busy-s`), read by every connection opened after.
void set_busy_timeout(double seconds);
double busy_timeout();

// SQLite's message with what the result code means for a regolith store and what to do.
std::string explain(sqlite3* db, int code, const std::string& path);

class Statement;

class Connection {
 public:
  enum class Mode { read_write, create, read_only };
  Connection(const std::string& path, Mode mode);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void exec(const std::string& sql);  // one or more statements without results
  Statement prepare(std::string_view sql);
  std::int64_t last_insert_id() const { return sqlite3_last_insert_rowid(db_); }
  int changes() const { return sqlite3_changes(db_); }
  // Stop growing the file past this many bytes (PRAGMA max_page_count): writes past it
  // fail with SQLITE_FULL, as on a full disk.
  void limit_size(std::int64_t bytes);
  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(Statement&& o) noexcept : db_(o.db_), st_(o.st_), sql_(std::move(o.sql_)) { o.st_ = nullptr; }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds by position, from 1.
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, std::span<const std::uint8_t> blob);
  Statement& bind_null(int i);
  template <class... T>
  Statement& bind_all(const T&... v) {
    int i = 1;
    (bind(i++, v), ...);
    return *this;
  }

  bool step();  // true: a row is ready
  void run();   // steps to the end, ignoring rows
  void reset();

  int columns() const { return sqlite3_column_count(st_); }
  std::string column_name(int i) const { return sqlite3_column_name(st_, i); }
  int type(int i) const { return sqlite3_column_type(st_, i); }
  bool is_null(int i) const { return type(i) == SQLITE_NULL; }
  std::int64_t integer(int i) const { return sqlite3_column_int64(st_, i); }
  double real(int i) const { return sqlite3_column_double(st_, i); }
  std::string text(int i) const;
  std::vector<std::uint8_t> blob(int i) const;
  sqlite3_stmt* handle() { return st_; }

 private:
  [[noreturn]] void fail(int rc) const;
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
  std::string sql_;
};

// BEGIN IMMEDIATE (takes the write lock at once, waiting out the busy timeout) or a deferred
// read transaction; rolls back in the destructor unless commit() ran.
class Transaction {
 public:
  explicit Transaction(Connection& c, bool immediate = true);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& c_;
  bool done_ = false;
};

// The first 16 bytes of every SQLite database file. Opens and closes the file: never call it
// while this process has a connection to that file open (the close drops SQLite's locks).
bool looks_like_sqlite(const std::string& path);

}  // namespace db
