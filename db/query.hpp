// The guard of `regolith query`: users read the store with any SQL that only reads, on a
// read-only connection, and nothing they type can change it, attach another file or run
// without end. Kept apart from the command so that a fuzzer drives exactly this code.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "db/sqlite.hpp"

namespace db {

class ReadOnlyGuard {
 public:
  // Installs on c an authoriser that allows reading only, and stops a statement still
  // running timeout_s after this call. c should be opened with Mode::read_only as well.
  ReadOnlyGuard(Connection& c, double timeout_s);
  ~ReadOnlyGuard();  // takes both off the connection
  ReadOnlyGuard(const ReadOnlyGuard&) = delete;
  ReadOnlyGuard& operator=(const ReadOnlyGuard&) = delete;

  // The statements of sql, each prepared (and so authorised) before any runs. Throws
  // std::invalid_argument naming what was refused, or SQLite's message for SQL that does
  // not parse.
  std::vector<std::string> statements(const std::string& sql);

 private:
  static int authorise(void* self, int action, const char* a1, const char* a2, const char*, const char*);
  Connection& c_;
  std::string refused_;  // the first thing refused in the statement being prepared
  std::chrono::steady_clock::time_point until_;
};

}  // namespace db
