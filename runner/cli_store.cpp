// The store's commands: `study add|list|show|remove|keys`, `status`, `job retry|cancel` and
// `query` (read-only SQL).
#include <cstdio>
#include <limits>
#include <memory>
#include <string>

#include "db/query.hpp"
#include "db/store.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/json.hpp"
#include "runner/study.hpp"

namespace runner {
namespace {

constexpr const char* kDbHelp = "the store, an SQLite file";

std::string ago(double t) {
  if (t <= 0) return "-";
  const double s = db::now_seconds() - t;
  char b[32];
  std::snprintf(b, sizeof b, s < 120 ? "%.0f s ago" : "%.0f min ago", s < 120 ? s : s / 60);
  return b;
}

}  // namespace

db::AddReport add_study_to(const Study& s, const std::string& db) {
  std::vector<db::NewJob> jobs;
  for (const StudyJob& j : s.jobs) jobs.push_back({j.identity, j.params, j.label, j.cost});
  db::Store store = db::Store::open(db, true);
  return store.add_study(s.name, s.description, s.fidelity, s.text, jobs);
}

namespace {

void add_study_commands(CLI::App& app) {
  CLI::App* study = app.add_subcommand("study", "Add, list, show and remove studies (TOML files of sweeps; `study keys` lists every key)");
  study->require_subcommand(1);

  struct Add {
    std::string file, db = "regolith.db", format = "table";
    std::size_t max_jobs = kDefaultMaxJobs;
  };
  auto a = std::make_shared<Add>();
  CLI::App* add = study->add_subcommand(
      "add",
      "Validate a study file and queue its jobs. The whole file is checked first (unknown keys, ranges,\n"
      "combinations that cannot run); a bad file changes nothing. A job whose parameters match one already in\n"
      "the store (same identity) is reused, not queued again.");
  add->add_option("file", a->file, "the study file (TOML)")->required();
  add->add_option("--db", a->db, kDbHelp)->capture_default_str();
  add->add_option("--format", a->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  add->add_option("--max-jobs", a->max_jobs, "refuse a sweep that expands to more jobs than this")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  add->callback([a] {
    const Study s = load_study(a->file, a->max_jobs);
    const db::AddReport r = add_study_to(s, a->db);
    if (a->format == "json") {
      Json j;
      j.begin_object().field("study", s.name).field("jobs", static_cast<int>(s.jobs.size())).field("new", r.added).field("reused", r.reused).end_object();
      std::printf("%s\n", j.str().c_str());
    } else {
      std::printf("study '%s'%s: %zu jobs, %d new, %d reused\n", s.name.c_str(), r.study_existed ? " (already in the store)" : "",
                  s.jobs.size(), r.added, r.reused);
      if (r.spec_changed)
        std::printf("  the file differs from the one stored: it replaces it; jobs only the old file had stay in the study\n"
                    "  (regolith study remove %s, then add, to start it afresh)\n", s.name.c_str());
    }
  });

  auto keys = study->add_subcommand("keys", "Print every section and key a study file may hold, with units, ranges and defaults");
  keys->callback([] { std::printf("%s", study_reference().c_str()); });

  struct List {
    std::string db = "regolith.db", format = "table", name;
  };
  auto l = std::make_shared<List>();
  CLI::App* list = study->add_subcommand("list", "List the studies with their job counts");
  list->add_option("--db", l->db, kDbHelp)->capture_default_str();
  list->add_option("--format", l->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  list->callback([l] {
    db::Store store = db::Store::open(l->db, false);
    const auto all = store.studies();
    if (l->format == "json") {
      Json j;
      j.begin_array();
      for (const auto& s : all)
        j.begin_object().field("name", s.name).field("fidelity", s.fidelity).field("jobs", s.jobs).field("done", s.done).field("failed", s.failed).field("created", s.created).end_object();
      j.end_array();
      std::printf("%s\n", j.str().c_str());
      return;
    }
    std::printf("%-24s %-9s %6s %6s %6s  %s\n", "study", "fidelity", "jobs", "done", "failed", "created");
    for (const auto& s : all)
      std::printf("%-24s %-9s %6d %6d %6d  %s\n", s.name.c_str(), s.fidelity.c_str(), s.jobs, s.done, s.failed, s.created.c_str());
  });

  auto sh = std::make_shared<List>();
  CLI::App* show = study->add_subcommand("show", "Show a study's file and its jobs with their status");
  show->add_option("name", sh->name, "study name")->required();
  show->add_option("--db", sh->db, kDbHelp)->capture_default_str();
  show->add_option("--format", sh->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  show->callback([sh] {
    db::Store store = db::Store::open(sh->db, false);
    const auto s = store.study(sh->name);
    if (!s) throw std::invalid_argument("no study named '" + sh->name + "' (regolith study list shows them)");
    const auto jobs = store.jobs(sh->name, "");
    if (sh->format == "json") {
      Json j;
      j.begin_object().field("name", s->name).field("description", s->description).field("fidelity", s->fidelity).field("spec", s->spec);
      j.key("jobs").begin_array();
      for (const auto& x : jobs)
        j.begin_object().field("id", static_cast<long long>(x.id)).field("identity", x.identity).field("label", x.label).field("status", x.status).field("attempts", x.attempts).field("error", x.error).end_object();
      j.end_array().end_object();
      std::printf("%s\n", j.str().c_str());
      return;
    }
    std::printf("study '%s' (%s): %s\n\n%s\n", s->name.c_str(), s->fidelity.c_str(), s->description.c_str(), s->spec.c_str());
    std::printf("%5s  %-10s %-9s %8s  %s\n", "job", "identity", "status", "attempts", "swept values");
    for (const auto& x : jobs)
      std::printf("%5lld  %-10s %-9s %8d  %s%s%s\n", static_cast<long long>(x.id), x.identity.substr(0, 10).c_str(), x.status.c_str(),
                  x.attempts, x.label.c_str(), x.error.empty() ? "" : "  -- ", x.error.c_str());
  });

  auto rm = std::make_shared<List>();
  CLI::App* remove = study->add_subcommand("remove", "Remove a study; its jobs and results go unless another study holds them");
  remove->add_option("name", rm->name, "study name")->required();
  remove->add_option("--db", rm->db, kDbHelp)->capture_default_str();
  remove->callback([rm] {
    db::Store store = db::Store::open(rm->db, false);
    const int n = store.remove_study(rm->name);
    std::printf("removed study '%s' and %d jobs no other study holds\n", rm->name.c_str(), n);
  });
}

void add_status_command(CLI::App& app) {
  struct Status {
    std::string db = "regolith.db", study, format = "table";
  };
  auto o = std::make_shared<Status>();
  CLI::App* cmd = app.add_subcommand("status", "Job counts per status, running jobs with their progress, failures with their reasons");
  cmd->add_option("--db", o->db, kDbHelp)->capture_default_str();
  cmd->add_option("--study", o->study, "only this study");
  cmd->add_option("--format", o->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([o] {
    db::Store store = db::Store::open(o->db, false);
    if (!o->study.empty() && !store.study(o->study)) throw std::invalid_argument("no study named '" + o->study + "'");
    const auto counts = store.counts(o->study);
    const auto running = store.jobs(o->study, "running");
    const auto failed = store.jobs(o->study, "failed");
    if (o->format == "json") {
      Json j;
      j.begin_object().key("counts").begin_object();
      for (const auto& c : counts) j.field(c.status, c.jobs);
      j.end_object().key("running").begin_array();
      for (const auto& x : running)
        j.begin_object().field("id", static_cast<long long>(x.id)).field("label", x.label).field("phase", x.phase).field("progress", x.progress).field("worker", x.worker).field("heartbeat", x.heartbeat).end_object();
      j.end_array().key("failed").begin_array();
      for (const auto& x : failed)
        j.begin_object().field("id", static_cast<long long>(x.id)).field("label", x.label).field("attempts", x.attempts).field("error", x.error).end_object();
      j.end_array().key("exports").begin_array();
      for (const db::ExportInfo& e : store.exports(o->study)) {
        j.begin_object().field("id", e.id).field("study", e.study).field("dir", e.dir).field("tasks", e.tasks).field("jobs", e.jobs);
        j.key("merged").begin_array();
        for (const auto& m : e.merges)
          j.begin_object().field("task", m.task).field("share_jobs", m.share_jobs).field("done_jobs", m.done_jobs).field("merged_jobs", m.merged_jobs).end_object();
        j.end_array().end_object();
      }
      j.end_array().end_object();
      std::printf("%s\n", j.str().c_str());
      return;
    }
    int total = 0;
    for (const auto& c : counts) total += c.jobs;
    std::printf("%d jobs%s:", total, o->study.empty() ? "" : (" in '" + o->study + "'").c_str());
    for (const auto& c : counts) std::printf("  %s %d", c.status.c_str(), c.jobs);
    std::printf("\n");
    for (const auto& x : running)
      std::printf("  running %5lld  %-8s %5.1f %%  %s  (%s, heartbeat %s)\n", static_cast<long long>(x.id), x.phase.c_str(),
                  100 * x.progress, x.label.c_str(), x.worker.c_str(), ago(x.heartbeat).c_str());
    for (const auto& x : failed)
      std::printf("  failed  %5lld  after %d attempts  %s: %s\n", static_cast<long long>(x.id), x.attempts, x.label.c_str(), x.error.c_str());
    for (const db::ExportInfo& e : store.exports(o->study)) {
      std::printf("export %s of '%s' (%s, %s): %d jobs in %d tasks;", e.id.c_str(), e.study.c_str(), e.dir.c_str(), e.created.c_str(),
                  e.jobs, e.tasks);
      std::vector<bool> seen(static_cast<std::size_t>(e.tasks), false);
      for (const auto& m : e.merges) {
        if (m.task >= 0 && m.task < e.tasks) seen[static_cast<std::size_t>(m.task)] = true;
        std::printf("  task %d merged %d/%d done", m.task, m.done_jobs, m.share_jobs);
      }
      std::string missing;
      for (int t = 0; t < e.tasks; ++t)
        if (!seen[static_cast<std::size_t>(t)]) missing += (missing.empty() ? "" : ",") + std::to_string(t);
      std::printf("%s\n", missing.empty() ? "" : ("  not merged yet: task " + missing).c_str());
    }
  });
}

void add_job_commands(CLI::App& app) {
  CLI::App* job = app.add_subcommand("job", "Retry failed or cancelled jobs, or cancel pending and running ones");
  job->require_subcommand(1);
  struct Job {
    std::string db = "regolith.db", study, which;
  };
  for (const bool retry : {true, false}) {
    auto o = std::make_shared<Job>();
    CLI::App* cmd = job->add_subcommand(retry ? "retry" : "cancel",
                                        retry ? "Put failed or cancelled jobs back in the queue with fresh attempts"
                                              : "Cancel pending jobs; a running one stops at its next checkpoint");
    cmd->add_option("job", o->which, "job id, identity prefix, or 'all'")->required();
    cmd->add_option("--db", o->db, kDbHelp)->capture_default_str();
    cmd->add_option("--study", o->study, "only jobs of this study");
    cmd->callback([o, retry] {
      db::Store store = db::Store::open(o->db, false);
      const int n = retry ? store.retry(o->which, o->study) : store.cancel(o->which, o->study);
      std::printf("%s %d job%s\n", retry ? "requeued" : "cancelled", n, n == 1 ? "" : "s");
      if (n == 0) g_exit_code = 1;
    });
  }
}

std::string cell(db::Statement& q, int i, bool exact) {
  switch (q.type(i)) {
    case SQLITE_NULL: return "";
    case SQLITE_INTEGER: return std::to_string(q.integer(i));
    case SQLITE_FLOAT: {
      char b[40];
      std::snprintf(b, sizeof b, exact ? "%.17g" : "%.6g", q.real(i));
      return b;
    }
    case SQLITE_BLOB: return "<blob " + std::to_string(q.blob(i).size()) + " bytes>";
    default: return q.text(i);
  }
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

void add_query_command(CLI::App& app) {
  struct Query {
    std::string db = "regolith.db", sql, format = "table";
    bool schema = false;
    double timeout_s = 300;
  };
  auto o = std::make_shared<Query>();
  CLI::App* cmd = app.add_subcommand(
      "query",
      "Run read-only SQL on the store and print the rows. The file is opened read-only and any statement that\n"
      "would write (INSERT, UPDATE, DELETE, CREATE, DROP, ATTACH, writing PRAGMAs) is refused. `--schema`\n"
      "documents every table and column. Example:\n"
      "  regolith query \"SELECT label, dp_over_w, drawbar_pull_N_se FROM results_by_job WHERE study = 'tiny'\"");
  cmd->add_option("sql", o->sql, "the SQL");
  cmd->add_option("--db", o->db, kDbHelp)->capture_default_str();
  cmd->add_option("--format", o->format, "table, csv or json (csv and json print reals with 17 digits)")
      ->check(CLI::IsMember({"table", "csv", "json"}))
      ->capture_default_str();
  cmd->add_flag("--schema", o->schema, "print the documented schema and exit");
  cmd->add_option("--timeout-s", o->timeout_s, "stop a query that runs longer than this")->capture_default_str();
  cmd->callback([o] {
    if (o->schema) {
      std::printf("%s", db::schema_reference().c_str());
      return;
    }
    if (o->sql.empty()) throw std::invalid_argument("query: give the SQL to run (or --schema)");
    // The store is opened first (that refuses foreign and damaged files untouched) and closed
    // last, so its connection, not the read-only one, tidies the WAL files away.
    db::Store keeper = db::Store::open(o->db, false, true);
    db::Connection c(o->db, db::Connection::Mode::read_only);
    db::ReadOnlyGuard guard(c, o->timeout_s);
    const std::vector<std::string> statements = guard.statements(o->sql);
    Json json;
    if (o->format == "json") json.begin_array();
    for (const std::string& sql : statements) {
      db::Statement q = c.prepare(sql);
      const int n = q.columns();
      std::vector<std::string> names;
      for (int i = 0; i < n; ++i) names.push_back(q.column_name(i));
      std::vector<std::vector<std::string>> rows;
      while (q.step()) {
        if (o->format == "json") {
          json.begin_object();
          for (int i = 0; i < n; ++i) {
            json.key(names[static_cast<std::size_t>(i)]);
            switch (q.type(i)) {
              case SQLITE_NULL: json.value(std::numeric_limits<double>::quiet_NaN()); break;
              case SQLITE_INTEGER: json.value(static_cast<long long>(q.integer(i))); break;
              case SQLITE_FLOAT: json.value(q.real(i)); break;
              default: json.value(std::string_view(cell(q, i, true)));
            }
          }
          json.end_object();
          continue;
        }
        std::vector<std::string> row;
        for (int i = 0; i < n; ++i) row.push_back(cell(q, i, o->format == "csv"));
        rows.push_back(std::move(row));
      }
      if (o->format == "csv") {
        for (int i = 0; i < n; ++i) std::printf("%s%s", i ? "," : "", csv_field(names[static_cast<std::size_t>(i)]).c_str());
        if (n) std::printf("\n");
        for (const auto& r : rows) {
          for (int i = 0; i < n; ++i) std::printf("%s%s", i ? "," : "", csv_field(r[static_cast<std::size_t>(i)]).c_str());
          std::printf("\n");
        }
      } else if (o->format == "table") {
        std::vector<std::size_t> w(names.size());
        for (std::size_t i = 0; i < names.size(); ++i) w[i] = names[i].size();
        for (const auto& r : rows)
          for (std::size_t i = 0; i < r.size(); ++i) w[i] = std::min<std::size_t>(60, std::max(w[i], r[i].size()));
        for (std::size_t i = 0; i < names.size(); ++i) std::printf("%s%-*s", i ? "  " : "", static_cast<int>(w[i]), names[i].c_str());
        if (n) std::printf("\n");
        for (const auto& r : rows) {
          for (std::size_t i = 0; i < r.size(); ++i)
            std::printf("%s%-*s", i ? "  " : "", static_cast<int>(w[i]), r[i].substr(0, 60).c_str());
          std::printf("\n");
        }
      }
    }
    if (o->format == "json") {
      json.end_array();
      std::printf("%s\n", json.str().c_str());
    }
  });
}

}  // namespace

void add_store_commands(CLI::App& app) {
  add_study_commands(app);
  add_status_command(app);
  add_job_commands(app);
  add_query_command(app);
}

}  // namespace runner
