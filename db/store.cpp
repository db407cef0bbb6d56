#include "db/store.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <chrono>
#include <atomic>
#include <filesystem>
#include <random>
#include <map>
#include <mutex>

namespace db {
namespace {

struct Column {
  const char* name;
  const char* type;
  const char* doc;
  int since = 1;  // the schema version that added it to an older table
};

struct Table {
  const char* name;
  const char* doc;
  std::vector<Column> columns;
  const char* constraints;  // after the columns, or ""
  const char* options;      // after the closing parenthesis, or ""
  int since = 1;            // the schema version that added it
};

std::vector<Column> result_columns() {
  std::vector<Column> c{
      {"job_id", "INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE", "the job"},
      {"load_N", "REAL", "wheel load W g, N"},
      {"static_sinkage_m", "REAL", "rim sinkage at the end of the static phase, m"},
      {"static_lug_sinkage_m", "REAL", "lowest lug tip below the surface then, m"},
      {"static_vertical_N", "REAL", "mean vertical contact force then, N"},
      {"surface_y_m", "REAL", "undisturbed surface height under the wheel, m"},
  };
  static const char* stats[][2] = {{"drawbar_pull_N", "drawbar pull of the whole wheel, N"},
                                   {"torque_Nm", "drive torque, N m"},
                                   {"torque_paper_Nm", "torque by PAPER.md Eq. 10, N m"},
                                   {"vertical_N", "vertical contact force, N"},
                                   {"sinkage_m", "rim sinkage during the drive, m"},
                                   {"lug_sinkage_m", "lug-tip sinkage during the drive, m"}};
  static std::vector<std::string> names;  // stable storage for the generated names and docs
  if (names.empty())
    for (const auto& s : stats)
      for (const char* suffix : {"_mean", "_sd", "_se"}) {
        names.push_back(std::string(s[0]) + suffix);
        names.push_back(std::string(s[1]) + (suffix == std::string("_mean") ? ": mean over the window"
                                             : suffix == std::string("_sd")  ? ": standard deviation"
                                                                             : ": standard error (block averaging)"));
      }
  for (std::size_t k = 0; k < names.size(); k += 2) c.push_back({names[k].c_str(), "REAL", names[k + 1].c_str()});
  const std::vector<Column> rest{
      {"window_samples", "INTEGER", "steps averaged"},
      {"dp_over_w", "REAL", "drawbar pull / W g"},
      {"t_over_wr", "REAL", "torque / (W g r)"},
      {"actual_slip", "REAL", "slip measured over the window"},
      {"rim_speed_m_s", "REAL", "omega r, m/s"},
      {"forward_speed_m_s", "REAL", "(1 - i) omega r, m/s"},
      {"charge_ratio_max", "REAL", "largest electrostatic / gravitational force on a grain"},
      {"charge_ratio_mean", "REAL", "mean of that ratio"},
      {"drive_work_J", "REAL", "work of the prescribed wheel motion over the drive, whole wheel, J", 5},
      {"drive_dissipated_J", "REAL", "energy the dashpots and sliding dissipated over the drive, J", 5},
      {"drive_energy_balance", "REAL", "(change of mechanical energy + dissipated - work) / work over the drive", 5},
      {"inertial_number", "REAL", "gamma_dot d sqrt(rho / p) over the window (quasi-static below 1e-3)", 6},
      {"overlap_mean_ratio", "REAL", "mean contact overlap / smaller radius over the window (stiff enough below 0.01)", 6},
      {"overlap_max_ratio", "REAL", "largest contact overlap / smaller radius during the drive", 6},
      {"memory_bytes", "INTEGER", "the engine's arrays at the end of the job, bytes", 6},
      {"frozen_share", "REAL", "mean share of the grains frozen over the drive (freeze_radius; 0 when off)", 9},
      {"charge_ratio_estimate", "REAL", "largest electrostatic / gravitational force on a grain, estimated before the run", 6},
      {"electrostatics_skipped", "INTEGER", "1 when that estimate was below charge_skip_ratio and the job ran without charges", 6},
      {"gravity_m_s2", "REAL", "gravity of the soil during the test"},
      {"dt_s", "REAL", "time step, s"},
      {"elements", "INTEGER", "disks in the world, wheel included"},
      {"resettle_steps", "INTEGER", "steps settling the bed again at the test's gravity"},
      {"lower_steps", "INTEGER", "steps lowering the wheel"},
      {"sink_steps", "INTEGER", "steps of the static-sinkage phase"},
      {"drive_steps", "INTEGER", "steps of the drive"},
      {"bed_key", "TEXT", "the settled bed (beds.key)"},
      {"bed_seconds", "REAL", "wall time building the bed (0 when it came from the store)"},
      {"wall_seconds", "REAL", "wall time of the job over its attempts (a resumed one counted from its checkpoint), s"},
      {"element_steps_per_s", "REAL", "throughput of the last attempt"},
      {"engine_version", "TEXT", "regolith version and physics version"},
  };
  c.insert(c.end(), rest.begin(), rest.end());
  return c;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> result_column_docs() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Column& c : result_columns())
    if (std::string(c.name) != "job_id") out.emplace_back(c.name, c.doc);
  return out;
}

namespace {

std::vector<Column> biaxial_columns() {
  std::vector<Column> c{{"key", "TEXT PRIMARY KEY", "hash of the canonical test spec and the physics version"},
                        {"spec", "TEXT NOT NULL", "canonical test spec: sample, membranes, platens, rate"}};
  for (const char* const* n = kBiaxialNumbers; *n; n += 2) c.push_back({n[0], "REAL", n[1]});
  c.push_back({"series", "TEXT", "CSV: axial strain, deviator (Pa), volumetric strain, bottom platen stress (Pa), width, height (m)"});
  c.push_back({"created", "TEXT NOT NULL", "UTC time"});
  return c;
}

const std::vector<Table>& tables() {
  static const std::vector<Table> t{
      {"schema_version", "the store's schema version (forward migrations on open)", {{"version", "INTEGER NOT NULL", "schema version"}}, "", ""},
      {"studies",
       "one row per study file added",
       {{"id", "INTEGER PRIMARY KEY", "study id"},
        {"name", "TEXT NOT NULL UNIQUE", "[study] name"},
        {"description", "TEXT", "[study] description"},
        {"fidelity", "TEXT", "[study] fidelity preset"},
        {"spec", "TEXT NOT NULL", "the study file's text"},
        {"created", "TEXT NOT NULL", "UTC time it was added"}},
       "",
       ""},
      {"jobs",
       "one row per distinct job (same identity = same job, shared by studies)",
       {{"id", "INTEGER PRIMARY KEY", "job id"},
        {"identity", "TEXT NOT NULL UNIQUE", "XXH3-128 of the canonical parameters and the physics version"},
        {"params", "TEXT NOT NULL", "canonical JSON of every resolved parameter; json_extract(params, '$.slip')"},
        {"status", "TEXT NOT NULL DEFAULT 'pending' CHECK (status IN ('pending','running','done','failed','cancelled'))",
         "pending, running, done, failed or cancelled"},
        {"attempts", "INTEGER NOT NULL DEFAULT 0", "claims that did not end in a graceful stop"},
        {"resumes", "INTEGER NOT NULL DEFAULT 0", "times the job continued from a checkpoint"},
        {"worker", "TEXT", "host:pid running it (or that ran it, once done)"},
        {"claim_token", "TEXT", "the current claim; writes about a running job must present it"},
        {"heartbeat", "REAL", "unix time of the worker's last sign of life"},
        {"started", "REAL", "unix time of the last claim"},
        {"finished", "REAL", "unix time it finished"},
        {"phase", "TEXT", "bed, lower, sinkage, drive, done"},
        {"progress", "REAL NOT NULL DEFAULT 0", "fraction of the job, 0-1"},
        {"cost", "REAL NOT NULL", "relative cost estimate; the longest runs first"},
        {"error", "TEXT", "why the last attempt failed"}},
       "",
       ""},
      {"study_jobs",
       "which jobs each study holds, with the swept values",
       {{"study_id", "INTEGER NOT NULL REFERENCES studies(id) ON DELETE CASCADE", "study"},
        {"job_id", "INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE", "job"},
        {"label", "TEXT NOT NULL", "the swept values, 'slip=0.3 gravity=1.63'"}},
       ", PRIMARY KEY (study_id, job_id)",
       " WITHOUT ROWID"},
      {"results", "one row per finished job: every reported quantity", result_columns(), "", ""},
      {"series",
       "downsampled time series of the drive, whole-wheel forces",
       {{"job_id", "INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE", "job"},
        {"idx", "INTEGER NOT NULL", "sample number"},
        {"t_s", "REAL", "time since the drive started, s"},
        {"x_m", "REAL", "wheel centre, m"},
        {"drawbar_pull_N", "REAL", "N"},
        {"vertical_N", "REAL", "N"},
        {"torque_Nm", "REAL", "N m"},
        {"torque_paper_Nm", "REAL", "N m"},
        {"sinkage_m", "REAL", "m"},
        {"lug_sinkage_m", "REAL", "m"},
        {"slip", "REAL", "actual slip"}},
       ", PRIMARY KEY (job_id, idx)",
       " WITHOUT ROWID"},
      {"snapshots",
       "particle snapshots at set fractions of the drive",
       {{"job_id", "INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE", "job"},
        {"idx", "INTEGER NOT NULL", "snapshot number"},
        {"t_s", "REAL", "time since the drive started, s"},
        {"wheel_x_m", "REAL", "wheel centre"},
        {"wheel_y_m", "REAL", "wheel centre"},
        {"wheel_angle_rad", "REAL", "wheel angle"},
        {"elements", "INTEGER", "element count"},
        {"element_data", "BLOB", "float32 little-endian x, y, r, vx, vy per element"},
        {"contacts", "INTEGER", "contact count"},
        {"contact_data", "BLOB", "float32 little-endian x, y, fx, fy per contact (N/m)"},
        {"element_body", "BLOB", "int32 little-endian body of each element (the wheel is the last body)", 4},
        {"contact_pairs", "BLOB", "int32 little-endian a, b per contact: its elements; b < 0 a capsule of body -1 - b (wall, rim, lug)", 4}},
       ", PRIMARY KEY (job_id, idx)",
       ""},
      {"checkpoints",
       "the last checkpoint of an unfinished job",
       {{"job_id", "INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE", "job"},
        {"phase", "TEXT", "phase at the checkpoint"},
        {"progress", "REAL", "fraction done"},
        {"saved", "REAL", "unix time"},
        {"state", "BLOB NOT NULL", "engine state"},
        {"seconds", "REAL", "wall time the job has run up to it, all attempts, s", 6}},
       "",
       ""},
      {"beds",
       "settled beds by key, shared by every job whose bed spec is the same, and wheels sunk at rest in them (spec 'wheel at rest on bed ...'), shared by every slip of a setting",
       {{"key", "TEXT PRIMARY KEY", "hash of everything that shapes the bed"},
        {"spec", "TEXT NOT NULL", "canonical bed spec"},
        {"elements", "INTEGER", "disks"},
        {"seconds", "REAL", "wall time it took"},
        {"created", "TEXT NOT NULL", "UTC time"},
        {"state", "BLOB NOT NULL", "the settled world"}},
       "",
       ""},
      {"fits",
       "curve fits of a study's results, per group of swept values, quantity and model",
       {{"id", "INTEGER PRIMARY KEY", "fit id"},
        {"study_id", "INTEGER NOT NULL REFERENCES studies(id) ON DELETE CASCADE", "study"},
        {"group_key", "TEXT NOT NULL", "the swept values shared by the group, 'gravity=1.63 charge_scale=1'"},
        {"quantity", "TEXT NOT NULL", "drawbar_pull, dp_over_w, torque, t_over_wr or sinkage"},
        {"model", "TEXT NOT NULL", "poly<d>, saturating, bekker or wong-reece"},
        {"equation", "TEXT", "the model"},
        {"params", "TEXT NOT NULL", "JSON {name: [value, standard error, unit]}"},
        {"covariance", "TEXT", "JSON matrix in the order of params (null when not available)"},
        {"points", "INTEGER", "jobs fitted"},
        {"skipped", "TEXT", "jobs left out (failed or unfinished), JSON list of labels"},
        {"rmse", "REAL", "root mean square residual, in the quantity's unit"},
        {"r2", "REAL", "coefficient of determination"},
        {"aicc", "REAL", "corrected Akaike information criterion (chi^2 based)"},
        {"chi2", "REAL", "sum of squared residuals in standard errors"},
        {"loo_rmse", "REAL", "leave-one-job-out prediction error"},
        {"residuals", "TEXT", "JSON [slip, residual] per job"},
        {"converged", "INTEGER", "1 when Ceres reported convergence"},
        {"message", "TEXT", "Ceres's termination message"},
        {"engine_version", "TEXT", "regolith version"},
        {"created", "TEXT", "UTC time"}},
       ", UNIQUE (study_id, group_key, quantity, model)",
       "",
       2},
      {"surrogates",
       "one surrogate per study and quantity: a curve in slip per group, blended linearly across the swept values",
       {{"id", "INTEGER PRIMARY KEY", "surrogate id"},
        {"study_id", "INTEGER NOT NULL REFERENCES studies(id) ON DELETE CASCADE", "study"},
        {"quantity", "TEXT NOT NULL", "drawbar_pull, dp_over_w, torque, t_over_wr or sinkage"},
        {"axes", "TEXT NOT NULL", "the swept keys it interpolates across, comma separated"},
        {"loo_job_rmse", "REAL", "leave-one-job-out prediction error, in the quantity's unit"},
        {"loo_group_rmse", "REAL", "leave-one-group-out prediction error (interpolation across groups)"},
        {"engine_version", "TEXT", "regolith version"},
        {"created", "TEXT", "UTC time"}},
       ", UNIQUE (study_id, quantity)",
       "",
       3},
      {"surrogate_curves",
       "the curves of a surrogate, one per group",
       {{"surrogate_id", "INTEGER NOT NULL REFERENCES surrogates(id) ON DELETE CASCADE", "surrogate"},
        {"group_key", "TEXT NOT NULL", "the group"},
        {"at", "TEXT NOT NULL", "its values on the axes, comma separated"},
        {"model", "TEXT NOT NULL", "poly<d> or saturating"},
        {"params", "TEXT NOT NULL", "parameters, comma separated"},
        {"covariance", "TEXT", "row-major covariance, comma separated (empty when not available)"},
        {"slip_min", "REAL", "lowest slip of its jobs"},
        {"slip_max", "REAL", "highest slip of its jobs"},
        {"points", "INTEGER", "jobs fitted"}},
       "",
       "",
       3},
      {"biaxial_tests",
       "finished biaxial tests by key, reused by every calibration that asks for the same test",
       biaxial_columns(),
       "",
       "",
       7},
      {"exports",
       "studies exported for a cluster (regolith export slurm): one row per manifest written",
       {{"id", "TEXT PRIMARY KEY", "export id (in the manifest and in every shard it makes)"},
        {"study_id", "INTEGER NOT NULL REFERENCES studies(id) ON DELETE CASCADE", "study"},
        {"dir", "TEXT NOT NULL", "the folder it was written to"},
        {"tasks", "INTEGER NOT NULL", "array tasks (shares)"},
        {"jobs", "INTEGER NOT NULL", "pending jobs it holds"},
        {"created", "TEXT NOT NULL", "UTC time"}},
       "",
       "",
       8},
      {"shard_merges",
       "shards merged into this store (regolith merge), one row per export and task",
       {{"export_id", "TEXT NOT NULL REFERENCES exports(id) ON DELETE CASCADE", "export"},
        {"task", "INTEGER NOT NULL", "array task"},
        {"shard", "TEXT NOT NULL", "the shard file merged last"},
        {"share_jobs", "INTEGER NOT NULL", "jobs in the task's share"},
        {"done_jobs", "INTEGER NOT NULL", "of them finished in the shard at the last merge"},
        {"merged_jobs", "INTEGER NOT NULL", "results copied in, over all merges"},
        {"merged", "TEXT NOT NULL", "UTC time of the last merge that changed something"}},
       ", PRIMARY KEY (export_id, task)",
       "",
       8},
      {"shard_of",
       "in a shard store only: the export and task it runs",
       {{"export_id", "TEXT NOT NULL", "export"}, {"task", "INTEGER NOT NULL", "array task"},
        {"study", "TEXT NOT NULL", "study name"}},
       "",
       "",
       8},
  };
  return t;
}

[[noreturn]] void not_ours(const std::string& path, const std::string& why) {
  throw Error(path + " is not a regolith database (" + why + "); it was left untouched");
}

bool pid_dead(const std::string& worker) {
  static const std::string host = [] {
    char h[256] = {};
    gethostname(h, sizeof h - 1);
    return std::string(h);
  }();
  const auto colon = worker.rfind(':');
  if (colon == std::string::npos || worker.substr(0, colon) != host) return false;
  const long pid = std::strtol(worker.c_str() + colon + 1, nullptr, 10);
  if (pid <= 0) return false;
  return kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

}  // namespace

std::string this_worker() {
  char h[256] = {};
  gethostname(h, sizeof h - 1);
  return std::string(h) + ":" + std::to_string(getpid());
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string schema_reference() {
  std::string s = "Schema version " + std::to_string(kSchemaVersion) +
                  ". Times are unix seconds (datetime(x, 'unixepoch') shows them); forces are for the whole\n"
                  "wheel (the 2D slice times the wheel width). Parameters: json_extract(jobs.params, '$.key').\n"
                  "View results_by_job: studies x jobs x results with the swept label and the main parameters.\n";
  for (const Table& t : tables()) {
    s.append("\n").append(t.name).append(": ").append(t.doc).append("\n");
    for (const Column& c : t.columns) {
      char line[400];
      std::snprintf(line, sizeof line, "  %-22s %s\n", c.name, c.doc);
      s += line;
    }
  }
  return s;
}

namespace {
// Closing any descriptor of a file drops every POSIX lock this process holds on it, SQLite's
// included: other processes would then take the store for unused and check its WAL away
// under our feet. So the file's header is read only while this process has no connection
// to it open.
std::mutex g_open_mutex;
std::map<std::string, int> g_open;

std::string file_key(const std::string& path) {
  std::error_code ec;
  const auto p = std::filesystem::weakly_canonical(path, ec);
  return ec ? path : p.string();
}
}  // namespace

Store::Store(std::unique_ptr<Connection> c, std::string key) : c_(std::move(c)), key_(std::move(key)) {}
Store::Store(Store&& o) noexcept : c_(std::move(o.c_)), read_only_(o.read_only_), key_(std::move(o.key_)) { o.key_.clear(); }
Store::~Store() {
  c_.reset();
  if (key_.empty()) return;
  std::lock_guard lock(g_open_mutex);
  if (--g_open[key_] == 0) g_open.erase(key_);
}

Store Store::open(const std::string& path, bool create, bool for_reading) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  if (!exists && !create)
    throw Error("no database at " + path + " (regolith study add FILE creates one; --db names another)");
  if (exists && !create && fs::file_size(path, ec) == 0) not_ours(path, "an empty file");
  const std::string key = file_key(path);
  std::unique_lock lock(g_open_mutex);
  if (exists) {
    if (fs::is_directory(path, ec)) throw Error(path + " is a folder, not a database file");
    if (!g_open.count(key) && fs::file_size(path, ec) > 0 && !looks_like_sqlite(path)) not_ours(path, "not an SQLite file");
  }
  // Connections take URI filenames: a plain path that looks like one is made relative.
  const std::string name = path.rfind("file:", 0) == 0 ? "./" + path : path;
  auto c = std::make_unique<Connection>(name, exists ? Connection::Mode::read_write : Connection::Mode::create);
  ++g_open[key];
  lock.unlock();
  Store s(std::move(c), key);
  s.read_only_ = for_reading;
  s.c_->exec("PRAGMA foreign_keys = ON");
  // Read before anything is written: a damaged or foreign file stops here untouched.
  int user_tables = 0;
  bool has_version = false;
  try {
    Statement q = s.c_->prepare("SELECT name FROM sqlite_master WHERE type = 'table'");
    while (q.step()) {
      ++user_tables;
      if (q.text(0) == "schema_version") has_version = true;
    }
  } catch (const Error& e) {
    not_ours(path, e.what());
  }
  if (user_tables > 0 && !has_version) not_ours(path, "it holds other tables and no schema_version");
  if (!has_version && for_reading) not_ours(path, "no schema_version table");
  if (!has_version) s.c_->exec("PRAGMA journal_mode = WAL");
  s.migrate();
  return s;
}

int Store::version() {
  int version = 0;
  {
    Statement q = c_->prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'schema_version'");
    if (q.step()) {
      Statement v = c_->prepare("SELECT max(version) FROM schema_version");
      if (v.step()) version = static_cast<int>(v.integer(0));
    }
  }
  return version;
}

void Store::migrate() {
  // Read first: a store that is current is not written to (nor locked) by opening it.
  int version = this->version();
  if (version > kSchemaVersion)
    throw Error(c_->path() + " has schema version " + std::to_string(version) + ", newer than this regolith's " +
                std::to_string(kSchemaVersion) + ": use a newer regolith");
  if (version == kSchemaVersion) return;
  if (read_only_) throw Error(c_->path() + " has schema version " + std::to_string(version) + " and needs migrating: run any other regolith command on it first");
  Transaction tx(*c_);
  version = this->version();  // another process may have migrated it meanwhile
  if (version == kSchemaVersion) return;
  // Forward migrations: each version adds its tables, then its indexes and views.
  for (int v = version + 1; v <= kSchemaVersion; ++v) {
    for (const Table& t : tables()) {
      if (t.since < v) {  // an older table: the columns this version adds
        for (const Column& col : t.columns)
          if (col.since == v) c_->exec("ALTER TABLE " + std::string(t.name) + " ADD COLUMN " + col.name + " " + col.type);
        continue;
      }
      if (t.since != v) continue;
      std::string sql = "CREATE TABLE " + std::string(t.name) + " (";
      bool first = true;
      for (const Column& col : t.columns)  // the columns of later versions come with their ALTER TABLE
        if (col.since <= v) sql += (first ? "" : ", ") + std::string(col.name) + " " + col.type, first = false;
      sql += std::string(t.constraints) + ")" + t.options;
      c_->exec(sql);
    }
    if (v == 1)
      c_->exec(
          "CREATE INDEX jobs_status ON jobs(status, cost);"
          "CREATE INDEX study_jobs_job ON study_jobs(job_id);"
          "CREATE VIEW results_by_job AS SELECT s.name AS study, sj.label, j.id AS job_id, j.status, "
          "json_extract(j.params, '$.slip') AS slip, json_extract(j.params, '$.gravity') AS gravity, "
          "json_extract(j.params, '$.load_gravity') AS load_gravity, json_extract(j.params, '$.charge_scale') AS charge_scale, "
          "json_extract(j.params, '$.fidelity') AS fidelity, json_extract(j.params, '$.seed') AS seed, r.* "
          "FROM studies s JOIN study_jobs sj ON sj.study_id = s.id JOIN jobs j ON j.id = sj.job_id "
          "LEFT JOIN results r ON r.job_id = j.id");
  }
  c_->exec("DELETE FROM schema_version");
  c_->prepare("INSERT INTO schema_version(version) VALUES (?)").bind(1, kSchemaVersion).run();
  tx.commit();
}

AddReport Store::add_study(const std::string& name, const std::string& description, const std::string& fidelity,
                           const std::string& spec, const std::vector<NewJob>& jobs) {
  Transaction tx(*c_);
  AddReport r;
  {
    Statement q = c_->prepare("SELECT id, spec FROM studies WHERE name = ?");
    q.bind(1, name);
    if (q.step()) {
      r.study_id = q.integer(0);
      r.study_existed = true;
      r.spec_changed = q.text(1) != spec;
      if (r.spec_changed)
        c_->prepare("UPDATE studies SET spec = ?, description = ?, fidelity = ? WHERE id = ?")
            .bind_all(spec, description, fidelity, r.study_id)
            .run();
    }
  }
  if (!r.study_existed) {
    c_->prepare("INSERT INTO studies(name, description, fidelity, spec, created) VALUES (?, ?, ?, ?, ?)")
        .bind_all(name, description, fidelity, spec, utc_now())
        .run();
    r.study_id = c_->last_insert_id();
  }
  Statement find = c_->prepare("SELECT id FROM jobs WHERE identity = ?");
  Statement insert = c_->prepare("INSERT INTO jobs(identity, params, cost) VALUES (?, ?, ?)");
  Statement link = c_->prepare("INSERT OR IGNORE INTO study_jobs(study_id, job_id, label) VALUES (?, ?, ?)");
  for (const NewJob& j : jobs) {
    std::int64_t id = 0;
    find.bind(1, j.identity);
    if (find.step()) {
      id = find.integer(0);
      ++r.reused;
    } else {
      insert.bind_all(j.identity, j.params, j.cost);
      insert.run();
      insert.reset();
      id = c_->last_insert_id();
      ++r.added;
    }
    find.reset();
    link.bind_all(r.study_id, id, j.label);
    link.run();
    link.reset();
  }
  tx.commit();
  return r;
}

std::vector<StudyInfo> Store::studies() {
  std::vector<StudyInfo> out;
  Statement q = c_->prepare(
      "SELECT s.id, s.name, coalesce(s.description, ''), coalesce(s.fidelity, ''), s.spec, s.created, count(j.id), "
      "coalesce(sum(j.status = 'done'), 0), coalesce(sum(j.status = 'failed'), 0) FROM studies s "
      "LEFT JOIN study_jobs sj ON sj.study_id = s.id LEFT JOIN jobs j ON j.id = sj.job_id GROUP BY s.id ORDER BY s.id");
  while (q.step())
    out.push_back({q.integer(0), q.text(1), q.text(2), q.text(3), q.text(4), q.text(5), static_cast<int>(q.integer(6)),
                   static_cast<int>(q.integer(7)), static_cast<int>(q.integer(8))});
  return out;
}

std::optional<StudyInfo> Store::study(const std::string& name) {
  for (StudyInfo& s : studies())
    if (s.name == name) return s;
  return std::nullopt;
}

int Store::remove_study(const std::string& name) {
  Transaction tx(*c_);
  std::int64_t id = 0;
  {
    Statement q = c_->prepare("SELECT id FROM studies WHERE name = ?");
    q.bind(1, name);
    if (!q.step()) throw Error("no study named '" + name + "'");
    id = q.integer(0);
  }
  {
    Statement q = c_->prepare(
        "SELECT count(*) FROM study_jobs sj JOIN jobs j ON j.id = sj.job_id WHERE sj.study_id = ? AND j.status = 'running'");
    q.bind(1, id);
    q.step();
    if (q.integer(0) > 0)
      throw Error("study '" + name + "' has " + std::to_string(q.integer(0)) + " running jobs: stop the runner first");
  }
  c_->prepare("DELETE FROM studies WHERE id = ?").bind(1, id).run();
  c_->exec("DELETE FROM jobs WHERE id NOT IN (SELECT job_id FROM study_jobs)");
  const int removed = c_->changes();
  tx.commit();
  return removed;
}

std::optional<Claim> Store::claim(const std::string& worker, const std::string& study, double stale_after_s, int max_attempts,
                                  const std::vector<std::int64_t>& skip) {
  Transaction tx(*c_);
  const double now = now_seconds();
  {
    // Requeue (or, out of attempts, fail) jobs whose worker is gone.
    std::vector<std::pair<std::int64_t, int>> gone;
    Statement q = c_->prepare("SELECT id, worker, heartbeat, attempts FROM jobs WHERE status = 'running'");
    while (q.step())
      if (pid_dead(q.text(1)) || q.real(2) < now - stale_after_s) gone.emplace_back(q.integer(0), static_cast<int>(q.integer(3)));
    for (const auto& [id, attempts] : gone) {
      if (attempts >= max_attempts)
        c_->prepare("UPDATE jobs SET status = 'failed', worker = NULL, claim_token = NULL, error = ? WHERE id = ?")
            .bind_all("its worker stopped without a word on attempt " + std::to_string(attempts) + " of " +
                          std::to_string(max_attempts),
                      id)
            .run();
      else
        c_->prepare("UPDATE jobs SET status = 'pending', worker = NULL, claim_token = NULL, error = 'its worker stopped; requeued' "
                    "WHERE id = ?")
            .bind(1, id)
            .run();
    }
  }
  std::string sql =
      "SELECT j.id, j.identity, j.params, j.attempts, (SELECT label FROM study_jobs WHERE job_id = j.id LIMIT 1), "
      "EXISTS (SELECT 1 FROM checkpoints c WHERE c.job_id = j.id) FROM jobs j WHERE j.status = 'pending'";
  if (!study.empty()) sql += " AND j.id IN (SELECT job_id FROM study_jobs sj JOIN studies s ON s.id = sj.study_id WHERE s.name = ?)";
  for (std::int64_t id : skip) sql += " AND j.id <> " + std::to_string(id);
  sql += " ORDER BY j.cost DESC, j.id LIMIT 1";
  Statement q = c_->prepare(sql);
  if (!study.empty()) q.bind(1, study);
  if (!q.step()) {
    tx.commit();
    return std::nullopt;
  }
  static std::atomic<std::uint64_t> counter{0};
  static const std::uint64_t salt = std::random_device{}() * 0x9e3779b97f4a7c15ull ^ std::random_device{}();
  Claim c{q.integer(0), worker + "#" + std::to_string(salt ^ (++counter * 0xbf58476d1ce4e5b9ull)), q.text(1), q.text(2), q.text(4),
          static_cast<int>(q.integer(3)) + 1, q.integer(5) != 0};
  c_->prepare(
        "UPDATE jobs SET status = 'running', worker = ?, claim_token = ?, attempts = attempts + 1, heartbeat = ?, started = ? "
        "WHERE id = ?")
      .bind_all(worker, c.token, now, now, c.id)
      .run();
  tx.commit();
  return c;
}

void Store::heartbeat(const std::string& worker) {
  c_->prepare("UPDATE jobs SET heartbeat = ? WHERE worker = ? AND status = 'running'").bind_all(now_seconds(), worker).run();
}

namespace {
bool owned(Connection& c, std::int64_t job, const std::string& token) {
  Statement q = c.prepare("SELECT 1 FROM jobs WHERE id = ? AND claim_token = ? AND status = 'running'");
  q.bind_all(job, token);
  return q.step();
}

// Inside the caller's transaction.
void insert_biaxial_test(Connection& c, const BiaxialRow& row) {
  std::string cols = "key, spec, series, created", marks = "?, ?, ?, ?";
  for (const auto& [name, v] : row.numbers) {
    bool known = false;
    for (const char* const* n = kBiaxialNumbers; *n; n += 2) known = known || name == n[0];
    if (!known) throw Error("biaxial_tests has no column " + name);
    cols += ", " + name, marks += ", ?";
  }
  Statement ins = c.prepare("INSERT OR REPLACE INTO biaxial_tests(" + cols + ") VALUES (" + marks + ")");
  ins.bind_all(row.key, row.spec, row.series, utc_now());
  int i = 5;
  for (const auto& [name, v] : row.numbers) {
    if (std::isfinite(v)) ins.bind(i, v);
    ++i;
  }
  ins.run();
}

}  // namespace

bool Store::save_checkpoint(std::int64_t job, const std::string& token, const std::vector<std::uint8_t>& state,
                            const std::string& phase, double progress, double seconds) {
  Transaction tx(*c_);
  if (!owned(*c_, job, token)) return false;
  c_->prepare("INSERT OR REPLACE INTO checkpoints(job_id, phase, progress, saved, state, seconds) VALUES (?, ?, ?, ?, ?, ?)")
      .bind_all(job, phase, progress, now_seconds(), std::span<const std::uint8_t>(state), seconds)
      .run();
  c_->prepare("UPDATE jobs SET phase = ?, progress = ?, heartbeat = ? WHERE id = ?").bind_all(phase, progress, now_seconds(), job).run();
  tx.commit();
  return true;
}

std::optional<Store::Checkpoint> Store::checkpoint(std::int64_t job) {
  Statement q = c_->prepare("SELECT state, coalesce(seconds, 0) FROM checkpoints WHERE job_id = ?");
  q.bind(1, job);
  if (!q.step()) return std::nullopt;
  return Checkpoint{q.blob(0), q.real(1)};
}

void Store::note_resume(std::int64_t job) { c_->prepare("UPDATE jobs SET resumes = resumes + 1 WHERE id = ?").bind(1, job).run(); }

void Store::set_progress(std::int64_t job, const std::string& token, const std::string& phase, double progress) {
  c_->prepare("UPDATE jobs SET phase = ?, progress = ? WHERE id = ? AND claim_token = ?").bind_all(phase, progress, job, token).run();
}

bool Store::finish(std::int64_t job, const std::string& token, const ResultRow& result, const std::vector<SeriesRow>& series,
                   const std::vector<SnapshotRow>& snapshots, const BiaxialRow* biaxial) {
  Transaction tx(*c_);
  if (!owned(*c_, job, token)) return false;
  if (biaxial) insert_biaxial_test(*c_, *biaxial);
  for (const char* t : {"results", "series", "snapshots", "checkpoints"})
    c_->prepare(std::string("DELETE FROM ") + t + " WHERE job_id = ?").bind(1, job).run();
  std::string cols = "job_id", marks = "?";
  for (const auto& [n, v] : result.numbers) cols += ", " + n, marks += ", ?";
  for (const auto& [n, v] : result.texts) cols += ", " + n, marks += ", ?";
  Statement ins = c_->prepare("INSERT INTO results(" + cols + ") VALUES (" + marks + ")");
  int i = 1;
  ins.bind(i++, job);
  for (const auto& [n, v] : result.numbers) ins.bind(i++, v);
  for (const auto& [n, v] : result.texts) ins.bind(i++, v);
  ins.run();
  Statement s = c_->prepare(
      "INSERT INTO series(job_id, idx, t_s, x_m, drawbar_pull_N, vertical_N, torque_Nm, torque_paper_Nm, sinkage_m, lug_sinkage_m, "
      "slip) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t k = 0; k < series.size(); ++k) {
    const SeriesRow& r = series[k];
    s.bind_all(job, static_cast<std::int64_t>(k), r.t, r.x, r.drawbar_pull, r.vertical, r.torque, r.torque_paper, r.sinkage,
               r.lug_sinkage, r.slip);
    s.run();
    s.reset();
  }
  Statement sn = c_->prepare(
      "INSERT INTO snapshots(job_id, idx, t_s, wheel_x_m, wheel_y_m, wheel_angle_rad, elements, element_data, contacts, "
      "contact_data, element_body, contact_pairs) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t k = 0; k < snapshots.size(); ++k) {
    const SnapshotRow& r = snapshots[k];
    sn.bind_all(job, static_cast<std::int64_t>(k), r.t, r.wheel_x, r.wheel_y, r.wheel_angle, r.elements,
                std::span<const std::uint8_t>(r.element_data), r.contacts, std::span<const std::uint8_t>(r.contact_data),
                std::span<const std::uint8_t>(r.element_body), std::span<const std::uint8_t>(r.contact_pairs));
    sn.run();
    sn.reset();
  }
  c_->prepare("UPDATE jobs SET status = 'done', claim_token = NULL, finished = ?, phase = 'done', progress = 1, error = NULL WHERE id = ?")
      .bind_all(now_seconds(), job)
      .run();
  tx.commit();
  return true;
}

void Store::fail(std::int64_t job, const std::string& token, const std::string& error, int max_attempts) {
  Transaction tx(*c_);
  if (!owned(*c_, job, token)) return;
  c_->prepare(
        "UPDATE jobs SET status = CASE WHEN attempts >= ? THEN 'failed' ELSE 'pending' END, worker = NULL, claim_token = NULL, "
        "error = ? WHERE id = ?")
      .bind_all(max_attempts, error, job)
      .run();
  // A failed attempt starts again from the beginning.
  c_->prepare("DELETE FROM checkpoints WHERE job_id = ?").bind(1, job).run();
  tx.commit();
}

void Store::release(std::int64_t job, const std::string& token) {
  Transaction tx(*c_);
  if (!owned(*c_, job, token)) return;
  c_->prepare("UPDATE jobs SET status = 'pending', worker = NULL, claim_token = NULL, attempts = attempts - 1 WHERE id = ?").bind(1, job).run();
  tx.commit();
}

std::optional<std::vector<std::uint8_t>> Store::bed(const std::string& key) {
  Statement q = c_->prepare("SELECT state FROM beds WHERE key = ?");
  q.bind(1, key);
  if (!q.step()) return std::nullopt;
  return q.blob(0);
}

void Store::put_bed(const std::string& key, const std::string& spec, const std::vector<std::uint8_t>& state, std::int64_t elements,
                    double seconds) {
  // Replaces a row that could not be read back.
  c_->prepare("INSERT OR REPLACE INTO beds(key, spec, elements, seconds, created, state) VALUES (?, ?, ?, ?, ?, ?)")
      .bind_all(key, spec, elements, seconds, utc_now(), std::span<const std::uint8_t>(state))
      .run();
}

namespace {
std::string study_filter(const std::string& study, const char* job_column) {
  if (study.empty()) return "";
  return std::string(" AND ") + job_column +
         " IN (SELECT job_id FROM study_jobs sj JOIN studies s ON s.id = sj.study_id WHERE s.name = ?)";
}
}  // namespace

std::vector<StatusCount> Store::counts(const std::string& study) {
  Statement q = c_->prepare("SELECT status, count(*) FROM jobs j WHERE 1" + study_filter(study, "j.id") + " GROUP BY status");
  if (!study.empty()) q.bind(1, study);
  std::vector<StatusCount> out;
  while (q.step()) out.push_back({q.text(0), static_cast<int>(q.integer(1))});
  return out;
}

std::vector<JobInfo> Store::jobs(const std::string& study, const std::string& status) {
  std::string sql =
      "SELECT j.id, j.identity, coalesce(sj.label, ''), j.status, coalesce(j.worker, ''), coalesce(j.phase, ''), "
      "coalesce(j.error, ''), s.name, j.attempts, j.resumes, j.progress, coalesce(j.heartbeat, 0), j.cost FROM jobs j "
      "JOIN study_jobs sj ON sj.job_id = j.id JOIN studies s ON s.id = sj.study_id WHERE 1";
  if (!status.empty()) sql += " AND j.status = ?";
  if (!study.empty()) sql += " AND s.name = ?";
  sql += " ORDER BY s.id, j.id";
  Statement q = c_->prepare(sql);
  int i = 1;
  if (!status.empty()) q.bind(i++, status);
  if (!study.empty()) q.bind(i++, study);
  std::vector<JobInfo> out;
  while (q.step())
    out.push_back({q.integer(0), q.text(1), q.text(2), q.text(3), q.text(4), q.text(5), q.text(6), q.text(7),
                   static_cast<int>(q.integer(8)), static_cast<int>(q.integer(9)), q.real(10), q.real(11), q.real(12)});
  return out;
}

namespace {
// Jobs matching an id ("17"), an identity prefix of 4 or more hex digits ("3fa2"), or "all"
// within the study. Throws Error for anything else.
std::vector<std::int64_t> match_jobs(Connection& c, const std::string& job, const std::string& study, const char* statuses) {
  std::string sql = "SELECT id FROM jobs j WHERE status IN (" + std::string(statuses) + ")";
  const bool all = job == "all";
  const bool numeric = !job.empty() && job.size() < 10 && job.find_first_not_of("0123456789") == std::string::npos;
  const bool prefix = job.size() >= 4 && job.size() <= 32 && job.find_first_not_of("0123456789abcdef") == std::string::npos;
  if (!all && !numeric && !prefix)
    throw Error("'" + job + "' is neither a job id, nor 4-32 hex digits of an identity, nor 'all'");
  if (numeric) sql += " AND id = ?";
  else if (!all) sql += " AND substr(identity, 1, ?) = ?";
  sql += study_filter(study, "j.id");
  Statement q = c.prepare(sql);
  int i = 1;
  if (numeric) q.bind(i++, static_cast<std::int64_t>(std::stoll(job)));
  else if (!all) q.bind(i++, static_cast<std::int64_t>(job.size())), q.bind(i++, job);
  if (!study.empty()) q.bind(i++, study);
  std::vector<std::int64_t> ids;
  while (q.step()) ids.push_back(q.integer(0));
  return ids;
}
}  // namespace

int Store::retry(const std::string& job, const std::string& study) {
  Transaction tx(*c_);
  const auto ids = match_jobs(*c_, job, study, "'failed', 'cancelled'");
  for (std::int64_t id : ids)
    c_->prepare("UPDATE jobs SET status = 'pending', attempts = 0, error = NULL WHERE id = ?").bind(1, id).run();
  tx.commit();
  return static_cast<int>(ids.size());
}

int Store::cancel(const std::string& job, const std::string& study) {
  Transaction tx(*c_);
  const auto ids = match_jobs(*c_, job, study, "'pending', 'running'");
  for (std::int64_t id : ids) c_->prepare("UPDATE jobs SET status = 'cancelled' WHERE id = ?").bind(1, id).run();
  tx.commit();
  return static_cast<int>(ids.size());
}

std::vector<StudyResult> Store::study_results(const std::string& study) {
  if (!this->study(study)) throw Error("no study named '" + study + "' (regolith study list shows them)");
  Statement q = c_->prepare(
      "SELECT j.id, sj.label, j.params, j.status, coalesce(j.error, ''), j.identity, r.* FROM studies s JOIN study_jobs sj ON sj.study_id = s.id "
      "JOIN jobs j ON j.id = sj.job_id LEFT JOIN results r ON r.job_id = j.id WHERE s.name = ? ORDER BY j.id");
  q.bind(1, study);
  std::vector<StudyResult> out;
  while (q.step()) {
    StudyResult r{q.integer(0), q.text(1), q.text(2), q.text(3), q.text(4), {}, q.text(5)};
    for (int i = 6; i < q.columns(); ++i)
      if (q.type(i) == SQLITE_FLOAT || q.type(i) == SQLITE_INTEGER) r.numbers[q.column_name(i)] = q.real(i);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<FitParameter> Store::fit_parameters(const std::string& study) {
  Statement q = c_->prepare(
      "SELECT f.group_key, f.quantity, f.model, p.key, json_extract(p.value, '$[0]'), json_extract(p.value, '$[1]'), "
      "json_extract(p.value, '$[2]') FROM studies s JOIN fits f ON f.study_id = s.id, json_each(f.params) p WHERE s.name = ? "
      "ORDER BY f.group_key, f.quantity, f.model, p.id");
  q.bind(1, study);
  std::vector<FitParameter> out;
  while (q.step()) {
    FitParameter f{q.text(0), q.text(1), q.text(2), q.text(3), q.text(6), q.real(4), q.real(5)};
    if (q.type(5) == SQLITE_NULL) f.se = std::nan("");
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<SeriesRow> Store::series(std::int64_t job) {
  Statement q = c_->prepare(
      "SELECT t_s, x_m, drawbar_pull_N, vertical_N, torque_Nm, torque_paper_Nm, sinkage_m, lug_sinkage_m, slip FROM series "
      "WHERE job_id = ? ORDER BY idx");
  q.bind(1, job);
  std::vector<SeriesRow> out;
  while (q.step()) out.push_back({q.real(0), q.real(1), q.real(2), q.real(3), q.real(4), q.real(5), q.real(6), q.real(7), q.real(8)});
  return out;
}

std::vector<SnapshotRow> Store::snapshots(std::int64_t job) {
  Statement q = c_->prepare(
      "SELECT t_s, wheel_x_m, wheel_y_m, wheel_angle_rad, elements, contacts, element_data, contact_data, element_body, contact_pairs "
      "FROM snapshots WHERE job_id = ? ORDER BY idx");
  q.bind(1, job);
  std::vector<SnapshotRow> out;
  while (q.step()) {
    SnapshotRow r;
    r.t = q.real(0), r.wheel_x = q.real(1), r.wheel_y = q.real(2), r.wheel_angle = q.real(3);
    r.elements = q.integer(4), r.contacts = q.integer(5);
    r.element_data = q.blob(6), r.contact_data = q.blob(7), r.element_body = q.blob(8), r.contact_pairs = q.blob(9);
    out.push_back(std::move(r));
  }
  return out;
}

void Store::put_fits(const std::string& study, const std::vector<FitRow>& rows) {
  Transaction tx(*c_);
  const auto s = this->study(study);
  if (!s) throw Error("no study named '" + study + "'");
  Statement ins = c_->prepare(
      "INSERT OR REPLACE INTO fits(study_id, group_key, quantity, model, equation, params, covariance, points, skipped, rmse, r2, "
      "aicc, chi2, loo_rmse, residuals, converged, message, engine_version, created) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  // A refit may choose another polynomial degree: the group's older polynomial goes.
  Statement drop = c_->prepare("DELETE FROM fits WHERE study_id = ? AND group_key = ? AND quantity = ? AND model LIKE 'poly%'");
  for (const FitRow& f : rows) {
    if (f.model.rfind("poly", 0) == 0) {
      drop.bind_all(s->id, f.group_key, f.quantity);
      drop.run();
      drop.reset();
    }
  }
  for (const FitRow& f : rows) {
    ins.bind_all(s->id, f.group_key, f.quantity, f.model, f.equation, f.params, f.covariance, f.points, f.skipped, f.rmse, f.r2, f.aicc,
                 f.chi2, f.loo_rmse, f.residuals, f.converged ? 1 : 0, f.message, "regolith 0.1.0", utc_now());
    ins.run();
    ins.reset();
  }
  tx.commit();
}

std::vector<FitRow> Store::fits(const std::string& study) {
  Statement q = c_->prepare(
      "SELECT f.group_key, f.quantity, f.model, coalesce(f.equation, ''), f.params, coalesce(f.covariance, 'null'), "
      "coalesce(f.skipped, '[]'), coalesce(f.residuals, '[]'), f.points, f.rmse, f.r2, f.aicc, f.chi2, f.loo_rmse, f.converged, "
      "coalesce(f.message, '') FROM fits f JOIN studies s ON s.id = f.study_id WHERE s.name = ? ORDER BY f.id");
  q.bind(1, study);
  std::vector<FitRow> out;
  while (q.step())
    out.push_back({q.text(0), q.text(1), q.text(2), q.text(3), q.text(4), q.text(5), q.text(6), q.text(7),
                   static_cast<int>(q.integer(8)), q.real(9), q.real(10), q.is_null(11) ? std::nan("") : q.real(11), q.real(12),
                   q.is_null(13) ? std::nan("") : q.real(13), q.integer(14) != 0,
                   q.text(15)});
  return out;
}

void Store::put_surrogates(const std::string& study, const std::vector<SurrogateRow>& rows) {
  Transaction tx(*c_);
  const auto s = this->study(study);
  if (!s) throw Error("no study named '" + study + "'");
  for (const SurrogateRow& r : rows) {
    c_->prepare("DELETE FROM surrogates WHERE study_id = ? AND quantity = ?").bind_all(s->id, r.quantity).run();
    c_->prepare("INSERT INTO surrogates(study_id, quantity, axes, loo_job_rmse, loo_group_rmse, engine_version, created) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)")
        .bind_all(s->id, r.quantity, r.axes, r.loo_job_rmse, r.loo_group_rmse, "regolith 0.1.0", utc_now())
        .run();
    const std::int64_t id = c_->last_insert_id();
    Statement ins = c_->prepare(
        "INSERT INTO surrogate_curves(surrogate_id, group_key, at, model, params, covariance, slip_min, slip_max, points) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    for (const SurrogateCurveRow& c : r.curves) {
      ins.bind_all(id, c.group_key, c.at, c.model, c.params, c.covariance, c.slip_min, c.slip_max, c.points);
      ins.run();
      ins.reset();
    }
  }
  tx.commit();
}

std::vector<SurrogateRow> Store::surrogates(const std::string& study) {
  std::vector<SurrogateRow> out;
  std::vector<std::int64_t> ids;
  {
    Statement q = c_->prepare(
        "SELECT g.id, g.quantity, g.axes, g.loo_job_rmse, g.loo_group_rmse FROM surrogates g JOIN studies s ON s.id = g.study_id "
        "WHERE s.name = ? ORDER BY g.id");
    q.bind(1, study);
    while (q.step()) {
      ids.push_back(q.integer(0));
      out.push_back({q.text(1), q.text(2), q.is_null(3) ? std::nan("") : q.real(3), q.is_null(4) ? std::nan("") : q.real(4), {}});
    }
  }
  for (std::size_t k = 0; k < ids.size(); ++k) {
    Statement q = c_->prepare(
        "SELECT group_key, at, model, params, coalesce(covariance, ''), slip_min, slip_max, points FROM surrogate_curves "
        "WHERE surrogate_id = ? ORDER BY rowid");
    q.bind(1, ids[k]);
    while (q.step())
      out[k].curves.push_back({q.text(0), q.text(1), q.text(2), q.text(3), q.text(4), q.real(5), q.real(6), static_cast<int>(q.integer(7))});
  }
  return out;
}

double Store::pending_cost(const std::string& study) {
  Statement q = c_->prepare("SELECT coalesce(sum(cost), 0) FROM jobs j WHERE status IN ('pending', 'running')" + study_filter(study, "j.id"));
  if (!study.empty()) q.bind(1, study);
  q.step();
  return q.real(0);
}

std::optional<BiaxialRow> Store::biaxial_test(const std::string& key) {
  std::string cols = "spec, coalesce(series, '')";
  for (const char* const* n = kBiaxialNumbers; *n; n += 2) cols += std::string(", ") + n[0];
  Statement q = c_->prepare("SELECT " + cols + " FROM biaxial_tests WHERE key = ?");
  q.bind(1, key);
  if (!q.step()) return std::nullopt;
  BiaxialRow r;
  r.key = key;
  r.spec = q.text(0);
  r.series = q.text(1);
  int i = 2;
  for (const char* const* n = kBiaxialNumbers; *n; n += 2, ++i) r.numbers.push_back({n[0], q.is_null(i) ? NAN : q.real(i)});
  return r;
}

void Store::put_biaxial_test(const BiaxialRow& row) {
  Transaction tx(*c_);
  insert_biaxial_test(*c_, row);
  tx.commit();
}

}  // namespace db
