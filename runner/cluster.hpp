// Cluster runs without a database server: a study's pending jobs are split into shares
// (longest-processing-time binning on the cost estimate) written to a manifest; each SLURM
// array task runs its share into its own shard store; the shards are merged back exactly.
#pragma once

#include <string>
#include <vector>

#include "db/store.hpp"

namespace runner {

struct Manifest {
  std::string export_id, study, description, fidelity, spec;
  int physics = 0, tasks = 0;
  struct Job {
    int task = 0;
    db::NewJob job;
  };
  std::vector<Job> jobs;  // task order, identity order within a task
};

// Shares by longest-processing-time: jobs by falling cost (identity breaks ties), each to the
// share with the least cost so far, then the fewest jobs (so that jobs without a cost spread
// out), then the lowest index. Returns the share of each
// job, in the order given.
std::vector<int> lpt_shares(const std::vector<db::NewJob>& jobs, int tasks);

// One line per field, tab-separated, with \\ \t \n \r escaped. Throws std::runtime_error naming
// the line of a damaged manifest.
std::string manifest_text(const Manifest& m);
Manifest parse_manifest(const std::string& text, const std::string& source);
Manifest read_manifest(const std::string& path);

// A word for a shell script: single-quoted, with embedded single quotes closed and escaped.
std::string shell_quote(const std::string& s);

// The results columns that say how a run went rather than what it found (wall times, speed,
// memory): left out when a merge compares two copies of a job.
const std::vector<std::string>& run_fact_columns();

}  // namespace runner
