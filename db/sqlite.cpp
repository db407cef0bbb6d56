#include "db/sqlite.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace db {

namespace {
std::atomic<double> g_busy_timeout{30};
}

void set_busy_timeout(double seconds) { g_busy_timeout.store(seconds); }
double busy_timeout() { return g_busy_timeout.load(); }

bool Error::store_unwritable() const {
  return code == SQLITE_FULL || code == SQLITE_READONLY || code == SQLITE_IOERR || code == SQLITE_BUSY || code == SQLITE_CANTOPEN ||
         code == SQLITE_PERM;
}

std::string explain(sqlite3* db, int code, const std::string& path) {
  std::string m = db ? sqlite3_errmsg(db) : sqlite3_errstr(code);
  char t[32];
  std::snprintf(t, sizeof t, "%g", busy_timeout());
  switch (code & 0xff) {
    case SQLITE_FULL:
      return m + ": the disk holding " + path + " is full, or the store reached its size limit; free space and run the command again"
                 " (what was stored before is intact)";
    case SQLITE_BUSY:
      return m + ": another process held the write lock of " + path + " for longer than the busy timeout (" + t +
             " s; regolith --busy-s N waits longer)";
    case SQLITE_READONLY:
      return m + ": " + path + " cannot be written (a read-only file, or a directory where its -wal and -shm files cannot be made)";
    case SQLITE_CANTOPEN:
      return m + ": " + path + " (does its directory exist, and may this user write there? the store keeps -wal and -shm files beside it)";
    case SQLITE_IOERR: return m + ": an input/output error on the disk holding " + path;
    default: return m;
  }
}

Connection::Connection(const std::string& path, Mode mode) : path_(path) {
  // URI filenames let a merge attach a shard read-only ("file:...?mode=ro"); Store::open
  // keeps a plain path that starts with "file:" from being read as one.
  int flags = SQLITE_OPEN_NOMUTEX | SQLITE_OPEN_URI;
  flags |= mode == Mode::read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (mode == Mode::create) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string why = explain(db_, rc, path);
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error("cannot open the database " + path + ": " + why, rc & 0xff);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, static_cast<int>(busy_timeout() * 1000));
}

Connection::~Connection() { sqlite3_close_v2(db_); }

void Connection::exec(const std::string& sql) {
  char* err = nullptr;
  if (const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err); rc != SQLITE_OK) {
    sqlite3_free(err);
    throw Error(path_ + ": " + explain(db_, rc, path_) + " (in: " + sql.substr(0, 80) + ")", rc & 0xff);
  }
}

void Connection::limit_size(std::int64_t bytes) {
  Statement q = prepare("PRAGMA page_size");
  q.step();
  const std::int64_t pages = std::max<std::int64_t>(1, bytes / q.integer(0));
  exec("PRAGMA max_page_count = " + std::to_string(pages));
}

Statement Connection::prepare(std::string_view sql) { return Statement(db_, sql); }

Statement::Statement(sqlite3* db, std::string_view sql) : db_(db), sql_(sql) {
  const int rc = sqlite3_prepare_v2(db_, sql_.data(), static_cast<int>(sql_.size()), &st_, nullptr);
  if (rc != SQLITE_OK) fail(rc);
}

Statement::~Statement() { sqlite3_finalize(st_); }

void Statement::fail(int rc) const {
  const char* file = sqlite3_db_filename(db_, "main");
  throw Error(explain(db_, rc, file && *file ? file : "the store") + " (in: " + sql_.substr(0, 120) + ")", rc & 0xff);
}

Statement& Statement::bind(int i, std::int64_t v) {
  if (const int rc = sqlite3_bind_int64(st_, i, v); rc != SQLITE_OK) fail(rc);
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (const int rc = sqlite3_bind_double(st_, i, v); rc != SQLITE_OK) fail(rc);
  return *this;
}
Statement& Statement::bind(int i, std::string_view v) {
  if (const int rc = sqlite3_bind_text(st_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT); rc != SQLITE_OK) fail(rc);
  return *this;
}
Statement& Statement::bind(int i, std::span<const std::uint8_t> b) {
  if (const int rc = sqlite3_bind_blob64(st_, i, b.data(), b.size(), SQLITE_TRANSIENT); rc != SQLITE_OK) fail(rc);
  return *this;
}
Statement& Statement::bind_null(int i) {
  if (const int rc = sqlite3_bind_null(st_, i); rc != SQLITE_OK) fail(rc);
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(st_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  fail(rc);
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() {
  sqlite3_reset(st_);
  sqlite3_clear_bindings(st_);
}

std::string Statement::text(int i) const {
  const auto* p = sqlite3_column_text(st_, i);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(st_, i))) : std::string();
}

std::vector<std::uint8_t> Statement::blob(int i) const {
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st_, i));
  const auto n = static_cast<std::size_t>(sqlite3_column_bytes(st_, i));
  return p ? std::vector<std::uint8_t>(p, p + n) : std::vector<std::uint8_t>();
}

Transaction::Transaction(Connection& c, bool immediate) : c_(c) { c_.exec(immediate ? "BEGIN IMMEDIATE" : "BEGIN"); }

Transaction::~Transaction() {
  if (!done_) sqlite3_exec(c_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  c_.exec("COMMIT");
  done_ = true;
}

bool looks_like_sqlite(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char head[16] = {};
  if (!f.read(head, sizeof head)) return false;
  return std::memcmp(head, "SQLite format 3", 16) == 0;
}

}  // namespace db
