#include "db/query.hpp"

#include <stdexcept>

namespace db {

ReadOnlyGuard::ReadOnlyGuard(Connection& c, double timeout_s)
    : c_(c),
      until_(std::chrono::steady_clock::now() +
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s))) {
  sqlite3_set_authorizer(c_.handle(), authorise, this);
  // No value past 128 MB (randomblob(1e9) || randomblob(1e9) would take gigabytes); the
  // largest stored blob, a paper-scale snapshot, is a few MB.
  sqlite3_limit(c_.handle(), SQLITE_LIMIT_LENGTH, 128 << 20);
  // A runaway query (a recursive CTE without an end) is stopped; while it runs, its snapshot
  // would keep the runners' WAL from being checkpointed.
  sqlite3_progress_handler(
      c_.handle(), 100000, [](void* p) { return std::chrono::steady_clock::now() > static_cast<ReadOnlyGuard*>(p)->until_ ? 1 : 0; },
      this);
}

ReadOnlyGuard::~ReadOnlyGuard() {
  sqlite3_progress_handler(c_.handle(), 0, nullptr, nullptr);
  sqlite3_set_authorizer(c_.handle(), nullptr, nullptr);
}

int ReadOnlyGuard::authorise(void* self, int action, const char* a1, const char* a2, const char*, const char*) {
  auto* g = static_cast<ReadOnlyGuard*>(self);
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_FUNCTION:
    case SQLITE_RECURSIVE: return SQLITE_OK;
    case SQLITE_PRAGMA: {
      const std::string name = a1 ? a1 : "";
      // Pragmas that only read, with or without an argument (a table, an index, a limit).
      static const char* readers[] = {"table_info",  "table_xinfo",     "index_list",      "index_info",
                                      "index_xinfo", "foreign_key_list", "integrity_check", "quick_check"};
      for (const char* r : readers)
        if (name == r) return SQLITE_OK;
      // Pragmas that read without an argument and set with one.
      if ((name == "user_version" || name == "schema_version" || name == "page_count" || name == "page_size" ||
           name == "freelist_count") &&
          !a2)
        return SQLITE_OK;
      if (g->refused_.empty()) g->refused_ = "PRAGMA " + name + (a2 ? std::string(" = ") + a2 : "");
      return SQLITE_DENY;
    }
    default: break;
  }
  const char* what = "a writing statement";
  switch (action) {
    case SQLITE_INSERT: what = "INSERT"; break;
    case SQLITE_UPDATE: what = "UPDATE"; break;
    case SQLITE_DELETE: what = "DELETE"; break;
    case SQLITE_ATTACH: what = "ATTACH"; break;
    case SQLITE_DETACH: what = "DETACH"; break;
    case SQLITE_TRANSACTION: what = "a transaction"; break;
    case SQLITE_CREATE_TABLE:
    case SQLITE_CREATE_INDEX:
    case SQLITE_CREATE_VIEW:
    case SQLITE_CREATE_TRIGGER:
    case SQLITE_CREATE_TEMP_TABLE:
    case SQLITE_CREATE_TEMP_VIEW:
    case SQLITE_CREATE_TEMP_INDEX:
    case SQLITE_CREATE_TEMP_TRIGGER:
    case SQLITE_CREATE_VTABLE: what = "CREATE"; break;
    case SQLITE_DROP_TABLE:
    case SQLITE_DROP_INDEX:
    case SQLITE_DROP_VIEW:
    case SQLITE_DROP_TRIGGER:
    case SQLITE_DROP_TEMP_TABLE:
    case SQLITE_DROP_TEMP_VIEW:
    case SQLITE_DROP_TEMP_INDEX:
    case SQLITE_DROP_TEMP_TRIGGER:
    case SQLITE_DROP_VTABLE: what = "DROP"; break;
    case SQLITE_ALTER_TABLE: what = "ALTER"; break;
    case SQLITE_ANALYZE: what = "ANALYZE"; break;
    case SQLITE_REINDEX: what = "REINDEX"; break;
    case SQLITE_SAVEPOINT: what = "a savepoint"; break;
    default: break;
  }
  if (g->refused_.empty()) g->refused_ = what;
  return SQLITE_DENY;
}

std::vector<std::string> ReadOnlyGuard::statements(const std::string& sql) {
  std::vector<std::string> out;
  for (const char* rest = sql.c_str(); rest && *rest;) {
    const char* tail = nullptr;
    sqlite3_stmt* raw = nullptr;
    refused_.clear();
    const int rc = sqlite3_prepare_v2(c_.handle(), rest, -1, &raw, &tail);
    const bool read_only = rc == SQLITE_OK && (!raw || sqlite3_stmt_readonly(raw));
    sqlite3_finalize(raw);
    if (rc != SQLITE_OK && refused_.empty()) throw std::invalid_argument(std::string("query: ") + sqlite3_errmsg(c_.handle()));
    if (rc != SQLITE_OK || !read_only)
      throw std::invalid_argument("query is read-only: " + (refused_.empty() ? std::string("a writing statement") : refused_) +
                                  " refused (the store changes only through the study, run and job commands)");
    if (raw) out.emplace_back(rest, static_cast<std::size_t>(tail - rest));
    if (!tail || tail == rest) break;
    rest = tail;
  }
  return out;
}

}  // namespace db
