// The commands that `regolith demo` chains together, callable in process with the options
// their command lines fill in.
#pragma once

#include <string>

#include "db/store.hpp"
#include "runner/study.hpp"

namespace runner {

// Queues a loaded study into the store at db (made when missing): its jobs, reusing those that
// exist. What `regolith study add` and `regolith demo` both do.
db::AddReport add_study_to(const Study& s, const std::string& db);

struct RunOptions {
  std::string db = "regolith.db", study;
  int threads = 0, max_jobs = 0, max_attempts = 3;
  double checkpoint_s = 60, stale_s = 120, log_s = 30;
  double max_store_mb = 0;  // 0: no limit
};
struct RunSummary {
  int done = 0, failed = 0, stopped = 0;  // jobs finished, failed attempts, jobs given back to the queue
  bool halted = false;                   // the store could not be written
  bool signalled = false;                // SIGINT or SIGTERM asked the runner to stop
};
// Works through the pending jobs; sets g_exit_code to 130 when a signal stopped it, 1 when
// an attempt failed or the store could not be written.
RunSummary run_jobs(const RunOptions& o);
// A signal has asked the runner to stop (run_jobs installs the handler).
bool stop_requested();

struct FitCommand {
  std::string db = "regolith.db", study, models = "all", by, quantities = "all", soil = "li2010", radius = "rim", loss = "none",
              degree = "aicc", format = "table";  // table, json, or none (store only)
  double cohesion = -1;
};
void run_fit(const FitCommand& o);

struct SurrogateCommand {
  std::string db = "regolith.db", study, quantities = "all", at, format = "table", out;  // format none: store only
  double slip = -2, gravity = -1, load_gravity = -1, charge_scale = -1;
};
void run_surrogate_build(const SurrogateCommand& o);

struct ReportOptions {
  std::string db = "regolith.db", study, out;
  int width = 1600;  // pixels of the PNG pictures and plots
  bool quiet = false;
};
// Writes the report; returns the path of its index.html.
std::string write_report(const ReportOptions& o);

}  // namespace runner
