// The store and the runner end to end, through the executable on temporary databases:
// queue, run, re-add, stop gracefully, kill -9, resume to the same bits, two runners on one
// file, bad study files and foreign files left untouched, read-only queries.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "db/sqlite.hpp"
#include "db/store.hpp"
#include "tests/runner/process.hpp"

namespace {

namespace fs = std::filesystem;
using test_process::run;

const std::string kTiny = std::string(REGOLITH_SOURCE_DIR) + "/studies/tiny.toml";

using test_process::TempDir;

std::string bytes_of(const std::string& file) {
  std::ifstream f(file, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A digest of the store's files (main, WAL, shared memory), missing ones counted as absent.
std::string store_bytes(const std::string& db) {
  std::string all;
  for (const char* ext : {"", "-wal", "-shm"})
    all += std::string(ext) + ":" + (fs::exists(db + ext) ? std::to_string(std::hash<std::string>{}(bytes_of(db + ext))) : "absent") + " ";
  return all;
}

std::string query(const std::string& db, const std::string& sql) {
  const auto r = run("query \"" + sql + "\" --format csv --db " + db);
  EXPECT_EQ(r.code, 0) << sql;
  return r.out;
}

// Every stored figure of every job except the timings, in identity order.
std::string results_without_timings(const std::string& db) {
  return query(db,
               "SELECT j.identity, r.static_sinkage_m, r.static_vertical_N, r.drawbar_pull_N_mean, r.drawbar_pull_N_se, "
               "r.torque_Nm_mean, r.torque_Nm_sd, r.vertical_N_mean, r.sinkage_m_mean, r.lug_sinkage_m_se, r.dp_over_w, "
               "r.t_over_wr, r.actual_slip, r.elements, r.sink_steps, r.drive_steps, r.bed_key, r.drive_work_J, "
               "r.drive_energy_balance, r.inertial_number, r.overlap_mean_ratio, r.overlap_max_ratio, r.charge_ratio_estimate "
               "FROM results r "
               "JOIN jobs j ON j.id = r.job_id ORDER BY j.identity") +
         query(db, "SELECT j.identity, s.* FROM series s JOIN jobs j ON j.id = s.job_id ORDER BY j.identity, s.idx") +
         query(db, "SELECT j.identity, s.idx, s.t_s, s.wheel_x_m, hex(s.element_data), hex(s.contact_data), hex(s.element_body), hex(s.contact_pairs) FROM snapshots s "
                   "JOIN jobs j ON j.id = s.job_id ORDER BY j.identity, s.idx");
}

int number(const std::string& csv) {  // the single value of a one-cell query
  const auto nl = csv.find('\n');
  return std::stoi(csv.substr(nl + 1));
}

bool wait_for(const std::string& db, const std::string& sql, int at_least, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    const auto r = run("query \"" + sql + "\" --format csv --db " + db);
    if (r.code == 0 && number(r.out) >= at_least) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

TEST(Store, QueueRunStopKillResumeToTheSameBits) {
  TempDir dir;
  const std::string ref = dir / "ref.db", db = dir / "resumed.db";
  auto r = run("study add " + kTiny + " --db " + ref);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 jobs, 6 new, 0 reused"), std::string::npos) << r.out;
  r = run("run --threads 2 --db " + ref, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(number(query(ref, "SELECT count(*) FROM results")), 6);
  // The two settings' first jobs keep their wheels at rest; most of the others drive from
  // there (which ones depends on the slots' timing; the results below do not).
  const auto rest = r.out.find(" drove from a wheel already at rest");
  ASSERT_NE(rest, std::string::npos) << r.out;
  EXPECT_GE(std::stoi(r.out.substr(r.out.rfind(' ', rest - 1) + 1)), 2) << r.out;
  EXPECT_EQ(number(query(ref, "SELECT count(*) FROM beds WHERE spec LIKE 'wheel at rest on bed %'")), 2);
  EXPECT_EQ(number(query(ref, "SELECT count(*) FROM series")), 6 * 50);
  r = run("study add " + kTiny + " --db " + ref);
  EXPECT_NE(r.out.find("0 new, 6 reused"), std::string::npos) << r.out;

  // The same study, stopped with SIGINT after a checkpoint, then killed with SIGKILL after
  // another, then run to the end.
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  const std::string runner = "run --threads 1 --checkpoint-s 0.3 --db " + db;
  pid_t pid = test_process::start(runner);
  ASSERT_TRUE(wait_for(db, "SELECT count(*) FROM checkpoints", 1, 60));
  kill(pid, SIGINT);
  EXPECT_EQ(test_process::wait(pid), 130);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs WHERE status = 'running'")), 0);
  // A graceful stop costs no attempt; its checkpoint keeps the wall time run so far.
  EXPECT_EQ(number(query(db, "SELECT coalesce(sum(attempts), 0) FROM jobs WHERE status = 'pending'")), 0);
  EXPECT_EQ(number(query(db, "SELECT min(seconds) > 0 FROM checkpoints")), 1);
  pid = test_process::start(runner);
  ASSERT_TRUE(wait_for(db, "SELECT count(*) FROM jobs WHERE resumes > 0", 1, 60));
  ASSERT_TRUE(wait_for(db, "SELECT count(*) FROM checkpoints c JOIN jobs j ON j.id = c.job_id WHERE j.status = 'running'", 1, 60));
  kill(pid, SIGKILL);
  EXPECT_EQ(test_process::wait(pid), 128 + SIGKILL);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs WHERE status = 'running'")), 1);
  r = run("run --threads 2 --db " + db, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs WHERE status = 'done'")), 6);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM results")), 6);
  EXPECT_GE(number(query(db, "SELECT sum(resumes) FROM jobs")), 2);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM checkpoints")), 0);
  // A resumed job's wall time holds its earlier attempts (at least one 0.3 s checkpoint interval).
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.resumes > 0 AND r.wall_seconds < 0.3")), 0);
  EXPECT_EQ(results_without_timings(db), results_without_timings(ref));
}

TEST(Store, TwoRunnersRunEachJobOnce) {
  TempDir dir;
  const std::string db = dir / "shared.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  const pid_t a = test_process::start("run --threads 1 --db " + db);
  const pid_t b = test_process::start("run --threads 1 --db " + db);
  EXPECT_EQ(test_process::wait(a), 0);
  EXPECT_EQ(test_process::wait(b), 0);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM results")), 6);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs WHERE status = 'done' AND attempts = 1")), 6);
  // Both runners worked: the claims interleaved.
  EXPECT_EQ(number(query(db, "SELECT count(DISTINCT worker) FROM jobs")), 2);
  const auto s = run("status --db " + db);
  EXPECT_NE(s.out.find("done 6"), std::string::npos) << s.out;
}

TEST(Store, BadStudyFilesChangeNothing) {
  TempDir dir;
  const std::string db = dir / "s.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  const std::string before = store_bytes(db);
  const std::vector<std::pair<std::string, std::string>> bad{
      {"[study]\nname = \"b\"\n[run\n", "TOML syntax"},
      {"[study]\nname = \"b\"\n[wheel]\nlug_hieght = 0.01\n", "did you mean 'lug_height'"},
      {"[study]\nname = \"b\"\n[environment]\ngravity = -1\n", "environment.gravity = -1 is out of range"},
      {"[study]\nname = \"b\"\n[sweep]\nslip = [0.5, 1.5]\n", "sweep.slip = 1.5"},
      {"[study]\nname = \"b\"\n[terrain]\ndepth = 0.01\n", "lug_height"},
  };
  for (const auto& [text, says] : bad) {
    const std::string file = dir / "bad.toml";
    std::ofstream(file) << text;
    const auto r = run("study add " + file + " --db " + db, true);
    EXPECT_NE(r.code, 0) << text;
    EXPECT_NE(r.out.find(says), std::string::npos) << r.out;
    EXPECT_EQ(store_bytes(db), before) << text;
  }
  // A missing store is not created by a bad file either.
  const std::string fresh = dir / "fresh.db";
  EXPECT_NE(run("study add " + dir / "bad.toml" + " --db " + fresh).code, 0);
  EXPECT_FALSE(fs::exists(fresh));
}

TEST(Store, ForeignAndDamagedFilesAreRefusedUntouched) {
  TempDir dir;
  const std::string text = dir / "notes.db";
  std::ofstream(text) << "these are my notes, not a database\n";
  const std::string damaged = dir / "damaged.db";
  {
    std::ofstream f(damaged, std::ios::binary);
    f.write("SQLite format 3", 16);
    f << std::string(4000, '\x7f');
  }
  for (const std::string& file : {text, damaged}) {
    const std::string before = bytes_of(file);
    for (const std::string& cmd : {"study add " + kTiny, std::string("status"), std::string("run"),
                                   std::string("query \"SELECT 1\"")}) {
      const auto r = run(cmd + " --db " + file, true);
      EXPECT_NE(r.code, 0) << cmd;
      EXPECT_NE(r.out.find("is not a regolith database"), std::string::npos) << cmd << ": " << r.out;
      EXPECT_TRUE(bytes_of(file) == before) << cmd;
      EXPECT_FALSE(fs::exists(file + "-wal"));
    }
  }
  const std::string empty = dir / "empty.db";
  std::ofstream(empty).close();
  const auto q = run("query \"SELECT 1\" --db " + empty, true);
  EXPECT_NE(q.code, 0);
  EXPECT_NE(q.out.find("an empty file"), std::string::npos) << q.out;
  EXPECT_EQ(fs::file_size(empty), 0u);
  const auto missing = run("status --db " + dir / "missing.db", true);
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.out.find("no database at"), std::string::npos) << missing.out;
}

TEST(Store, QueryIsReadOnly) {
  TempDir dir;
  const std::string db = dir / "q.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  const std::string before = store_bytes(db);
  for (const std::string sql :
       {"INSERT INTO studies(name, spec, created) VALUES ('x', '', '')", "UPDATE jobs SET status = 'done'", "DELETE FROM jobs",
        "ATTACH DATABASE 'other.db' AS o", "PRAGMA user_version = 7", "PRAGMA journal_mode = DELETE", "DROP TABLE jobs",
        "SELECT 1; DELETE FROM jobs", "CREATE TABLE t(x)", "VACUUM INTO 'copy.db'", "REINDEX", "ANALYZE", "SAVEPOINT a"}) {
    const auto r = run("query \"" + sql + "\" --db " + db, true);
    EXPECT_NE(r.code, 0) << sql;
    EXPECT_NE(r.out.find("read-only"), std::string::npos) << sql << ": " << r.out;
    EXPECT_EQ(store_bytes(db), before) << sql;
  }
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs")), 6);
  EXPECT_EQ(query(db, "PRAGMA integrity_check"), "integrity_check\nok\n");
  // No value past 128 MB: a query cannot take the machine's memory.
  const auto big = run("query \"SELECT length(randomblob(200000000))\" --db " + db, true);
  EXPECT_NE(big.code, 0);
  EXPECT_NE(big.out.find("too big"), std::string::npos) << big.out;
  EXPECT_FALSE(fs::exists(dir / "copy.db"));
  const auto json = run("query \"SELECT label FROM study_jobs ORDER BY label LIMIT 1\" --format json --db " + db);
  EXPECT_EQ(json.out, "[{\"label\":\"gravity=1.63 charge_scale=1 slip=0.1\"}]\n");
  const auto schema = run("query --schema");
  EXPECT_NE(schema.out.find("drawbar_pull_N_se"), std::string::npos);
}

}  // namespace

namespace {

TEST(Store, StudyAndJobCommands) {
  TempDir dir;
  const std::string db = dir / "c.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  auto r = run("study list --db " + db);
  EXPECT_NE(r.out.find("tiny"), std::string::npos) << r.out;
  r = run("study show tiny --db " + db);
  EXPECT_NE(r.out.find("slip = [0.1, 0.4, 0.7]"), std::string::npos) << r.out;
  EXPECT_NE(run("study show nosuch --db " + db).code, 0);
  // An id names one job only; a prefix needs 4 hex digits; patterns are refused.
  r = run("job cancel 1 --db " + db);
  EXPECT_EQ(r.out, "cancelled 1 job\n");
  for (const char* bad : {"'%'", "'_'", "ab", "'1 OR 1'"}) EXPECT_NE(run(std::string("job cancel ") + bad + " --db " + db).code, 0) << bad;
  r = run("job cancel all --db " + db);
  EXPECT_NE(r.out.find("cancelled 5 jobs"), std::string::npos) << r.out;
  EXPECT_EQ(run("run --db " + db).code, 0);  // nothing to do
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs WHERE status = 'cancelled'")), 6);
  r = run("job retry all --db " + db);
  EXPECT_NE(r.out.find("requeued 6 jobs"), std::string::npos) << r.out;
  r = run("study remove tiny --db " + db);
  EXPECT_NE(r.out.find("6 jobs"), std::string::npos) << r.out;
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM jobs")), 0);
}

TEST(Store, AFailingJobIsRetriedThenMarkedFailedWithItsReason) {
  TempDir dir;
  const std::string db = dir / "f.db", file = dir / "unsettled.toml";
  // A settling budget of 10 steps: the bed cannot settle, every attempt fails.
  std::ofstream(file) << "[study]\nname = \"unsettled\"\n[terrain]\ndepth = 0.025\nsize_scale = 4.0\n"
                                          "max_settle_steps = 10\n[wheel]\ndiameter = 0.06\nlugs = 6\nlug_height = 0.008\n"
                                          "[run]\ntravel = 0.01\n";
  ASSERT_EQ(run("study add " + file + " --db " + db).code, 0);
  const auto r = run("run --max-attempts 2 --threads 1 --db " + db, true);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("failed on attempt 2"), std::string::npos) << r.out;
  EXPECT_EQ(number(query(db, "SELECT attempts FROM jobs WHERE status = 'failed'")), 2);
  const auto s = run("status --db " + db);
  EXPECT_NE(s.out.find("did not settle"), std::string::npos) << s.out;
  EXPECT_EQ(run("job retry all --db " + db).out, "requeued 1 job\n");
}

}  // namespace

namespace {

// A runner that stops heartbeating (frozen with SIGSTOP) loses its job to another runner
// after --stale-s; when it wakes, it finds the job gone and writes nothing.
// A frozen runner's job taken over after its heartbeat goes stale: tests/faults/campaign.sh
// stall (the test `faults`).

}  // namespace

namespace {

TEST(Store, FitCompareAndTerramechOnAFinishedStudy) {
  TempDir dir;
  const std::string db = dir / "fit.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  // Before any job is done there is nothing to fit.
  auto r = run("fit tiny --db " + db, true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("no finished jobs"), std::string::npos) << r.out;
  ASSERT_EQ(run("run --threads 2 --db " + db).code, 0);
  r = run("fit tiny --model poly,saturating,bekker --quantity dp_over_w,drawbar_pull --db " + db, true);
  ASSERT_EQ(r.code, 0) << r.out;
  // Grouped by the study's sweep keys (less slip): two groups.
  EXPECT_NE(r.out.find("gravity=9.81 charge_scale=0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("gravity=1.63 charge_scale=1"), std::string::npos) << r.out;
  // The Earth group is fitted by every model; the tiny study's lunar wheel hops at its
  // speed (a vertical force near zero over the window), and a job with a standard error of
  // zero is refused with its name rather than fitted.
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM fits WHERE group_key = 'gravity=9.81 charge_scale=0'")), 2 * 3);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM fits WHERE model = 'bekker' AND group_key = 'gravity=9.81 charge_scale=0' "
                             "AND json_extract(params, '$.phi') IS NOT NULL")), 2);
  if (r.out.find("not fitted") != std::string::npos) {
    EXPECT_NE(r.out.find("cannot be weighted"), std::string::npos) << r.out;
  }
  r = run("fit tiny --model poly --by nosuchkey --db " + db, true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("'nosuchkey' is not a study key"), std::string::npos) << r.out;
  r = run("compare tiny --a gravity=9.81 --b gravity=1.63 --scaling gsl --format json --db " + db);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"gsl_predicted_b\":"), std::string::npos) << r.out;
  EXPECT_NE(run("compare tiny --a gravity=3.71 --b gravity=1.63 --db " + db).code, 0);
  // The surrogate: built with its cross-validated errors, queried between the settings
  // (along the line the study's keys were swept on: charge 1 on the Moon, 0 on Earth), exported.
  r = run("surrogate build tiny --db " + db, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM surrogates")), 5);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM surrogate_curves")), 5 * 2);
  r = run("surrogate query tiny --slip 0.4 --gravity 5.72 --charge-scale 0.5 --format json --db " + db);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"extrapolation\":false"), std::string::npos) << r.out;
  r = run("surrogate query tiny --slip 0.4 --gravity 20 --db " + db);
  EXPECT_NE(r.out.find("EXTRAPOLATION"), std::string::npos) << r.out;
  ASSERT_EQ(run("surrogate export tiny --format csv --out " + dir / "table.csv" + " --db " + db).code, 0);
  const std::string table = bytes_of(dir / "table.csv");
  EXPECT_NE(table.find("quantity,unit,group,gravity,charge_scale,slip,value,se,extrapolation"), std::string::npos) << table;
  r = run("terramech --model wong-reece --soil carrier-lunar --slip 0.2 --format json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"sinkage_m\":"), std::string::npos) << r.out;
}

}  // namespace

namespace {

// A store of schema 1 (before fits and surrogates) is migrated forward on first use, keeping its data; a
// read-only query refuses to migrate it.
TEST(Store, OlderSchemaIsMigratedForward) {
  TempDir dir;
  const std::string db = dir / "old.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  {
    db::Connection c(db, db::Connection::Mode::read_write);
    c.exec("DROP TABLE fits; DROP TABLE surrogate_curves; DROP TABLE surrogates; DROP TABLE biaxial_tests; "
           "DROP TABLE shard_merges; DROP TABLE exports; DROP TABLE shard_of; "
           "ALTER TABLE snapshots DROP COLUMN element_body; "
           "ALTER TABLE snapshots DROP COLUMN contact_pairs; ALTER TABLE results DROP COLUMN drive_work_J; "
           "ALTER TABLE results DROP COLUMN drive_dissipated_J; ALTER TABLE results DROP COLUMN drive_energy_balance; "
           "ALTER TABLE results DROP COLUMN inertial_number; ALTER TABLE results DROP COLUMN overlap_mean_ratio; "
           "ALTER TABLE results DROP COLUMN overlap_max_ratio; ALTER TABLE results DROP COLUMN memory_bytes; "
           "ALTER TABLE results DROP COLUMN charge_ratio_estimate; ALTER TABLE results DROP COLUMN electrostatics_skipped; "
           "ALTER TABLE results DROP COLUMN frozen_share; "
           "ALTER TABLE checkpoints DROP COLUMN seconds; "
           "DELETE FROM schema_version; INSERT INTO schema_version VALUES (1)");
  }
  auto r = run("query \"SELECT 1\" --db " + db, true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("needs migrating"), std::string::npos) << r.out;
  r = run("status --db " + db);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("pending 6"), std::string::npos) << r.out;
  EXPECT_EQ(number(query(db, "SELECT version FROM schema_version")), db::kSchemaVersion);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM fits")), 0);
  // Schema 4 added columns to a table schema 1 made.
  EXPECT_EQ(number(query(db, "SELECT count(element_body) + count(contact_pairs) FROM snapshots")), 0);
  EXPECT_EQ(number(query(db, "SELECT count(drive_energy_balance) FROM results")), 0);
  EXPECT_EQ(number(query(db, "SELECT count(inertial_number) + count(memory_bytes) FROM results")), 0);  // schema 6
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM surrogate_curves")), 0);
  EXPECT_EQ(number(query(db, "SELECT count(*) FROM biaxial_tests")), 0);  // schema 7
  EXPECT_EQ(number(query(db, "SELECT count(frozen_share) FROM results")), 0);  // schema 9
  EXPECT_EQ(number(query(db, "SELECT (SELECT count(*) FROM exports) + (SELECT count(*) FROM shard_merges)")), 0);  // schema 8
}

}  // namespace
