// `regolith bed`: build and settle a terrain bed alone and report what it became.
#include <cstdio>
#include <memory>
#include <string>

#include "runner/cli.hpp"
#include "runner/files.hpp"
#include "runner/json.hpp"
#include "runner/progress.hpp"
#include "runner/scene_options.hpp"
#include "runner/tbb_executor.hpp"

namespace runner {
namespace {

struct BedCommand {
  BedOptions bed;
  double gravity = 9.81;
  int threads = 0;
  std::string out;
  std::string format = "table";
};

void run_bed(const BedCommand& c) {
  const dem::scenes::BedSpec spec = bed_spec(c.bed, c.gravity);
  TbbExecutor ex(c.threads > 0 ? c.threads : default_threads());
  Progress progress(c.format != "json");
  const dem::scenes::Bed bed =
      dem::scenes::generate_bed(spec, &ex, [&](const char* phase, double f) { progress.update(phase, f); });
  progress.finish();
  const double seconds = progress.seconds();
  const dem::scenes::BedStats& s = bed.stats;
  const double element_steps = static_cast<double>(s.elements) * static_cast<double>(s.pack_steps + s.settle_steps);
  if (!c.out.empty()) write_file_atomic(c.out, bed.save());
  if (c.format == "json") {
    Json j;
    j.begin_object()
        .field("key", bed.key)
        .field("grains", s.grains)
        .field("elements", s.elements)
        .field("surface_y_m", s.surface_y)
        .field("packing_fraction", s.packing_fraction)
        .field("coordination", s.coordination)
        .field("gsd_ks", s.gsd_ks)
        .field("dt_s", s.dt)
        .field("pack_steps", static_cast<long long>(s.pack_steps))
        .field("settle_steps", static_cast<long long>(s.settle_steps))
        .field("settled", s.settled)
        .field("kinetic_ratio", s.kinetic_ratio)
        .field("unbalanced_ratio", s.unbalanced_ratio)
        .field("seconds", seconds)
        .field("element_steps_per_s", element_steps / seconds)
        .end_object();
    std::printf("%s\n", j.str().c_str());
  } else {
    std::printf("bed %s\n", bed.key.c_str());
    std::printf("  grains              %d (%d elements)\n", s.grains, s.elements);
    if (spec.given)
      std::printf("  surface height      %.4f m (the given grains reached %.4f m)\n", s.surface_y, spec.depth);
    else
      std::printf("  surface height      %.4f m (bin filled to %.4f m before settling)\n", s.surface_y, spec.depth);
    std::printf("  packing fraction    %.3f\n", s.packing_fraction);
    std::printf("  coordination        %.2f contacts per grain\n", s.coordination);
    if (spec.given)
      std::printf("  bin                 %.4f m long (the given grains' bounding box), GSD from the grains\n", spec.length);
    else
      std::printf("  GSD match           KS distance %.4f (mass-weighted)\n", s.gsd_ks);
    std::printf("  time step           %.3e s\n", s.dt);
    std::printf("  settled             %s after %lld packing + %lld settling steps (kinetic ratio %.2e, unbalanced %.2e)\n",
                s.settled ? "yes" : "NO", static_cast<long long>(s.pack_steps), static_cast<long long>(s.settle_steps),
                s.kinetic_ratio, s.unbalanced_ratio);
    std::printf("  cost                %.1f s, %.3e element-steps/s\n", seconds, element_steps / seconds);
    if (!c.out.empty()) std::printf("  saved               %s\n", c.out.c_str());
  }
  if (!s.settled) {
    std::fprintf(stderr, "regolith bed: the bed did not reach the settling criteria in %lld steps (see --max-settle-steps)\n",
                 static_cast<long long>(s.settle_steps));
    g_exit_code = 2;
  }
}

}  // namespace

void add_bed_command(CLI::App& app) {
  auto c = std::make_shared<BedCommand>();
  CLI::App* cmd = app.add_subcommand(
      "bed",
      "Build and settle a terrain bed (PAPER.md §2.1, five steps): sizes drawn by mass from the\n"
      "grain-size distribution; stiff (1e8 N/m) frictionless disks grow in the closed bin without gravity;\n"
      "each becomes a clump of a shape template; the real parameters and gravity switch on and the bed\n"
      "settles until its kinetic energy and unbalanced force fall below the thresholds. Prints packing\n"
      "fraction, coordination number, GSD match and cost; --out saves the bed.\n\n" +
          shapes_help());
  add_bed_options(cmd, c->bed);
  add_bed_csv_option(cmd, c->bed);
  // `regolith bed import FILE.csv [options]`: the same as --bed-csv FILE.csv, by its name.
  CLI::App* import = cmd->add_subcommand(
      "import",
      "Settle a bed of given disks (another code's, or regolith bench --export-bed's) and report it as\n"
      "regolith bed does; --out saves it. The same as regolith bed --bed-csv FILE. The floor and side walls\n"
      "go at the disks' bounding box (moved to start at 0, 0); the GSD is the grains' own. The options are\n"
      "regolith bed's (see its --help): the contact law (--kn --ks --friction --damping --wall-friction),\n"
      "--density, --mass-model, --gravity, the settling criteria, --dt-safety, --threads, --out, --format.\n"
      "  regolith bed import lammps_bed.csv --out lammps.bed\n"
      "  regolith wheel --bed-csv lammps_bed.csv --travel 0.05    (a wheel test on it; the bin must be long enough)");
  import->add_option("file", c->bed.bed_csv, "CSV of x,y,radius[,body] in m")->required();
  import->fallthrough();
  cmd->add_option("--gravity", c->gravity, "gravity while the bed forms, m/s^2 (Earth 9.81, Moon 1.63)")->capture_default_str();
  cmd->add_option("--threads", c->threads, "worker threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--out", c->out, "save the settled bed to this file");
  cmd->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([c] { run_bed(*c); });
}

}  // namespace runner
