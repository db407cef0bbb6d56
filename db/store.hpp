// The results store: one SQLite file (WAL mode, foreign keys on, versioned schema with
// forward migrations) holding studies, jobs, results, series, snapshots, checkpoints and
// settled beds, and the job claim protocol that lets any number of runner processes share
// the file. Parameters are canonical JSON text and results are named numbers: nothing here
// knows the engine.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "db/sqlite.hpp"

namespace db {

// 2: fits, 3: surrogates, 4: snapshot bodies and contact pairs, 5: energy budget, 6: knob checks and memory,
// 7: biaxial tests, 8: cluster exports and shard merges, 9: the far-field frozen share
inline constexpr int kSchemaVersion = 9;

// The documented schema: every table and column with its meaning (`regolith query --schema`).
std::string schema_reference();
// The results table's columns (less job_id) in schema order, with their documentation.
std::vector<std::pair<std::string, std::string>> result_column_docs();

struct NewJob {
  std::string identity, params, label;
  double cost = 0;
};

struct AddReport {
  std::int64_t study_id = 0;
  int added = 0, reused = 0;  // new jobs, and jobs that already existed (this or another study)
  bool study_existed = false;
  bool spec_changed = false;  // the name existed with another file: the new file is kept
};

struct Claim {
  std::int64_t id = 0;
  std::string token;  // this claim alone: every later write about the job must present it
  std::string identity, params, label;
  int attempts = 0;  // including this one
  bool has_checkpoint = false;
};

struct SeriesRow {
  double t, x, drawbar_pull, vertical, torque, torque_paper, sinkage, lug_sinkage, slip;
};

struct SnapshotRow {
  double t = 0, wheel_x = 0, wheel_y = 0, wheel_angle = 0;
  std::int64_t elements = 0, contacts = 0;
  std::vector<std::uint8_t> element_data;  // float32 x, y, r, vx, vy per element
  std::vector<std::uint8_t> contact_data;  // float32 x, y, fx, fy per contact
  std::vector<std::uint8_t> element_body;  // int32 per element (empty in stores older than schema 4)
  std::vector<std::uint8_t> contact_pairs; // int32 a, b per contact (b < 0: a capsule of body -1 - b)
};

struct ResultRow {
  std::vector<std::pair<std::string, double>> numbers;       // results columns
  std::vector<std::pair<std::string, std::string>> texts;
};

// The numeric columns of biaxial_tests, as {name, doc} pairs, ending with nullptr.
inline constexpr const char* kBiaxialNumbers[] = {
    "sigma3_Pa", "confining pressure, Pa",
    "peak_deviator_Pa", "peak of sigma1 - sigma3 (running mean over 1 % of axial strain), Pa",
    "strain_at_peak", "axial strain at the peak",
    "e50_Pa", "secant modulus to half the peak, Pa",
    "friction_angle_deg", "mobilised friction angle at the peak with c = 0, degrees",
    "dilatancy_angle_deg", "dilatancy angle around the peak, degrees",
    "strain_rate_per_s", "axial strain rate of the shearing, 1/s",
    "inertial_number", "strain rate x d50 x sqrt(rho / sigma3)",
    "void_ratio", "consolidated pore area over grain area",
    "platen_mismatch", "|load cell - bottom platen| / load cell over the last tenth",
    "elements", "grain disks",
    "seconds", "wall time of the test, s",
    nullptr};

// One finished biaxial test.
struct BiaxialRow {
  std::string key, spec;
  std::vector<std::pair<std::string, double>> numbers;  // columns of kBiaxialNumbers (NaN stored as NULL)
  std::string series;                                   // CSV
};

struct StatusCount {
  std::string status;
  int jobs = 0;
};

struct JobInfo {
  std::int64_t id = 0;
  std::string identity, label, status, worker, phase, error, study;
  int attempts = 0, resumes = 0;
  double progress = 0, heartbeat = 0, cost = 0;
};

// A study's job with its results (numbers empty unless the job is done).
struct StudyResult {
  std::int64_t job = 0;
  std::string label, params, status, error;
  std::map<std::string, double> numbers;  // every REAL or INTEGER results column
  std::string identity;                   // the job's identity (32 hex digits)
};

struct FitRow {
  std::string group_key, quantity, model, equation;
  std::string params, covariance, skipped, residuals;  // JSON
  int points = 0;
  double rmse = 0, r2 = 0, aicc = 0, chi2 = 0, loo_rmse = 0;
  bool converged = false;
  std::string message;
};

// A surrogate of one quantity: its axes, cross-validated errors and one curve per group.
// Lists of numbers are comma-separated text with 17 significant digits.
struct SurrogateCurveRow {
  std::string group_key, at, model, params, covariance;
  double slip_min = 0, slip_max = 1;
  int points = 0;
};
struct SurrogateRow {
  std::string quantity, axes;
  double loo_job_rmse = 0, loo_group_rmse = 0;
  std::vector<SurrogateCurveRow> curves;
};

// One parameter of a stored fit.
struct FitParameter {
  std::string group_key, quantity, model, name, unit;
  double value = 0, se = 0;
};

struct StudyInfo {
  std::int64_t id = 0;
  std::string name, description, fidelity, spec, created;
  int jobs = 0, done = 0, failed = 0;
};

// A study exported for a cluster, with what has been merged back of each task.
struct ExportInfo {
  std::string id, study, dir, created;
  int tasks = 0, jobs = 0;
  struct Merge {
    int task = 0, share_jobs = 0, done_jobs = 0, merged_jobs = 0;
    std::string shard, merged;
  };
  std::vector<Merge> merges;  // task order; tasks never merged are absent
};

// What a shard store runs: its export and task.
struct ShardOf {
  std::string export_id, study;
  int task = -1;
};

struct MergeReport {
  std::string export_id;
  int task = -1;
  int share = 0;       // jobs of the study in the shard
  int copied = 0;      // finished jobs whose results came in
  int identical = 0;   // finished jobs this store already held with the same results
  int unfinished = 0;  // jobs the shard has not finished (pending or running there)
  int failed = 0;      // jobs that failed in the shard (job retry there, then submit the task again)
  int cancelled = 0;   // jobs cancelled in this store since the export: left cancelled
  int beds = 0;        // settled beds copied
  bool wrote = false;  // false: the merge changed nothing
};

// A merge refused: one job identity carries different results here and in a shard, or the
// shard belongs to another study, export or engine.
struct MergeConflict : Error {
  using Error::Error;
};

class Store {
 public:
  // Opens a store; with create, makes the file when it is absent. Refuses, without touching
  // it, a file that is not SQLite or an SQLite file that is not a regolith store.
  // for_reading: the store is only read (never migrated or created).
  static Store open(const std::string& path, bool create, bool for_reading = false);
  Store(Store&&) noexcept;
  ~Store();

  Connection& connection() { return *c_; }

  // Adds the study (or, when the name exists with the same spec, reuses it) and its jobs.
  AddReport add_study(const std::string& name, const std::string& description, const std::string& fidelity,
                      const std::string& spec, const std::vector<NewJob>& jobs);
  std::vector<StudyInfo> studies();
  std::optional<StudyInfo> study(const std::string& name);
  // Removes the study; jobs no other study holds go with their results. Refuses while any of
  // its jobs runs.
  int remove_study(const std::string& name);

  // One atomic transaction: requeues running jobs whose worker died on this host or stopped
  // heartbeating for stale_after_s, then takes the pending job with the largest cost that is
  // not in skip.
  std::optional<Claim> claim(const std::string& worker, const std::string& study, double stale_after_s, int max_attempts,
                             const std::vector<std::int64_t>& skip = {});
  void heartbeat(const std::string& worker);
  // False when the claim is no longer current (the job was cancelled, or requeued after a
  // missed heartbeat and perhaps claimed again, even by another slot of this process).
  // seconds: the wall time the job has run up to this checkpoint, over all its attempts.
  bool save_checkpoint(std::int64_t job, const std::string& token, const std::vector<std::uint8_t>& state,
                       const std::string& phase, double progress, double seconds);
  struct Checkpoint {
    std::vector<std::uint8_t> state;
    double seconds = 0;  // wall time run up to it (0 from stores that did not keep it)
  };
  std::optional<Checkpoint> checkpoint(std::int64_t job);
  void note_resume(std::int64_t job);
  void set_progress(std::int64_t job, const std::string& token, const std::string& phase, double progress);
  // Results, series and snapshots (and, for a biaxial test, its biaxial_tests row) in one
  // transaction; the checkpoint goes. False when the job is no longer this worker's
  // (nothing is written then).
  bool finish(std::int64_t job, const std::string& token, const ResultRow& result, const std::vector<SeriesRow>& series,
              const std::vector<SnapshotRow>& snapshots, const BiaxialRow* biaxial = nullptr);
  // A failed attempt: back to pending while attempts < max_attempts, else failed. The reason is kept.
  void fail(std::int64_t job, const std::string& token, const std::string& error, int max_attempts);
  // Back to pending without counting the attempt (a graceful stop); the checkpoint stays.
  void release(std::int64_t job, const std::string& token);

  // Settled beds by key.
  std::optional<std::vector<std::uint8_t>> bed(const std::string& key);
  std::optional<BiaxialRow> biaxial_test(const std::string& key);
  void put_biaxial_test(const BiaxialRow& row);
  void put_bed(const std::string& key, const std::string& spec, const std::vector<std::uint8_t>& state, std::int64_t elements,
               double seconds);

  std::vector<StudyResult> study_results(const std::string& study);
  // A finished job's stored time series and snapshots (each in time order).
  std::vector<SeriesRow> series(std::int64_t job);
  std::vector<SnapshotRow> snapshots(std::int64_t job);
  // Replaces the study's fits of the same group, quantity and model, in one transaction.
  void put_fits(const std::string& study, const std::vector<FitRow>& rows);
  std::vector<FitRow> fits(const std::string& study);
  // The fits' parameters, one row each, in the order of fits(study).
  std::vector<FitParameter> fit_parameters(const std::string& study);
  // Replaces the study's surrogate of each quantity given, in one transaction.
  void put_surrogates(const std::string& study, const std::vector<SurrogateRow>& rows);
  std::vector<SurrogateRow> surrogates(const std::string& study);

  std::vector<StatusCount> counts(const std::string& study);
  std::vector<JobInfo> jobs(const std::string& study, const std::string& status);
  // job retry / cancel by id, identity prefix (4+ hex digits) or "all"; returns the jobs changed.
  int retry(const std::string& job, const std::string& study);
  int cancel(const std::string& job, const std::string& study);
  double pending_cost(const std::string& study);

  // Cluster runs. The study's pending jobs in identity order.
  std::vector<NewJob> pending_jobs(const std::string& study);
  void record_export(const std::string& id, const std::string& study, const std::string& dir, int tasks, int jobs);
  std::vector<ExportInfo> exports(const std::string& study);
  // In a shard store: which export and task it runs (set once by the worker that makes it).
  void set_shard_of(const ShardOf& s);
  std::optional<ShardOf> shard_of();
  // Jobs left running by a process that died (a shard has one worker at a time): back to
  // pending, their checkpoints kept. Returns how many.
  int requeue_running();
  // Copies the finished jobs of the study from the shard file into this store in one
  // transaction, with their series, snapshots and beds. A job this store already finished
  // must carry the same results (every column except run_facts, and the same series and
  // snapshots), else MergeConflict names it and nothing of this shard is written. Merging a
  // shard again changes nothing.
  MergeReport merge_shard(const std::string& shard_path, const std::string& study,
                          const std::vector<std::string>& run_facts);

 private:
  Store(std::unique_ptr<Connection> c, std::string key);
  int version();
  void migrate();
  std::unique_ptr<Connection> c_;
  bool read_only_ = false;
  std::string key_;  // the file, while this store counts among its open connections
};

// "host:pid" of this process.
std::string this_worker();
double now_seconds();
std::string utc_now();  // "2026-12-15T13:22:03Z"

}  // namespace db
