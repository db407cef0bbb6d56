// `regolith wheel`: one single-wheel test end to end, without a database.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "dem/scenes/wheel.hpp"
#include "dem/text.hpp"
#include "runner/cli.hpp"
#include "runner/files.hpp"
#include "runner/fidelity.hpp"
#include "runner/json.hpp"
#include "runner/progress.hpp"
#include "runner/scene_options.hpp"
#include "runner/tbb_executor.hpp"
#include "runner/wheel_job.hpp"

namespace runner {
namespace {

namespace fs = std::filesystem;

struct WheelCommand {
  WheelInputs in;
  int threads = 0;
  std::string bed_cache;
  bool no_bed_cache = false;
  std::string out;
  std::string format = "table";
};

void stat_json(Json& j, const char* key, const dem::scenes::SteadyStats& s, const char* unit) {
  j.key(key).begin_object().field("mean", s.mean).field("sd", s.sd).field("se", s.se).field("samples", s.samples).field("unit", unit).end_object();
}

void run_wheel(WheelCommand c, const CLI::App& cmd) {
  if (cmd.count("--depth")) c.in.depth = c.in.bed.depth;
  if (cmd.count("--size-scale")) c.in.size_scale = c.in.bed.size_scale;
  if (cmd.count("--bed-gravity") && !(c.in.bed_gravity > 0))
    throw std::invalid_argument("--bed-gravity = " + std::to_string(c.in.bed_gravity) + " m/s^2 must be > 0: a bed settles under its own weight");
  if (cmd.count("--load-gravity") && !(c.in.load_gravity > 0))
    throw std::invalid_argument("--load-gravity = " + std::to_string(c.in.load_gravity) + " m/s^2 must be > 0");
  const WheelSetup setup = resolve(c.in);
  const dem::scenes::WheelTestSpec& t = setup.test;
  const dem::scenes::BedSpec& bs = setup.bed;

  const bool quiet = c.format == "json";
  if (!quiet)
    std::fprintf(stderr, "bed: %.3f m long (the test needs %.3f m: the wheel's outer diameter %.3f m on each side of %.3f m of travel), %.3f m deep\n",
                 bs.length, dem::scenes::required_bed_length(t), 2 * t.wheel.outer_radius(), t.travel, bs.depth);
  TbbExecutor ex(c.threads > 0 ? c.threads : default_threads());
  Progress progress(!quiet);
  bool from_cache = false;
  const dem::scenes::Bed bed = cached_bed(
      bs, c.bed_cache, !c.no_bed_cache, &ex, [&](const char* phase, double x) { progress.update(std::string("bed ") + phase, x); },
      "wheel", from_cache);
  const double bed_seconds = progress.seconds();
  // The drive's own throughput, from the first report in the drive phase (its progress runs
  // from kDriveProgressStart to 1 over the drive steps) to the end: the wheel, its measurement and the series
  // recording against the bed alone (regolith bench).
  constexpr double start = dem::scenes::WheelTest::kDriveProgressStart;
  double drive_t0 = -1, drive_x0 = 0;
  const dem::scenes::WheelResult r = dem::scenes::run_wheel_test(t, bed, bs, &ex, [&](const char* phase, double x) {
    if (drive_t0 < 0 && std::string(phase) == "drive") drive_t0 = progress.seconds(), drive_x0 = (x - start) / (1 - start);
    progress.update(phase, x);
  });
  progress.finish();
  const double seconds = progress.seconds();
  const double drive_rate = drive_t0 >= 0 && seconds > drive_t0
                                ? static_cast<double>(r.elements) * static_cast<double>(r.drive_steps) * (1 - drive_x0) / (seconds - drive_t0)
                                : 0.0;

  if (!c.out.empty()) {
    fs::create_directories(c.out);
    std::string csv = "t_s,x_m,drawbar_pull_N,vertical_N,torque_Nm,torque_paper_Nm,sinkage_m,lug_sinkage_m,slip\n";
    for (const auto& s : r.series) {
      char line[400];
      std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", s.t, s.x, s.drawbar_pull, s.vertical,
                    s.torque, s.torque_paper, s.sinkage, s.lug_sinkage, s.slip);
      csv += line;
    }
    write_file_atomic(fs::path(c.out) / "series.csv", csv);
    // Snapshots at the set points of the drive: elements, and contacts with their forces.
    for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
      const dem::scenes::WheelSnapshot& sn = r.snapshots[k];
      std::string el = "# t_s=" + std::to_string(sn.t) + " wheel_x_m=" + std::to_string(sn.wheel_x) + " wheel_y_m=" +
                       std::to_string(sn.wheel_y) + " wheel_angle_rad=" + std::to_string(sn.wheel_angle) + "\nx_m,y_m,r_m,vx_m_s,vy_m_s\n";
      for (std::size_t e = 0; e < sn.x.size(); ++e) {
        char line[160];
        std::snprintf(line, sizeof line, "%.7g,%.7g,%.6g,%.6g,%.6g\n", sn.x[e], sn.y[e], sn.r[e], sn.vx[e], sn.vy[e]);
        el += line;
      }
      std::string ct = "x_m,y_m,fx_N_per_m,fy_N_per_m\n";
      for (std::size_t q = 0; q < sn.cx.size(); ++q) {
        char line[160];
        std::snprintf(line, sizeof line, "%.7g,%.7g,%.6g,%.6g\n", sn.cx[q], sn.cy[q], sn.cfx[q], sn.cfy[q]);
        ct += line;
      }
      write_file_atomic(fs::path(c.out) / ("snapshot_" + std::to_string(k) + "_elements.csv"), el);
      write_file_atomic(fs::path(c.out) / ("snapshot_" + std::to_string(k) + "_contacts.csv"), ct);
    }
  }
  Json j;
  j.begin_object()
      .field("fidelity", c.in.fidelity)
      .field("gravity_m_s2", t.gravity)
      .field("load_N", r.load)
      .field("slip", t.slip)
      .field("actual_slip", r.slip)
      .field("charge_scale", c.in.charge_scale)
      .field("charge_ratio_estimate", setup.charge_ratio_estimate)
      .field("electrostatics_skipped", setup.electrostatics_skipped)
      .field("static_sinkage_m", r.static_sinkage)
      .field("static_lug_sinkage_m", r.static_lug_sinkage)
      .field("static_vertical_N", r.static_vertical);
  stat_json(j, "drawbar_pull_N", r.drawbar_pull, "N");
  stat_json(j, "torque_Nm", r.torque, "N m");
  stat_json(j, "torque_paper_Nm", r.torque_paper, "N m");
  stat_json(j, "vertical_N", r.vertical, "N");
  stat_json(j, "sinkage_m", r.sinkage, "m");
  stat_json(j, "lug_sinkage_m", r.lug_sinkage, "m");
  j.field("dp_over_w", r.dp_over_w)
      .field("t_over_wr", r.t_over_wr)
      .field("rim_speed_m_s", r.rim_speed)
      .field("forward_speed_m_s", r.forward_speed)
      .field("electrostatic_to_gravity_max", r.charge_ratio_max)
      .field("electrostatic_to_gravity_mean", r.charge_ratio_mean)
      .field("drive_work_J", r.drive_work)
      .field("drive_dissipated_J", r.drive_dissipated)
      .field("drive_energy_balance", r.drive_energy_balance)
      .field("inertial_number", r.inertial_number)
      .field("overlap_mean_ratio", r.overlap_mean)
      .field("overlap_max_ratio", r.overlap_max)
      .field("frozen_share", r.frozen_share)
      .field("bed_key", bed.key)
      .field("bed_from_cache", from_cache)
      .field("bed_length_m", bs.length)
      .field("surface_y_m", r.surface_y)
      .field("elements", r.elements)
      .field("dt_s", r.dt)
      .field("lower_steps", static_cast<long long>(r.lower_steps))
      .field("sink_steps", static_cast<long long>(r.sink_steps))
      .field("drive_steps", static_cast<long long>(r.drive_steps))
      .field("bed_seconds", bed_seconds)
      .field("seconds", seconds)
      .field("drive_element_steps_per_s", drive_rate)
      .end_object();
  if (!c.out.empty()) write_file_atomic(fs::path(c.out) / "summary.json", j.str() + "\n");
  if (quiet) {
    std::printf("%s\n", j.str().c_str());
    return;
  }
  const auto pm = [](const dem::scenes::SteadyStats& s, double scale, const char* unit) {
    char b[160];
    std::snprintf(b, sizeof b, "%9.4g ± %-8.2g %-4s (sd %.3g, %lld samples)", s.mean * scale, s.se * scale, unit, s.sd * scale, s.samples);
    return std::string(b);
  };
  std::printf("wheel test: g = %.3g m/s^2, load W g = %.1f N, slip %.2f (actual %.4f), fidelity %s\n", t.gravity, r.load, t.slip,
              r.slip, c.in.fidelity.c_str());
  std::printf("  bed %s%s: %d elements, surface at %.4f m\n", bed.key.c_str(), from_cache ? " (from cache)" : "", r.elements, r.surface_y);
  std::printf("  static sinkage      %.2f mm (rim), %.2f mm (lug tips); vertical force %.1f N\n", r.static_sinkage * 1e3,
              r.static_lug_sinkage * 1e3, r.static_vertical);
  std::printf("  drawbar pull        %s\n", pm(r.drawbar_pull, 1, "N").c_str());
  std::printf("  drive torque        %s   (PAPER.md Eq. 10 form: %.4g N m)\n", pm(r.torque, 1, "N m").c_str(), r.torque_paper.mean);
  std::printf("  vertical force      %s\n", pm(r.vertical, 1, "N").c_str());
  std::printf("  sinkage (rim)       %s\n", pm(r.sinkage, 1e3, "mm").c_str());
  std::printf("  DP/W %.4f   T/(W r) %.4f   over the last %.0f %% of %.3f m of rim travel\n", r.dp_over_w, r.t_over_wr,
              100 * t.window, t.travel);
  if (setup.electrostatics_skipped)
    std::printf("  electrostatics left out: estimated largest force %.3g of a grain's weight, below --charge-skip-ratio %.3g\n",
                setup.charge_ratio_estimate, c.in.charge_skip_ratio);
  else if (bs.charge.scale > 0)
    std::printf("  electrostatic / gravitational force: max %.3g, mean %.3g (estimated up front: %.3g)\n", r.charge_ratio_max,
                r.charge_ratio_mean, setup.charge_ratio_estimate);
  std::printf("  energy over the drive: work in %.4g J, dissipated %.4g J, books close to %.2g of the work\n", r.drive_work,
              r.drive_dissipated, r.drive_energy_balance);
  std::printf("  inertial number %.2g (%s: quasi-static below %.0e); overlap mean %.2g, max %.2g of the radius (%s %.0e)\n",
              r.inertial_number, r.inertial_number < dem::scenes::kQuasiStaticInertial ? "quasi-static" : "not quasi-static",
              dem::scenes::kQuasiStaticInertial, r.overlap_mean, r.overlap_max,
              r.overlap_mean < dem::scenes::kOverlapLimit ? "stiff enough, limit" : "too soft, limit", dem::scenes::kOverlapLimit);
  std::printf("  cost %.1f s (bed %.1f s), dt %.3e s, %lld + %lld + %lld steps; driving %.3e element-steps/s\n", seconds, bed_seconds,
              r.dt, static_cast<long long>(r.lower_steps), static_cast<long long>(r.sink_steps), static_cast<long long>(r.drive_steps),
              drive_rate);
}

}  // namespace

void add_wheel_command(CLI::App& app) {
  auto c = std::make_shared<WheelCommand>();
  CLI::App* cmd = app.add_subcommand(
      "wheel",
      "Run one single-wheel test end to end (PAPER.md §3.1.2): build or load the bed, place the wheel of\n"
      "Table 3 above it, lower it onto its dead load W g until the soil carries it (static sinkage), then\n"
      "drive it with omega prescribed and forward speed v = (1 - i) omega r, vertical position free.\n"
      "Reports drawbar pull, torque, vertical force and sinkage for the whole wheel (slice x width B),\n"
      "DP/W and T/(W r), as steady-state mean, standard error (block averaging) and standard deviation.\n\n" +
          fidelity_help());
  cmd->add_option("--fidelity", c->in.fidelity, "draft, standard or paper")->capture_default_str();
  cmd->add_option("--gravity", c->in.gravity, "gravity of the soil, m/s^2 (Earth 9.81, Moon 1.63)")->capture_default_str();
  cmd->add_option("--bed-gravity", c->in.bed_gravity,
                  "gravity the bed forms and settles at, m/s^2 (default: --gravity; 9.81 with --gravity 1.63 is a\n"
                  "lab-formed bed taken to the Moon, settled again there before the wheel comes)");
  cmd->add_option("--load-gravity", c->in.load_gravity,
                  "gravity of the wheel's load W g, m/s^2 (default: --gravity; 1.63 with --gravity 9.81 is the\n"
                  "'reduced-weight' Earth test that granular scaling studies show to be optimistic)");
  cmd->add_option("--slip", c->in.test.slip, "slip i = 1 - v/(omega r): 0-1 driving, -1-0 braked (with --braking)")
      ->capture_default_str();
  cmd->add_flag("--braking", c->in.braking, "allow a slip below 0: the wheel pushed faster than it turns");
  cmd->add_option("--rpm", c->in.rpm, "wheel speed before --speed-scale, rpm (Table 3: 5)")->capture_default_str();
  cmd->add_option("--speed-scale", c->in.speed_scale, "wheel speed multiplier (0 = the preset's)");
  cmd->add_option("--stiffness-scale", c->in.stiffness_scale, "contact stiffness multiplier (0 = the preset's)");
  cmd->add_option("--travel", c->in.travel, "rim travel of the drive phase, m (0 = the preset's)");
  cmd->add_option("--bed-length", c->in.bed_length,
                  "bin length, m (0 = what the test needs: travel plus the wheel's outer diameter before and\n"
                  "after; default: the preset's)");
  cmd->add_option("--density-scale", c->in.density_scale,
                  "grain and wheel inertia x this (1-1e4) with gravity / this: weights, elastic forces, damping\n"
                  "ratio and restitution unchanged, the step sqrt(this) longer; valid while the flow stays\n"
                  "quasi-static (the inertial number is printed)")
      ->capture_default_str();
  cmd->add_option("--skin", c->in.skin, "Verlet skin of the contact search, m (0 = chosen at each neighbour rebuild from the fastest speeds, the grain pairs' from the elements', the wheel's and walls' pairs from the elements' and the capsules', 0.05-0.4 x the smallest radius)")
      ->capture_default_str();
  cmd->add_option("--freeze-radius", c->in.test.freeze_radius,
                  "far-field freezing while driving, in outer wheel radii (0 = off, else 1.5-100): settled grains\n"
                  "farther than this from the wheel's centre are held still and their mutual contacts skipped")
      ->capture_default_str();
  cmd->add_option("--window", c->in.test.window, "average over this last fraction of the drive")->capture_default_str();
  cmd->add_option("--lower-speed", c->in.test.lower_speed,
                  "speed the wheel is lowered at before the soil carries half its load, m/s (slows down near it)")
      ->capture_default_str();
  cmd->add_option("--gap", c->in.test.gap, "lug tips above the surface at placement, m")->capture_default_str();
  cmd->add_option("--diameter", c->in.test.wheel.diameter, "rim diameter without lugs, m (Table 3)")->capture_default_str();
  cmd->add_option("--width", c->in.test.wheel.width, "wheel width B, m (Table 3)")->capture_default_str();
  cmd->add_option("--lugs", c->in.test.wheel.lugs, "number of lugs NL, 0 = smooth wheel (Table 3)")->capture_default_str();
  cmd->add_option("--lug-thickness", c->in.test.wheel.lug_thickness, "lug thickness, m (Table 3)")->capture_default_str();
  cmd->add_option("--lug-height", c->in.test.wheel.lug_height, "lug height beyond the rim, m (Table 3)")->capture_default_str();
  cmd->add_option("--mass", c->in.test.wheel.mass, "wheel load W, kg (Table 3)")->capture_default_str();
  cmd->add_option("--wheel-geometry", c->in.geometry, "exact (rim circle + rounded lug segments) or clump (the paper's disks)")
      ->check(CLI::IsMember({"exact", "clump"}))
      ->capture_default_str();
  cmd->add_option("--wheel-friction", c->in.wheel_friction, "wheel-soil friction (default: the grain friction; PAPER.md is silent)");
  cmd->add_option("--charge-scale", c->in.charge_scale, "photoelectric charge multiplier (PAPER.md Eq. 11); 0 = none")
      ->capture_default_str();
  cmd->add_option("--field", c->in.field, "surface electric field E, V/m (Table 4)")->capture_default_str();
  cmd->add_option("--subsolar-angle", c->in.subsolar_angle, "angle from the subsolar point theta, degrees (Table 4: 0-6)")
      ->capture_default_str();
  cmd->add_flag("--coulomb", c->in.coulomb, "add the Debye-screened repulsion between the grain charges");
  cmd->add_option("--charge-skip-ratio", c->in.charge_skip_ratio,
                  "leave electrostatics out when their estimated largest force on a grain is below this fraction of its\n"
                  "weight (0 = never)")
      ->capture_default_str();
  cmd->add_option("--debye-length", c->in.debye_length, "screening length of the repulsion, m")->capture_default_str();
  cmd->add_option("--coulomb-cutoff", c->in.coulomb_cutoff, "cutoff of the repulsion, m (0 = three largest grain diameters)")
      ->capture_default_str();
  add_bed_options(cmd, c->in.bed, false);
  add_bed_csv_option(cmd, c->in.bed);
  cmd->add_option("--threads", c->threads, "worker threads (0 = all cores; a small bed, such as draft's 7,000 elements, can run faster on one: README, Speed)")->capture_default_str();
  cmd->add_option("--bed-cache", c->bed_cache, "folder of settled beds by key (default $REGOLITH_CACHE/beds or ~/.cache/regolith/beds)");
  cmd->add_flag("--no-bed-cache", c->no_bed_cache, "always build the bed, and do not store it");
  cmd->add_option("--out", c->out,
                  "write series.csv, summary.json and snapshot_K_{elements,contacts}.csv (at the start, middle and\n"
                  "end of the drive) to this folder");
  cmd->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([c, cmd] { run_wheel(*c, *cmd); });
}

}  // namespace runner
