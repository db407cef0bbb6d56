// The regolith command line: each subcommand registers itself on the app with an options
// struct and a callback.
#pragma once

#include <CLI/CLI.hpp>

namespace runner {

// Set by a subcommand's callback; main returns it.
extern int g_exit_code;

void add_validate_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_bed_command(CLI::App& app);
void add_wheel_command(CLI::App& app);
void add_biaxial_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_store_commands(CLI::App& app);  // study, status, job, query
void add_run_command(CLI::App& app);
void add_fit_commands(CLI::App& app);  // fit, compare, terramech, surrogate
void add_report_commands(CLI::App& app);  // report, demo
void add_converge_command(CLI::App& app);
void add_cluster_commands(CLI::App& app);  // export slurm, worker, merge

}  // namespace runner
