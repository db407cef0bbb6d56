// Cluster runs in the store: exports, shard stores and the exact merge of their results.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "db/store.hpp"

namespace db {
namespace {

// A table's columns in schema order, job_id left out.
std::vector<std::string> columns_of(Connection& c, const std::string& schema, const std::string& table) {
  std::vector<std::string> out;
  Statement q = c.prepare("SELECT name FROM pragma_table_info(?, ?)");
  q.bind_all(table, schema);
  while (q.step())
    if (q.text(0) != "job_id") out.push_back(q.text(0));
  return out;
}

std::string joined(const std::vector<std::string>& cols, const std::string& prefix) {
  std::string s;
  for (const std::string& c : cols) s += (s.empty() ? "" : ", ") + prefix + c;
  return s;
}

// A path as a URI's path: everything but unreserved characters and / percent-encoded.
std::string uri_path(const std::string& p) {
  std::string o;
  for (unsigned char c : p) {
    if (std::isalnum(c) || c == '/' || c == '.' || c == '_' || c == '-' || c == '~') {
      o += static_cast<char>(c);
    } else {
      char h[4];
      std::snprintf(h, sizeof h, "%%%02X", c);
      o += h;
    }
  }
  return o;
}

// Detaches the shard however the merge ends.
struct Attached {
  Connection& c;
  ~Attached() {
    try {
      c.exec("DETACH DATABASE shard");
    } catch (const Error&) {
    }
  }
};

}  // namespace

std::vector<NewJob> Store::pending_jobs(const std::string& study) {
  Statement q = c_->prepare(
      "SELECT j.identity, j.params, sj.label, j.cost FROM jobs j JOIN study_jobs sj ON sj.job_id = j.id "
      "JOIN studies s ON s.id = sj.study_id WHERE s.name = ? AND j.status = 'pending' ORDER BY j.identity");
  q.bind(1, study);
  std::vector<NewJob> out;
  while (q.step()) out.push_back({q.text(0), q.text(1), q.text(2), q.real(3)});
  return out;
}

void Store::record_export(const std::string& id, const std::string& study, const std::string& dir, int tasks, int jobs) {
  Statement q = c_->prepare(
      "INSERT INTO exports (id, study_id, dir, tasks, jobs, created) SELECT ?, id, ?, ?, ?, ? FROM studies WHERE name = ?");
  q.bind_all(id, dir, tasks, jobs, utc_now(), study);
  q.run();
  if (c_->changes() != 1) throw Error("no study named '" + study + "' to record the export of");
}

std::vector<ExportInfo> Store::exports(const std::string& study) {
  std::string sql =
      "SELECT e.id, s.name, e.dir, e.created, e.tasks, e.jobs FROM exports e JOIN studies s ON s.id = e.study_id";
  if (!study.empty()) sql += " WHERE s.name = ?";
  sql += " ORDER BY e.created, e.id";
  Statement q = c_->prepare(sql);
  if (!study.empty()) q.bind(1, study);
  std::vector<ExportInfo> out;
  while (q.step()) {
    ExportInfo e;
    e.id = q.text(0), e.study = q.text(1), e.dir = q.text(2), e.created = q.text(3);
    e.tasks = static_cast<int>(q.integer(4)), e.jobs = static_cast<int>(q.integer(5));
    out.push_back(e);
  }
  for (ExportInfo& e : out) {
    Statement m = c_->prepare(
        "SELECT task, share_jobs, done_jobs, merged_jobs, shard, merged FROM shard_merges WHERE export_id = ? ORDER BY task");
    m.bind(1, e.id);
    while (m.step())
      e.merges.push_back({static_cast<int>(m.integer(0)), static_cast<int>(m.integer(1)), static_cast<int>(m.integer(2)),
                          static_cast<int>(m.integer(3)), m.text(4), m.text(5)});
  }
  return out;
}

void Store::set_shard_of(const ShardOf& s) {
  Transaction tx(*c_);
  c_->exec("DELETE FROM shard_of");
  Statement q = c_->prepare("INSERT INTO shard_of (export_id, task, study) VALUES (?, ?, ?)");
  q.bind_all(s.export_id, s.task, s.study);
  q.run();
  tx.commit();
}

std::optional<ShardOf> Store::shard_of() {
  Statement q = c_->prepare("SELECT export_id, task, study FROM shard_of");
  if (!q.step()) return std::nullopt;
  return ShardOf{q.text(0), q.text(2), static_cast<int>(q.integer(1))};
}

int Store::requeue_running() {
  Statement q = c_->prepare(
      "UPDATE jobs SET status = 'pending', claim_token = NULL, worker = NULL, heartbeat = NULL WHERE status = 'running'");
  q.run();
  return c_->changes();
}

MergeReport Store::merge_shard(const std::string& shard_path, const std::string& study,
                               const std::vector<std::string>& run_facts) {
  namespace fs = std::filesystem;
  // Opened on its own first: a file that is not a current regolith store is refused untouched.
  { Store::open(shard_path, false, true); }
  std::error_code ec;
  const std::string shard_name = fs::weakly_canonical(shard_path, ec).string();
  {
    // Read-only: the merge takes no lock on the shard, so a task still running keeps
    // writing it (the merge sees what it had finished), and a shard on a read-only copy merges.
    Statement a = c_->prepare("ATTACH DATABASE ? AS shard");
    a.bind(1, "file:" + uri_path(fs::absolute(shard_path, ec).string()) + "?mode=ro");
    a.run();
  }
  Attached detach{*c_};
  Transaction tx(*c_);
  MergeReport r;

  // The shard must run this study (the same file) for an export this store wrote.
  std::string spec, shard_spec;
  {
    Statement q = c_->prepare("SELECT spec FROM main.studies WHERE name = ?");
    q.bind(1, study);
    if (!q.step()) throw MergeConflict("no study named '" + study + "' in this store to merge into");
    spec = q.text(0);
  }
  {
    Statement q = c_->prepare("SELECT export_id, task, study FROM shard.shard_of");
    if (!q.step()) throw MergeConflict(shard_path + " is not a worker's shard (it has no export and task)");
    r.export_id = q.text(0), r.task = static_cast<int>(q.integer(1));
    if (q.text(2) != study)
      throw MergeConflict(shard_path + " runs study '" + q.text(2) + "', not '" + study + "'");
  }
  {
    Statement q = c_->prepare(
        "SELECT e.tasks FROM main.exports e JOIN main.studies s ON s.id = e.study_id WHERE e.id = ? AND s.name = ?");
    q.bind_all(r.export_id, study);
    if (!q.step())
      throw MergeConflict(shard_path + " comes from export " + r.export_id + ", which this store did not write for study '" +
                          study + "'");
    if (r.task < 0 || r.task >= q.integer(0))
      throw MergeConflict(shard_path + " says it is task " + std::to_string(r.task) + " of export " + r.export_id +
                          ", which has " + std::to_string(q.integer(0)) + " tasks");
  }
  {
    Statement q = c_->prepare("SELECT spec FROM shard.studies WHERE name = ?");
    q.bind(1, study);
    if (!q.step()) throw MergeConflict(shard_path + " holds no study named '" + study + "'");
    shard_spec = q.text(0);
  }
  if (shard_spec != spec)
    throw MergeConflict(shard_path + " holds study '" + study + "' from another study file than this store's");

  const std::vector<std::string> result_cols = columns_of(*c_, "main", "results");
  if (const std::vector<std::string> theirs = columns_of(*c_, "shard", "results"); theirs != result_cols)
    throw MergeConflict(shard_path + "'s results table has " + std::to_string(theirs.size()) + " columns, this store's " +
                        std::to_string(result_cols.size()) + ": it was made by another regolith version");
  std::vector<std::string> compared;
  for (const std::string& c : result_cols)
    if (std::find(run_facts.begin(), run_facts.end(), c) == run_facts.end()) compared.push_back(c);
  const std::vector<std::string> series_cols = columns_of(*c_, "main", "series");
  const std::vector<std::string> snap_cols = columns_of(*c_, "main", "snapshots");

  struct ShardJob {
    std::int64_t id;
    std::string identity, label, status, worker;
    std::int64_t attempts, resumes;
    double finished;
  };
  std::vector<ShardJob> jobs;
  {
    Statement q = c_->prepare(
        "SELECT j.id, j.identity, sj.label, j.status, coalesce(j.worker, ''), j.attempts, j.resumes, coalesce(j.finished, 0) "
        "FROM shard.jobs j JOIN shard.study_jobs sj ON sj.job_id = j.id JOIN shard.studies s ON s.id = sj.study_id "
        "WHERE s.name = ? ORDER BY j.identity");
    q.bind(1, study);
    while (q.step())
      jobs.push_back({q.integer(0), q.text(1), q.text(2), q.text(3), q.text(4), q.integer(5), q.integer(6), q.real(7)});
  }
  r.share = static_cast<int>(jobs.size());

  // Counts rows of a (main job, shard job) pair of a table that the other side lacks.
  const auto differing_rows = [&](const std::string& table, const std::vector<std::string>& cols, std::int64_t mj,
                                  std::int64_t sj) {
    const std::string c = joined(cols, "");
    Statement q = c_->prepare("SELECT (SELECT count(*) FROM (SELECT " + c + " FROM main." + table + " WHERE job_id = ?1 EXCEPT SELECT " +
                              c + " FROM shard." + table + " WHERE job_id = ?2)) + (SELECT count(*) FROM (SELECT " + c +
                              " FROM shard." + table + " WHERE job_id = ?2 EXCEPT SELECT " + c + " FROM main." + table +
                              " WHERE job_id = ?1))");
    q.bind(1, mj).bind(2, sj);
    q.step();
    return q.integer(0);
  };

  for (const ShardJob& j : jobs) {
    std::int64_t mj = 0;
    std::string mstatus;
    {
      Statement q = c_->prepare(
          "SELECT j.id, j.status FROM main.jobs j JOIN main.study_jobs sj ON sj.job_id = j.id JOIN main.studies s ON "
          "s.id = sj.study_id WHERE j.identity = ? AND s.name = ?");
      q.bind_all(j.identity, study);
      if (!q.step())
        throw MergeConflict("job " + j.identity + " (" + j.label + ") of " + shard_path + " is not a job of study '" + study +
                            "' in this store");
      mj = q.integer(0), mstatus = q.text(1);
    }
    if (j.status == "failed") {
      ++r.failed;
      continue;
    }
    if (j.status != "done") {
      ++r.unfinished;
      continue;
    }
    if (mstatus == "cancelled") {  // cancelled here after the export: left as the user put it
      ++r.cancelled;
      continue;
    }
    if (mstatus == "done") {
      // Already here: the same identity must carry the same results.
      for (const std::string& c : compared) {
        Statement q = c_->prepare("SELECT a." + c + " IS b." + c + " FROM main.results a, shard.results b WHERE a.job_id = ? AND b.job_id = ?");
        q.bind(1, mj).bind(2, j.id);
        if (!q.step())
          throw MergeConflict("job " + j.identity + " (" + j.label + ") is done in " + shard_path + " or here but has no results row");
        if (q.integer(0) != 1)
          throw MergeConflict("job " + j.identity + " (" + j.label + "): results column " + c + " differs between this store and " +
                              shard_path + "; nothing of the shard was merged");
      }
      for (const auto& [table, cols] : {std::pair{std::string("series"), series_cols}, std::pair{std::string("snapshots"), snap_cols}})
        if (differing_rows(table, cols, mj, j.id) != 0)
          throw MergeConflict("job " + j.identity + " (" + j.label + "): its " + table + " differ between this store and " +
                              shard_path + "; nothing of the shard was merged");
      ++r.identical;
      continue;
    }
    for (const char* t : {"results", "series", "snapshots", "checkpoints"}) {
      Statement d = c_->prepare("DELETE FROM main." + std::string(t) + " WHERE job_id = ?");
      d.bind(1, mj);
      d.run();
    }
    {
      Statement q = c_->prepare("INSERT INTO main.results (job_id, " + joined(result_cols, "") + ") SELECT ?, " +
                                joined(result_cols, "") + " FROM shard.results WHERE job_id = ?");
      q.bind(1, mj).bind(2, j.id);
      q.run();
      if (c_->changes() != 1)
        throw MergeConflict("job " + j.identity + " (" + j.label + ") is done in " + shard_path + " but has no results there");
    }
    for (const auto& [table, cols] : {std::pair{std::string("series"), series_cols}, std::pair{std::string("snapshots"), snap_cols}}) {
      Statement q = c_->prepare("INSERT INTO main." + table + " (job_id, " + joined(cols, "") + ") SELECT ?, " + joined(cols, "") +
                                " FROM shard." + table + " WHERE job_id = ?");
      q.bind(1, mj).bind(2, j.id);
      q.run();
    }
    {
      Statement q = c_->prepare(
          "UPDATE main.jobs SET status = 'done', worker = ?, claim_token = NULL, heartbeat = NULL, finished = ?, phase = 'done', "
          "progress = 1, error = NULL, attempts = ?, resumes = ? WHERE id = ?");
      q.bind(1, j.worker).bind(2, j.finished).bind(3, j.attempts).bind(4, j.resumes).bind(5, mj);
      q.run();
    }
    ++r.copied;
  }
  {
    const std::vector<std::string> bed_cols = columns_of(*c_, "main", "beds");
    Statement q = c_->prepare("INSERT OR IGNORE INTO main.beds (" + joined(bed_cols, "") + ") SELECT " + joined(bed_cols, "") +
                              " FROM shard.beds");
    q.run();
    r.beds = c_->changes();
  }
  {
    // A calibration's tests: each row is named by the hash of everything that shapes it, so a
    // key held here already is the same test.
    const std::vector<std::string> cols = columns_of(*c_, "main", "biaxial_tests");
    c_->prepare("INSERT OR IGNORE INTO main.biaxial_tests (" + joined(cols, "") + ") SELECT " + joined(cols, "") +
                " FROM shard.biaxial_tests")
        .run();
  }
  // The task's record: written when something came in or the task was never merged before.
  const int done = r.copied + r.identical;
  bool known = false;
  {
    Statement q = c_->prepare("SELECT done_jobs FROM main.shard_merges WHERE export_id = ? AND task = ?");
    q.bind_all(r.export_id, r.task);
    known = q.step() && q.integer(0) == done;
  }
  if (!known || r.copied > 0 || r.beds > 0) {
    Statement q = c_->prepare(
        "INSERT INTO main.shard_merges (export_id, task, shard, share_jobs, done_jobs, merged_jobs, merged) VALUES (?, ?, ?, ?, ?, ?, ?) "
        "ON CONFLICT (export_id, task) DO UPDATE SET shard = excluded.shard, share_jobs = excluded.share_jobs, "
        "done_jobs = excluded.done_jobs, merged_jobs = merged_jobs + excluded.merged_jobs, merged = excluded.merged");
    q.bind_all(r.export_id, r.task, shard_name, r.share, done, r.copied, utc_now());
    q.run();
    r.wrote = true;
  }
  tx.commit();
  return r;
}

}  // namespace db
