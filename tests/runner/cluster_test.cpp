// Cluster runs: the longest-processing-time split, the manifest's text form, and the merge of
// shard stores (real SQLite files): exact, idempotent, and refusing what does not belong.
// The end-to-end run on a real SLURM is tests/slurm/slurm_test.sh.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "db/store.hpp"
#include "runner/cluster.hpp"
#include "tests/runner/process.hpp"

namespace {

using runner::Manifest;

TEST(Cluster, LongestJobsGoFirstEachToTheLightestShare) {
  std::vector<db::NewJob> jobs;
  for (double c : {4.0, 9.0, 7.0, 10.0, 5.0, 8.0, 6.0}) jobs.push_back({"id" + std::to_string(static_cast<int>(c)), "{}", "", c});
  // LPT by hand: 10->0, 9->1, 8->2, 7->2 (8 is the lightest), 6->1 (9), 5->0 (10), 4->0 (15, 15, 15: the first).
  const std::vector<int> s = runner::lpt_shares(jobs, 3);
  const std::vector<int> expected{0, 1, 2, 0, 0, 2, 1};  // for costs 4, 9, 7, 10, 5, 8, 6
  EXPECT_EQ(s, expected);
  std::vector<double> load(3, 0.0);
  for (std::size_t k = 0; k < jobs.size(); ++k) load[static_cast<std::size_t>(s[k])] += jobs[k].cost;
  EXPECT_EQ(load, (std::vector<double>{19, 15, 15}));
  EXPECT_THROW(runner::lpt_shares(jobs, 0), std::invalid_argument);
  // Equal costs: the identity decides, so the split does not depend on the store's row order.
  std::vector<db::NewJob> same{{"b", "", "", 1}, {"a", "", "", 1}, {"c", "", "", 1}};
  EXPECT_EQ(runner::lpt_shares(same, 2), (std::vector<int>{1, 0, 0}));
  // Jobs without a cost spread by count instead of piling on the first share.
  std::vector<db::NewJob> free{{"a", "", "", 0}, {"b", "", "", 0}, {"c", "", "", 0}, {"d", "", "", 0}};
  EXPECT_EQ(runner::lpt_shares(free, 2), (std::vector<int>{0, 1, 0, 1}));
}

TEST(Cluster, ManifestRoundTripsAnyTextAndRefusesDamage) {
  Manifest m;
  m.export_id = "00ff00ff00ff00ff";
  m.study = "d\u00fcne 'quoted' \"study\"";
  m.description = "tabs\there, newlines\nthere, a backslash \\ and \\n literally";
  m.fidelity = "draft";
  m.spec = "[study]\nname = \"x\"\r\n";
  m.physics = 2;
  m.tasks = 2;
  m.jobs = {{0, {"aa", "{\"slip\":0.3}", "slip=0.3\tgravity=1.63", 0.1 + 0.2}}, {1, {"bb", "{}", "", 7}}};
  const std::string text = runner::manifest_text(m);
  const Manifest r = runner::parse_manifest(text, "m");
  EXPECT_EQ(r.study, m.study);
  EXPECT_EQ(r.description, m.description);
  EXPECT_EQ(r.spec, m.spec);
  ASSERT_EQ(r.jobs.size(), 2u);
  EXPECT_EQ(r.jobs[0].job.label, m.jobs[0].job.label);
  EXPECT_EQ(r.jobs[0].job.params, m.jobs[0].job.params);
  EXPECT_EQ(r.jobs[0].job.cost, 0.1 + 0.2);  // 17 digits: the same double
  EXPECT_EQ(r.jobs[1].task, 1);

  const auto refused = [](const std::string& t, const std::string& what) {
    try {
      runner::parse_manifest(t, "m");
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted: " << what;
  };
  refused(text.substr(0, text.size() / 2), "");                      // cut short
  refused(text.substr(0, text.rfind("end\t")), "cut short");         // the end line missing
  refused("not a manifest\n", "not a regolith manifest");
  refused("", "empty");
  std::string bad_task = text;
  bad_task.replace(bad_task.find("job\t1\t"), 6, "job\t5\t");
  refused(bad_task, "task 5 is outside 0-1");
  std::string bad_count = text;
  bad_count.replace(bad_count.find("end\t2"), 5, "end\t3");
  refused(bad_count, "counts 3 jobs");
}

// A store with study "s" of the given jobs, and, for a shard, its export and task.
db::Store make_store(const std::string& path, const std::string& spec, const std::vector<db::NewJob>& jobs) {
  db::Store s = db::Store::open(path, true);
  s.add_study("s", "", "draft", spec, jobs);
  return s;
}

// Runs every pending job of the shard to a result whose dp_over_w is given per identity
// (load_N left out when with_load is false, its last series sample's slip as given).
void finish_all(db::Store& shard, const std::map<std::string, double>& dp, bool with_load = true, double slip = 0.3) {
  while (auto c = shard.claim("test:1", "s", 120, 3)) {
    db::ResultRow row;
    row.numbers = {{"dp_over_w", dp.at(c->identity)}, {"wall_seconds", 1.0 + c->id}};
    if (with_load) row.numbers.emplace_back("load_N", 9.81);
    row.texts = {{"bed_key", "k"}};
    std::vector<db::SeriesRow> series{{0, 0, 1, 2, 3, 4, 5, 6, 0.3}, {0.1, 0.01, 1.5, 2, 3, 4, 5, 6, slip}};
    ASSERT_TRUE(shard.finish(c->id, c->token, row, series, {}));
  }
}

// A shard of task 0 of export e1 holding the given jobs, finished as finish_all does.
void finished_shard(const std::string& path, const std::vector<db::NewJob>& jobs, const std::map<std::string, double>& dp,
                    bool with_load = true, double slip = 0.3) {
  db::Store shard = make_store(path, "spec", jobs);
  shard.set_shard_of({"e1", "s", 0});
  finish_all(shard, dp, with_load, slip);
}

TEST(Cluster, MergeIsExactIdempotentAndRefusesWhatDoesNotBelong) {
  test_process::TempDir dir;
  const std::vector<db::NewJob> jobs{{"a1", "{\"slip\":0.1}", "slip=0.1", 2}, {"b2", "{\"slip\":0.5}", "slip=0.5", 1}};
  db::Store main = make_store(dir / "main.db", "spec", jobs);
  main.record_export("e1", "s", dir.path.string(), 2, 2);
  {
    db::Store shard = make_store(dir / "task-0.db", "spec", {jobs[0]});
    shard.set_shard_of({"e1", "s", 0});
    finish_all(shard, {{"a1", 0.25}});
  }
  {
    db::Store shard = make_store(dir / "task-1.db", "spec", {jobs[1]});
    shard.set_shard_of({"e1", "s", 1});
  }
  const std::vector<std::string>& facts = runner::run_fact_columns();

  db::MergeReport r = main.merge_shard(dir / "task-0.db", "s", facts);
  EXPECT_EQ(r.copied, 1);
  EXPECT_EQ(r.share, 1);
  EXPECT_TRUE(r.wrote);
  r = main.merge_shard(dir / "task-1.db", "s", facts);  // nothing finished there yet
  EXPECT_EQ(r.copied, 0);
  EXPECT_EQ(r.unfinished, 1);
  const auto dp = [&](const std::string& id) {
    db::Statement q = main.connection().prepare("SELECT r.dp_over_w FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.identity = ?");
    q.bind(1, id);
    return q.step() ? q.real(0) : -1.0;
  };
  EXPECT_EQ(dp("a1"), 0.25);
  EXPECT_EQ(main.series(main.jobs("s", "done").at(0).id).size(), 2u);

  // Again: nothing changes, and the job counts as already here.
  r = main.merge_shard(dir / "task-0.db", "s", facts);
  EXPECT_FALSE(r.wrote);
  EXPECT_EQ(r.identical, 1);
  EXPECT_EQ(r.copied, 0);

  // The other task finishes later and comes in; status sees both tasks.
  {
    db::Store shard = db::Store::open(dir / "task-1.db", false);
    finish_all(shard, {{"b2", 0.5}});
  }
  EXPECT_EQ(main.merge_shard(dir / "task-1.db", "s", facts).copied, 1);
  const auto exports = main.exports("s");
  ASSERT_EQ(exports.size(), 1u);
  ASSERT_EQ(exports[0].merges.size(), 2u);
  EXPECT_EQ(exports[0].merges[1].done_jobs, 1);
  EXPECT_EQ(main.counts("s").at(0).status, "done");

  // A second copy of a1 with another result: refused by name, nothing of it written.
  {
    db::Store shard = make_store(dir / "other.db", "spec", {jobs[0]});
    shard.set_shard_of({"e1", "s", 0});
    finish_all(shard, {{"a1", 0.2500000001}});
  }
  try {
    main.merge_shard(dir / "other.db", "s", facts);
    ADD_FAILURE() << "a conflicting shard was merged";
  } catch (const db::MergeConflict& e) {
    EXPECT_NE(std::string(e.what()).find("a1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("dp_over_w"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dp("a1"), 0.25);

  // Another study file, another export, not a shard at all: refused.
  {
    db::Store shard = make_store(dir / "respec.db", "another spec", {jobs[0]});
    shard.set_shard_of({"e1", "s", 0});
  }
  EXPECT_THROW(main.merge_shard(dir / "respec.db", "s", facts), db::MergeConflict);
  {
    db::Store shard = make_store(dir / "foreign.db", "spec", {jobs[0]});
    shard.set_shard_of({"e9", "s", 0});
  }
  EXPECT_THROW(main.merge_shard(dir / "foreign.db", "s", facts), db::MergeConflict);
  { make_store(dir / "plain.db", "spec", {jobs[0]}); }
  EXPECT_THROW(main.merge_shard(dir / "plain.db", "s", facts), db::MergeConflict);
  // The wall time differs between copies, and is not a result: a shard that differs only
  // there merges as identical.
  {
    db::Store shard = make_store(dir / "slower.db", "spec", {jobs[0]});
    shard.set_shard_of({"e1", "s", 0});
    finish_all(shard, {{"a1", 0.25}});
    shard.connection().exec("UPDATE results SET wall_seconds = 99");
  }
  EXPECT_EQ(main.merge_shard(dir / "slower.db", "s", facts).identical, 1);
}

// A conflict on any job of a shard writes nothing of it, and a missing value, a different
// series or a different result each count as a conflict.
TEST(Cluster, AConflictAnywhereInAShardWritesNothingOfIt) {
  test_process::TempDir dir;
  const std::vector<db::NewJob> jobs{{"a1", "{\"slip\":0.1}", "slip=0.1", 2}, {"b2", "{\"slip\":0.5}", "slip=0.5", 1}};
  db::Store main = make_store(dir / "main.db", "spec", jobs);
  main.record_export("e1", "s", dir.path.string(), 1, 2);
  const std::vector<std::string>& facts = runner::run_fact_columns();
  finished_shard(dir / "b.db", {jobs[1]}, {{"b2", 0.5}});
  ASSERT_EQ(main.merge_shard(dir / "b.db", "s", facts).copied, 1);

  const auto refused = [&](const std::string& shard, const std::string& what) {
    try {
      main.merge_shard(shard, "s", facts);
      ADD_FAILURE() << shard << " was merged";
    } catch (const db::MergeConflict& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_EQ(main.jobs("s", "done").size(), 1u) << "a1 must not have come in with " << shard;
  };
  // a1 (first in identity order) would copy, b2 then conflicts: a1 must not stay copied.
  finished_shard(dir / "ab.db", jobs, {{"a1", 0.25}, {"b2", 0.75}});
  refused(dir / "ab.db", "dp_over_w");
  finished_shard(dir / "null.db", jobs, {{"a1", 0.25}, {"b2", 0.5}}, false);
  refused(dir / "null.db", "load_N");  // NULL there, 9.81 here
  finished_shard(dir / "series.db", jobs, {{"a1", 0.25}, {"b2", 0.5}}, true, 0.31);
  refused(dir / "series.db", "series");
  // The same results merge; the store then holds both.
  finished_shard(dir / "good.db", jobs, {{"a1", 0.25}, {"b2", 0.5}});
  const db::MergeReport r = main.merge_shard(dir / "good.db", "s", facts);
  EXPECT_EQ(r.copied, 1);
  EXPECT_EQ(r.identical, 1);
  EXPECT_EQ(main.jobs("s", "done").size(), 2u);
}

// The export's refusals name the bad value, and a study with nothing pending writes nothing.
TEST(Cluster, ExportRefusesBadInputAndWritesNothingWhenNothingIsPending) {
  test_process::TempDir dir;
  const std::string db = dir / "s.db", out = dir / "exp";
  const std::string tiny = std::string(REGOLITH_SOURCE_DIR) + "/studies/tiny.toml";
  ASSERT_EQ(test_process::run("study add " + tiny + " --db " + db).code, 0);
  auto r = test_process::run("export slurm tiny --db " + db + " --out " + out + " --time 24:61:00", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("--time = '24:61:00'"), std::string::npos) << r.out;
  r = test_process::run("export slurm nosuch --db " + db + " --out " + out, true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("no study named 'nosuch'"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out));
  r = test_process::run("export slurm tiny --db " + db + " --out " + out + " --tasks 9", true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 tasks"), std::string::npos) << r.out;  // no more tasks than jobs
  r = test_process::run("export slurm tiny --db " + db + " --out " + out, true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("already holds an export"), std::string::npos) << r.out;
  // Every job cancelled: nothing pending, nothing written.
  ASSERT_EQ(test_process::run("job cancel all --db " + db).code, 0);
  r = test_process::run("export slurm tiny --db " + db + " --out " + (dir / "exp2"), true);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("nothing pending"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "exp2"));
  r = test_process::run("worker --manifest " + out + "/manifest --task 6 --out " + out + "/shards", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("--task 6 is outside the manifest's tasks 0-5"), std::string::npos) << r.out;
}

}  // namespace
