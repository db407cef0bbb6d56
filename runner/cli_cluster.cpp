// `regolith export slurm`, `regolith worker`, `regolith merge`: a study on a SLURM cluster
// without a database server and without one SQLite file shared over a network file system.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <xxhash.h>

#include "db/store.hpp"
#include "dem/world.hpp"
#include "runner/cli.hpp"
#include "runner/cluster.hpp"
#include "runner/commands.hpp"
#include "runner/files.hpp"
#include "runner/study.hpp"

namespace runner {
namespace {

namespace fs = std::filesystem;

struct ExportOptions {
  std::string db = "regolith.db", study, out, partition, time = "24:00:00";
  int tasks = 0, max_running = 0, cpus_per_task = 2, mem_per_cpu = 2048;
  double checkpoint_s = 60;
};

std::string absolute(const std::string& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return (ec ? fs::path(p) : a.lexically_normal()).string();
}

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("regolith") : p.string();
}

// SLURM's job name: the study name's letters, digits and . _ - (others become _).
std::string job_name(const std::string& study) {
  std::string s = "regolith-";
  for (unsigned char c : study) s += (std::isalnum(c) || c == '.' || c == '_' || c == '-') ? static_cast<char>(c) : '_';
  return s;
}

// An #SBATCH file name: double-quoted with \\ and \" escaped (sbatch reads quotes and
// backslashes there, and an unquoted # would start a comment), and % doubled so that SLURM's
// file-name patterns (%a, %j) leave the folder's own % alone.
std::string sbatch_path(const std::string& dir, const std::string& pattern) {
  std::string o = "\"";
  for (char c : dir) {
    if (c == '\\' || c == '"') o += '\\';
    o += c;
    if (c == '%') o += '%';
  }
  return o + pattern + "\"";
}

// [D-]HH:MM:SS with minutes and seconds below 60.
bool slurm_time(const std::string& t) {
  std::size_t at = 0;
  const auto digits = [&](std::size_t lo, std::size_t hi) {
    std::size_t n = 0;
    while (at < t.size() && std::isdigit(static_cast<unsigned char>(t[at]))) ++at, ++n;
    return n >= lo && n <= hi;
  };
  if (const std::size_t dash = t.find('-'); dash != std::string::npos) {
    if (!digits(1, 4) || at != dash) return false;
    ++at;
  }
  if (!digits(1, 3) || at >= t.size() || t[at++] != ':') return false;
  const std::size_t m = at;
  if (!digits(2, 2) || t[m] > '5' || at >= t.size() || t[at++] != ':') return false;
  const std::size_t sec = at;
  return digits(2, 2) && t[sec] <= '5' && at == t.size();
}

void run_export(const ExportOptions& o) {
  if (o.out.empty()) throw std::invalid_argument("--out DIR is required: the folder for the manifest, the script and the shards");
  if (o.tasks < 0) throw std::invalid_argument("--tasks = " + std::to_string(o.tasks) + " must be >= 0 (0: one per job, at most 16)");
  if (!(o.checkpoint_s > 0)) throw std::invalid_argument("--checkpoint-s must be > 0");
  if (o.max_running < 0) throw std::invalid_argument("--max-running = " + std::to_string(o.max_running) + " must be >= 0 (0: no limit)");
  if (o.cpus_per_task < 1) throw std::invalid_argument("--cpus-per-task = " + std::to_string(o.cpus_per_task) + " must be at least 1");
  if (o.mem_per_cpu < 1) throw std::invalid_argument("--mem-per-cpu = " + std::to_string(o.mem_per_cpu) + " must be at least 1 (MB)");
  if (!slurm_time(o.time)) throw std::invalid_argument("--time = '" + o.time + "' must be HH:MM:SS or D-HH:MM:SS");
  for (unsigned char c : o.partition)
    if (!std::isalnum(c) && c != '_' && c != '.' && c != ',' && c != '-')
      throw std::invalid_argument("--partition = '" + o.partition + "' may hold letters, digits and . _ , - only");

  db::Store store = db::Store::open(o.db, false);
  const auto info = store.study(o.study);
  if (!info) throw std::invalid_argument("no study named '" + o.study + "' in " + o.db + " (regolith study list shows them)");
  const std::vector<db::NewJob> pending = store.pending_jobs(o.study);
  if (pending.empty()) {
    std::printf("study '%s' has nothing pending: nothing written\n", o.study.c_str());
    return;
  }
  const fs::path dir = absolute(o.out);
  if (fs::exists(dir / "manifest"))
    throw std::invalid_argument(dir.string() + " already holds an export (its manifest): choose another --out, or remove the folder once its shards are merged");
  int tasks = o.tasks > 0 ? o.tasks : std::min<int>(static_cast<int>(pending.size()), 16);
  if (tasks > static_cast<int>(pending.size())) {
    std::printf("--tasks %d is more than the %zu pending jobs: %zu tasks\n", tasks, pending.size(), pending.size());
    tasks = static_cast<int>(pending.size());
  }
  const int max_running = o.max_running > 0 ? std::min(o.max_running, tasks) : tasks;

  Manifest m;
  m.study = info->name, m.description = info->description, m.fidelity = info->fidelity, m.spec = info->spec;
  m.physics = dem::kPhysicsVersion;
  m.tasks = tasks;
  const std::vector<int> share = lpt_shares(pending, tasks);
  std::vector<double> load(static_cast<std::size_t>(tasks), 0.0);
  for (int t = 0; t < tasks; ++t)
    for (std::size_t k = 0; k < pending.size(); ++k)
      if (share[k] == t) m.jobs.push_back({t, pending[k]}), load[static_cast<std::size_t>(t)] += pending[k].cost;
  // The export's id: the manifest's content and the time, so two exports never share one.
  {
    const std::string body = manifest_text(m) + std::to_string(std::chrono::system_clock::now().time_since_epoch().count()) +
                             db::this_worker();
    const XXH64_hash_t h = XXH3_64bits(body.data(), body.size());
    char id[24];
    std::snprintf(id, sizeof id, "%016llx", static_cast<unsigned long long>(h));
    m.export_id = id;
  }

  fs::create_directories(dir / "shards");
  fs::create_directories(dir / "logs");
  const std::string exe = self_exe();
  const std::string db_abs = absolute(o.db);
  std::string script = "#!/bin/bash\n";
  script += "# regolith: study '" + m.study + "', export " + m.export_id + ", " + std::to_string(tasks) + " array tasks.\n";
  script += "# Each task runs its share of the manifest into shards/task-<id>.db and resumes from its\n";
  script += "# checkpoints when requeued or submitted again. See README.txt beside this file.\n";
  script += "#SBATCH --job-name=" + job_name(m.study) + "\n";
  script += "#SBATCH --array=0-" + std::to_string(tasks - 1) + "%" + std::to_string(max_running) + "\n";
  script += "#SBATCH --ntasks=1\n";
  script += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus_per_task) + "\n";
  script += "#SBATCH --mem-per-cpu=" + std::to_string(o.mem_per_cpu) + "\n";
  script += "#SBATCH --time=" + o.time + "\n";
  if (!o.partition.empty()) script += "#SBATCH --partition=" + o.partition + "\n";
  script += "#SBATCH --output=" + sbatch_path((dir / "logs").string(), "/task-%a.out") + "\n";
  script += "#SBATCH --open-mode=append\n";
  script += "#SBATCH --requeue\n";
  script += "exec " + shell_quote(exe) + " worker --manifest " + shell_quote((dir / "manifest").string()) +
            " --task \"$SLURM_ARRAY_TASK_ID\" --out " + shell_quote((dir / "shards").string()) + " --checkpoint-s " +
            std::to_string(o.checkpoint_s) + "\n";

  std::string readme = "regolith: study '" + m.study + "' exported for SLURM (export " + m.export_id + ")\n\n";
  readme += std::to_string(pending.size()) + " pending jobs in " + std::to_string(tasks) +
            " array tasks, balanced by cost estimate (longest first, each to the lightest task):\n";
  for (int t = 0; t < tasks; ++t) {
    int n = 0;
    for (int s : share) n += s == t;
    char line[160];
    std::snprintf(line, sizeof line, "  task %d: %d jobs, cost %.3g\n", t, n, load[static_cast<std::size_t>(t)]);
    readme += line;
  }
  readme += "\nSubmit (at most " + std::to_string(max_running) + " tasks at once):\n  sbatch " + shell_quote((dir / "submit.sbatch").string()) + "\n";
  readme += "\nWatch:\n  squeue --name=" + job_name(m.study) + "\n";
  readme += "  tail -f " + shell_quote((dir / "logs").string()) + "/task-0.out\n";
  readme += "  " + shell_quote(exe) + " status --db " + shell_quote((dir / "shards").string()) +
            "/task-0.db   (once task 0 has ended, if the shards are on a network file system)\n";
  readme += "\nMerge into the study's store (any time; again as more tasks finish -- merging twice changes nothing):\n";
  readme += "  " + shell_quote(exe) + " merge " + shell_quote(db_abs) + " " + shell_quote((dir / "shards").string()) + "/task-*.db\n";
  readme += "  " + shell_quote(exe) + " status --db " + shell_quote(db_abs) + " --study " + shell_quote(m.study) + "\n";
  readme += "\nA task that was cancelled, ran out of time or lost its node resumes from its checkpoints when\n"
            "submitted again (a job that failed its attempts stays failed: `regolith job retry` on the shard):\n";
  readme += "  sbatch --array=K " + shell_quote((dir / "submit.sbatch").string()) + "\n";
  readme += "\nThe shards are SQLite files with the store's schema, one writer each (the task running it): keep\n"
            "them on a file system the nodes share, and run status and merge on a shard once its task has\n"
            "ended if that file system is a network one (SQLite's WAL mode needs one host). Apart from the\n"
            "record of this export, the study's own store is written only by the merge.\n";

  write_file_atomic(dir / "submit.sbatch", script);
  fs::permissions(dir / "submit.sbatch", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add);
  write_file_atomic(dir / "README.txt", readme);
  // Recorded before the manifest: its shards are only merged into a store that knows the export.
  store.record_export(m.export_id, m.study, dir.string(), tasks, static_cast<int>(pending.size()));
  write_file_atomic(dir / "manifest", manifest_text(m));  // last: its presence means the export is whole
  std::printf("exported study '%s': %zu pending jobs in %d tasks (export %s)\n", m.study.c_str(), pending.size(), tasks,
              m.export_id.c_str());
  for (int t = 0; t < tasks; ++t) std::printf("  task %d: cost %.3g\n", t, load[static_cast<std::size_t>(t)]);
  std::printf("submit: sbatch %s\nthen:   see %s\n", shell_quote((dir / "submit.sbatch").string()).c_str(),
              shell_quote((dir / "README.txt").string()).c_str());
}

// An exclusive flock held for the worker's life (released by the kernel if it dies).
class ShardLock {
 public:
  ShardLock(const std::string& path, int task) : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error("task " + std::to_string(task) + " is already running (another worker holds " + path +
                               "); not starting a second copy");
    }
  }
  ~ShardLock() { ::close(fd_); }
  ShardLock(const ShardLock&) = delete;
  ShardLock& operator=(const ShardLock&) = delete;

 private:
  int fd_;
};

struct WorkerOptions {
  std::string manifest, out;
  int task = -1, threads = 0;
  double checkpoint_s = 60;
};

void run_worker(const WorkerOptions& o) {
  const Manifest m = read_manifest(o.manifest);
  if (m.physics != dem::kPhysicsVersion)
    throw std::invalid_argument(o.manifest + " was written by physics version " + std::to_string(m.physics) + ", this regolith is " +
                                std::to_string(dem::kPhysicsVersion) + ": run the regolith that exported it");
  if (o.task < 0 || o.task >= m.tasks)
    throw std::invalid_argument("--task " + std::to_string(o.task) + " is outside the manifest's tasks 0-" + std::to_string(m.tasks - 1));
  // The study file, expanded by this engine, must give every job of the share the same
  // identity and parameters: otherwise the results would not be the ones the store expects.
  std::map<std::string, std::string> expected;
  for (const StudyJob& j : parse_study(m.spec, o.manifest + " (its study file)", kNoJobLimit).jobs) expected[j.identity] = j.params;
  std::vector<db::NewJob> share;
  for (const Manifest::Job& j : m.jobs) {
    if (j.task != o.task) continue;
    const auto e = expected.find(j.job.identity);
    if (e == expected.end() || e->second != j.job.params)
      throw std::invalid_argument("job " + j.job.identity + " (" + j.job.label + ") of " + o.manifest +
                                  (e == expected.end() ? " is not a job of its study file as this regolith expands it"
                                                       : " has other parameters than its study file gives it here") +
                                  ": the manifest was changed or comes from another engine version");
    share.push_back(j.job);
  }
  if (share.empty()) {
    std::printf("task %d of export %s has no jobs\n", o.task, m.export_id.c_str());
    return;
  }
  fs::create_directories(o.out);
  const std::string shard = (fs::path(o.out) / ("task-" + std::to_string(o.task) + ".db")).string();
  // One worker per shard: a second copy of the task (submitted while the first still runs, or
  // requeued while the old process lives on) would take the first one's jobs.
  const ShardLock lock(shard + ".lock", o.task);
  {
    db::Store store = db::Store::open(shard, true);
    const auto of = store.shard_of();
    if (of && (of->export_id != m.export_id || of->task != o.task))
      throw std::invalid_argument(shard + " runs task " + std::to_string(of->task) + " of export " + of->export_id + ", not task " +
                                  std::to_string(o.task) + " of " + m.export_id + ": give each export its own --out");
    if (!of) {
      store.add_study(m.study, m.description, m.fidelity, m.spec, share);
      store.set_shard_of({m.export_id, m.study, o.task});
    }
    const int requeued = store.requeue_running();
    if (requeued > 0) std::fprintf(stderr, "regolith worker: %d job(s) left running by an earlier attempt go back to the queue\n", requeued);
  }
  int threads = o.threads;
  if (threads == 0)
    if (const char* c = std::getenv("SLURM_CPUS_PER_TASK")) threads = std::max(1, std::atoi(c));
  std::fprintf(stderr, "regolith worker: task %d of export %s (study '%s'): %zu jobs into %s on %s thread(s)\n", o.task,
               m.export_id.c_str(), m.study.c_str(), share.size(), shard.c_str(), threads > 0 ? std::to_string(threads).c_str() : "all");
  RunOptions r;
  r.db = shard;
  r.study = m.study;
  r.threads = threads;
  r.checkpoint_s = o.checkpoint_s;
  run_jobs(r);
}

struct MergeOptions {
  std::string db;
  std::vector<std::string> shards;
};

void run_merge(const MergeOptions& o) {
  if (o.shards.empty()) throw std::invalid_argument("name the shard files to merge (DIR/shards/*.db)");
  db::Store store = db::Store::open(o.db, false);
  int conflicts = 0;
  std::set<std::string> studies;
  for (const std::string& path : o.shards) {
    try {
      std::string study;
      {
        db::Store shard = db::Store::open(path, false, true);
        const auto of = shard.shard_of();
        if (!of) throw db::MergeConflict(path + " is not a worker's shard (it has no export and task)");
        study = of->study;
      }
      const db::MergeReport r = store.merge_shard(path, study, run_fact_columns());
      studies.insert(study);
      std::string extra;
      if (r.failed > 0) extra += ", " + std::to_string(r.failed) + " failed there";
      if (r.cancelled > 0) extra += ", " + std::to_string(r.cancelled) + " cancelled here";
      if (r.beds > 0) extra += ", " + std::to_string(r.beds) + " bed(s)";
      std::printf("task %d of export %s (%s): %d of %d jobs came in, %d were here already with the same results, %d unfinished%s%s\n",
                  r.task, r.export_id.c_str(), path.c_str(), r.copied, r.share, r.identical, r.unfinished, extra.c_str(),
                  r.wrote ? "" : " (nothing changed)");
    } catch (const db::MergeConflict& e) {
      ++conflicts;
      std::fprintf(stderr, "regolith merge: refused: %s\n", e.what());
    } catch (const db::Error& e) {  // not a shard, damaged, unreadable: the others still merge
      ++conflicts;
      std::fprintf(stderr, "regolith merge: refused %s: %s\n", path.c_str(), e.what());
    }
  }
  for (const std::string& s : studies) {
    std::printf("study '%s':", s.c_str());
    for (const auto& c : store.counts(s)) std::printf("  %s %d", c.status.c_str(), c.jobs);
    std::printf("\n");
  }
  if (conflicts > 0) {
    std::fprintf(stderr, "regolith merge: %d shard(s) refused; the others are merged\n", conflicts);
    g_exit_code = 1;
  }
}

}  // namespace

void add_cluster_commands(CLI::App& app) {
  CLI::App* exp = app.add_subcommand("export", "Write a study out for a cluster's scheduler");
  exp->require_subcommand(1);
  auto eo = std::make_shared<ExportOptions>();
  CLI::App* slurm = exp->add_subcommand(
      "slurm",
      "Write DIR/submit.sbatch (a SLURM job array calling `regolith worker`), DIR/manifest (the study's\n"
      "pending jobs split into --tasks shares balanced by cost estimate) and DIR/README.txt (how to submit,\n"
      "watch and merge). Each task runs into its own shard store under DIR/shards; `regolith merge` brings\n"
      "the results back. Apart from the record of the export, the store is written only by the merge: no\n"
      "database server, no SQLite file shared over a network file system.");
  slurm->add_option("study", eo->study, "study name (regolith study list)")->required();
  slurm->add_option("--out", eo->out, "folder for the manifest, the script, the logs and the shards")->required();
  slurm->add_option("--db", eo->db, "the store, an SQLite file")->capture_default_str();
  slurm->add_option("--tasks", eo->tasks, "array tasks (0: one per pending job, at most 16)")->capture_default_str();
  slurm->add_option("--max-running", eo->max_running, "tasks running at once, the array's %M (0: all)")->capture_default_str();
  slurm->add_option("--partition", eo->partition, "SLURM partition (default: the cluster's)");
  slurm->add_option("--time", eo->time, "time limit per task, [D-]HH:MM:SS (a task cut off resumes from its checkpoint)")
      ->capture_default_str();
  slurm->add_option("--cpus-per-task", eo->cpus_per_task, "cores per task; the worker runs that many threads")->capture_default_str();
  slurm->add_option("--mem-per-cpu", eo->mem_per_cpu, "memory per core, MB")->capture_default_str();
  slurm->add_option("--checkpoint-s", eo->checkpoint_s, "seconds between checkpoints of a running job, in every task")
      ->capture_default_str();
  slurm->callback([eo] { run_export(*eo); });

  auto wo = std::make_shared<WorkerOptions>();
  CLI::App* worker = app.add_subcommand(
      "worker",
      "Run one array task of an export: its share of the manifest into OUT/task-<task>.db, with the usual\n"
      "checkpoints, so a requeued or restarted task resumes to the same bits. Uses SLURM_CPUS_PER_TASK threads\n"
      "when set. SIGTERM (scancel, the time limit) checkpoints the running jobs and exits.");
  worker->add_option("--manifest", wo->manifest, "DIR/manifest written by regolith export slurm")->required();
  worker->add_option("--task", wo->task, "the array task, $SLURM_ARRAY_TASK_ID")->required();
  worker->add_option("--out", wo->out, "folder of the shard stores")->required();
  worker->add_option("--threads", wo->threads, "threads (0: SLURM_CPUS_PER_TASK, else all cores)")->capture_default_str();
  worker->add_option("--checkpoint-s", wo->checkpoint_s, "seconds between checkpoints of a running job")->capture_default_str();
  worker->callback([wo] { run_worker(*wo); });

  auto mo = std::make_shared<MergeOptions>();
  CLI::App* merge = app.add_subcommand(
      "merge",
      "Merge shard stores into the study's store, one transaction per shard: the finished jobs' results,\n"
      "series, snapshots and beds. Every shard must come from an export this store wrote, for the same study\n"
      "file and engine. A job already finished here must carry the same results in the shard (all but wall\n"
      "times, speed and memory), else the shard is refused with the job named. Merging again changes nothing.");
  merge->add_option("db", mo->db, "the study's store, an SQLite file")->required();
  merge->add_option("shards", mo->shards, "shard files (DIR/shards/*.db)")->required();
  merge->callback([mo] { run_merge(*mo); });
}

}  // namespace runner
