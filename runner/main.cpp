// regolith: batch DEM studies of a lugged rover wheel on lunar regolith.
#include <cstdio>
#include <exception>

#include "db/sqlite.hpp"
#include "runner/cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "regolith runs small 2D discrete-element simulations of a lugged rover wheel on lunar regolith\n"
      "(PAPER.md: Li et al., J. Terramechanics 47 (2010) 161-172) and checks its engine against closed forms.\n"};
  app.footer(
      "The main job, start to end: regolith demo (Earth against Moon: run, fit, report into out/earth_vs_moon/).\n"
      "A study, step by step (the store is ./regolith.db unless --db names another):\n"
      "  regolith study keys                    every key a study file may set, with units and ranges\n"
      "  regolith study add studies/tiny.toml   validate the file and queue its jobs\n"
      "  regolith run                           run them on all cores (Ctrl-C checkpoints; run again resumes)\n"
      "  regolith status                        what is done, running, failed and why\n"
      "  regolith query \"SELECT label, dp_over_w FROM results_by_job\"   read-only SQL; --schema documents it\n"
      "  regolith fit tiny; regolith surrogate build tiny   traction curves and the surrogate table\n"
      "  regolith report tiny --out out/tiny    CSV, plots, pictures and index.html\n"
      "On a SLURM cluster: regolith export slurm tiny --out run1; sbatch run1/submit.sbatch;\n"
      "  regolith merge regolith.db run1/shards/task-*.db   (run1/README.txt says it all for that folder)\n"
      "Every command has its own --help.");
  app.require_subcommand(1);
  app.set_version_flag("--version", "regolith 0.1.0");
  app.fallthrough();  // --busy-s may come before or after the command
  app.add_option_function<double>(
         "--busy-s", [](double s) { db::set_busy_timeout(s); },
         "seconds a command waits for another process's write lock on the store before it gives up (default 30)")
      ->check(CLI::Range(0.0, 86400.0))
      ->trigger_on_parse();
  runner::add_validate_command(app);
  runner::add_bench_command(app);
  runner::add_bed_command(app);
  runner::add_wheel_command(app);
  runner::add_biaxial_command(app);
  runner::add_calibrate_command(app);
  runner::add_store_commands(app);
  runner::add_run_command(app);
  runner::add_fit_commands(app);
  runner::add_report_commands(app);
  runner::add_converge_command(app);
  runner::add_cluster_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regolith: %s\n", e.what());
    return 1;
  }
  return runner::g_exit_code;
}
