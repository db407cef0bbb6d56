// Fuzz target: the guard of `regolith query`. Whatever SQL comes in, the store's file and its
// WAL stay byte for byte as they were and no file appears beside them. The statements run on
// a connection that could write (`query` itself opens the file read-only as well), so the
// guard alone stands between the input and the store. A violation aborts, so libFuzzer keeps
// the input.
#include <sys/stat.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>

#include "db/query.hpp"
#include "db/store.hpp"

namespace {

namespace fs = std::filesystem;

struct Fixture {
  fs::path dir, file;
  std::string bytes, wal;         // the store's file and its WAL as made
  std::unique_ptr<db::Store> keeper;  // holds the WAL files, as `query` does
  std::size_t entries = 0;
  fs::path here;  // the working folder, where relative paths land
  std::size_t here_entries = 0;
};

std::string read_all(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

std::size_t count_entries(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

Fixture& fixture() {
  static Fixture* f = [] {
    auto* x = new Fixture;
    char tmpl[] = "/tmp/regolith-fuzz-query-XXXXXX";
    if (!mkdtemp(tmpl)) std::abort();
    x->dir = tmpl;
    x->file = x->dir / "store.db";
    {
      db::Store s = db::Store::open(x->file.string(), true);
      s.add_study("fuzz", "a store for the query fuzzer", "draft", "[study]\nname = \"fuzz\"\n",
                  {{"00112233445566778899aabbccddeeff", "{\"slip\":0.4}", "slip=0.4", 1.0},
                   {"ffeeddccbbaa99887766554433221100", "{\"slip\":0.7}", "slip=0.7", 2.0}});
      s.connection().exec("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    x->keeper = std::make_unique<db::Store>(db::Store::open(x->file.string(), false, true));
    x->bytes = read_all(x->file);
    x->wal = read_all(x->file.string() + "-wal");
    x->entries = count_entries(x->dir);
    // Relative paths (ATTACH 'x.db', VACUUM INTO 'copy.db') land in the working folder.
    x->here = fs::current_path();
    x->here_entries = count_entries(x->here);
    return x;
  }();
  return *f;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Fixture& f = fixture();
  const std::string sql(reinterpret_cast<const char*>(data), size);
  {
    db::Connection c(f.file.string(), db::Connection::Mode::read_write);
    db::ReadOnlyGuard guard(c, 2.0);
    try {
      for (const std::string& s : guard.statements(sql)) {
        sqlite3_stmt* raw = nullptr;
        if (sqlite3_prepare_v2(c.handle(), s.c_str(), -1, &raw, nullptr) == SQLITE_OK && raw) {
          for (int rows = 0; rows < 10000 && sqlite3_step(raw) == SQLITE_ROW; ++rows) {
          }
        }
        sqlite3_finalize(raw);
      }
    } catch (const std::invalid_argument&) {
    } catch (const db::Error&) {
    }
  }
  if (read_all(f.file) != f.bytes || read_all(f.file.string() + "-wal") != f.wal || count_entries(f.dir) != f.entries ||
      count_entries(f.here) != f.here_entries)
    std::abort();
  return 0;
}
