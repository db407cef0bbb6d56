// `regolith biaxial`: biaxial tests of one sample at one or more confining pressures, without
// a database, and the Mohr-Coulomb envelope through their peaks.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dem/scenes/biaxial.hpp"
#include "fitting/mohr_coulomb.hpp"
#include "runner/cli.hpp"
#include "runner/fidelity.hpp"
#include "runner/files.hpp"
#include "runner/json.hpp"
#include "runner/progress.hpp"
#include "runner/scene_options.hpp"
#include "runner/tbb_executor.hpp"
#include "runner/text.hpp"
#include "runner/wheel_job.hpp"

namespace runner {
namespace {

namespace fs = std::filesystem;

struct BiaxialCommand {
  dem::scenes::BiaxialSpec test;
  BedOptions bed;
  std::string sigma3 = "26e3";
  std::string fidelity = "draft";
  double sample_gravity = 9.81;
  int threads = 0;
  std::string bed_cache;
  bool no_bed_cache = false;
  std::string out;
  std::string format = "table";
};

std::vector<double> parse_pressures(const std::string& text) {
  std::vector<double> out;
  for (const std::string& item : split_fields(text, ',')) {
    const double v = parse_number(item, "--sigma3");
    if (!(v > 0)) throw std::invalid_argument("--sigma3: " + item + " Pa must be > 0");
    out.push_back(v);
  }
  if (out.empty()) throw std::invalid_argument("--sigma3: give one or more confining pressures in Pa, e.g. 13e3,26e3,52e3");
  return out;
}

void run_biaxial(BiaxialCommand c, const CLI::App& cmd) {
  const std::vector<double> pressures = parse_pressures(c.sigma3);
  const Fidelity& f = fidelity(c.fidelity);
  if (!cmd.count("--size-scale")) c.bed.size_scale = f.size_scale;
  if (!(c.sample_gravity > 0))
    throw std::invalid_argument("--sample-gravity = " + std::to_string(c.sample_gravity) + " m/s^2 must be > 0: the sample settles in its mould");
  dem::scenes::validate(c.test);
  BedOptions bo = c.bed;
  bo.length = c.test.width;
  bo.depth = c.test.height;
  const dem::scenes::BedSpec bs = dem::scenes::biaxial_sample_spec(c.test, bed_spec(bo, c.sample_gravity));
  const bool quiet = c.format == "json";
  TbbExecutor ex(c.threads > 0 ? c.threads : default_threads());
  Progress progress(!quiet);
  bool from_cache = false;
  const dem::scenes::Bed sample = cached_bed(
      bs, c.bed_cache, !c.no_bed_cache, &ex, [&](const char* phase, double x) { progress.update(std::string("sample ") + phase, x); },
      "biaxial", from_cache);
  const double sample_seconds = progress.seconds();

  std::vector<dem::scenes::BiaxialResult> results;
  std::vector<double> seconds;
  for (double s3 : pressures) {
    dem::scenes::BiaxialSpec t = c.test;
    t.sigma3 = s3;
    const double t0 = progress.seconds();
    char tag[64];
    std::snprintf(tag, sizeof tag, "%.4g kPa ", s3 / 1e3);
    results.push_back(dem::scenes::run_biaxial_test(t, sample, bs, &ex,
                                                    [&](const char* phase, double x) { progress.update(tag + std::string(phase), x); }));
    seconds.push_back(progress.seconds() - t0);
  }
  progress.finish();

  std::optional<fitting::MohrCoulombFit> mc;
  if (pressures.size() >= 2) {
    std::vector<fitting::FailurePoint> peaks;
    for (const auto& r : results) peaks.push_back({r.sigma3, r.sigma3 + r.peak_deviator, ""});
    mc = fitting::fit_mohr_coulomb(peaks);
  }

  Json j;
  j.begin_object().field("fidelity", c.fidelity).field("sample_key", sample.key).field("sample_from_cache", from_cache);
  j.field("sample_seconds", sample_seconds).field("size_scale", bs.size_scale).field("friction", bs.grain.friction);
  j.field("kn_N_per_m_per_m", bs.grain.kn).field("ks_N_per_m_per_m", bs.grain.ks);
  j.key("tests").begin_array();
  for (std::size_t k = 0; k < results.size(); ++k) {
    const auto& r = results[k];
    j.begin_object()
        .field("sigma3_Pa", r.sigma3)
        .field("peak_deviator_Pa", r.peak_deviator)
        .field("strain_at_peak", r.strain_at_peak)
        .field("e50_Pa", r.e50)
        .field("friction_angle_c0_deg", r.friction_angle)
        .field("dilatancy_angle_deg", r.dilatancy_angle)
        .field("strain_rate_per_s", r.strain_rate)
        .field("platen_speed_m_s", r.platen_speed)
        .field("inertial_number", r.inertial_number)
        .field("void_ratio", r.void_ratio)
        .field("height_m", r.height)
        .field("width_m", r.width)
        .field("platen_mismatch", r.platen_mismatch)
        .field("consolidation_mismatch", r.consolidation_mismatch)
        .field("consolidation_error", r.consolidation_error)
        .field("overlap_max_ratio", r.overlap_max)
        .field("grains", r.grains)
        .field("elements", r.elements)
        .field("membrane_disks", r.membrane_disks)
        .field("substeps", r.substeps)
        .field("dt_s", r.dt)
        .field("consolidation_steps", static_cast<long long>(r.consolidation_steps))
        .field("shear_steps", static_cast<long long>(r.shear_steps))
        .field("seconds", seconds[k])
        .end_object();
  }
  j.end_array();
  if (mc)
    j.key("mohr_coulomb")
        .begin_object()
        .field("cohesion_Pa", mc->cohesion)
        .field("cohesion_se_Pa", mc->cohesion_se)
        .field("friction_angle_deg", mc->friction_angle)
        .field("friction_angle_se_deg", mc->friction_angle_se)
        .field("rmse_Pa", mc->rmse)
        .field("converged", mc->converged)
        .end_object();
  j.end_object();
  if (!c.out.empty()) {
    fs::create_directories(c.out);
    for (const auto& r : results) {
      char name[64];
      std::snprintf(name, sizeof name, "series_%.6g.csv", r.sigma3);
      write_file_atomic(fs::path(c.out) / name, dem::scenes::series_csv(r, true));
    }
    write_file_atomic(fs::path(c.out) / "summary.json", j.str() + "\n");
  }
  if (quiet) {
    std::printf("%s\n", j.str().c_str());
    return;
  }
  std::printf("biaxial test: sample %.1f x %.1f mm (%s, %s), mu %.3g, kn %.3g, ks %.3g N/m per m, fidelity %s (size x %.3g)\n",
              c.test.width * 1e3, c.test.height * 1e3, sample.key.c_str(), from_cache ? "from cache" : "made", bs.grain.friction,
              bs.grain.kn, bs.grain.ks, c.fidelity.c_str(), bs.size_scale);
  for (std::size_t k = 0; k < results.size(); ++k) {
    const auto& r = results[k];
    std::printf("  sigma3 %7.4g kPa: peak deviator %8.4g kPa at strain %.4f, E50 %.4g MPa, phi (c = 0) %.2f deg, dilatancy %.2f deg\n",
                r.sigma3 / 1e3, r.peak_deviator / 1e3, r.strain_at_peak, r.e50 / 1e6, r.friction_angle, r.dilatancy_angle);
    std::printf("    consolidated %.2f x %.2f mm, void ratio %.3f; strain rate %.3g /s (platen %.3g m/s), inertial number %.2g (%s)\n",
                r.width * 1e3, r.height * 1e3, r.void_ratio, r.strain_rate, r.platen_speed, r.inertial_number,
                r.inertial_number <= dem::scenes::kQuasiStaticInertial * 1.0000001 ? "quasi-static" : "not quasi-static");
    std::printf("    platens agree within %.2g consolidated (sigma3 met within %.2g), %.2g over the last tenth of the shearing\n",
                r.consolidation_mismatch, r.consolidation_error, r.platen_mismatch);
    std::printf("    overlap max %.2g of the radius; %d grains, %d elements + %d membrane disks\n", r.overlap_max, r.grains, r.elements,
                2 * r.membrane_disks);
    std::printf("    cost %.1f s: dt %.3g s (%d bond substeps), %lld consolidation + %lld shearing steps\n", seconds[k], r.dt, r.substeps,
                static_cast<long long>(r.consolidation_steps), static_cast<long long>(r.shear_steps));
  }
  if (mc) {
    const auto se = [](double v, double scale) {
      char b[40];
      if (std::isfinite(v)) std::snprintf(b, sizeof b, " ± %.3g", v * scale);
      else std::snprintf(b, sizeof b, " (no scatter to judge: two tests)");
      return std::string(b);
    };
    std::printf("  Mohr-Coulomb through the peaks: c = %.4g kPa%s, phi = %.2f deg%s%s\n", mc->cohesion / 1e3,
                se(mc->cohesion_se, 1e-3).c_str(), mc->friction_angle, se(mc->friction_angle_se, 1).c_str(),
                mc->converged ? "" : " (Ceres did not converge)");
  }
  std::printf("  sample %.1f s\n", sample_seconds);
}

}  // namespace

void add_biaxial_command(CLI::App& app) {
  auto c = std::make_shared<BiaxialCommand>();
  CLI::App* cmd = app.add_subcommand(
      "biaxial",
      "Run biaxial tests (PAPER.md §2.3, Table 1) on one sample of the regolith clumps: the sample is packed\n"
      "and settled in a W0 x H0 mould, put between two membranes of bonded disks pushed inward by the\n"
      "confining pressure (Eq. 7) and two frictionless platens, consolidated to sigma3 on all sides, then\n"
      "sheared: the bottom platen moves up, the top one holds and is the load cell. Reports the peak\n"
      "deviator stress, the strain at the peak, E50, the mobilised friction angle and the dilatancy angle;\n"
      "with two or more pressures, the Mohr-Coulomb c and phi through the peaks (Ceres, with standard\n"
      "errors from three tests on). The shearing rate follows from a target inertial number, not the\n"
      "lab's 0.8 mm/min; gravity is off during the test.\n\n"
      "Example: regolith biaxial --sigma3 13e3,26e3,52e3 --friction 0.18\n\n" +
          fidelity_help() + "(a biaxial test takes the preset's grain size only: stiffness and speed are what it measures)\n");
  cmd->add_option("--sigma3", c->sigma3, "confining pressure(s), Pa, comma-separated (Table 1: 26e3)")->capture_default_str();
  cmd->add_option("--fidelity", c->fidelity, "draft, standard or paper (sets the grain size scale)")->capture_default_str();
  cmd->add_option("--width", c->test.width, "sample width W0, m (Table 1)")->capture_default_str();
  cmd->add_option("--height", c->test.height, "sample height H0, m (Table 1)")->capture_default_str();
  cmd->add_option("--inertial-number", c->test.inertial_number,
                  "shear at the strain rate that gives this inertial number eps_dot d50 sqrt(rho/sigma3) (quasi-static: <= 1e-3)")
      ->capture_default_str();
  cmd->add_option("--strain-rate", c->test.strain_rate, "axial strain rate, 1/s (0 = from --inertial-number)")->capture_default_str();
  cmd->add_option("--max-strain", c->test.max_strain, "shear to this axial strain, -")->capture_default_str();
  cmd->add_option("--membrane-radius", c->test.membrane.radius, "membrane disk radius Rb, m (Table 1)")->capture_default_str();
  cmd->add_option("--membrane-disks", c->test.membrane_disks, "disks per membrane over the height (0 = H0 / Rb, Eq. 6)")
      ->capture_default_str();
  cmd->add_option("--membrane-density", c->test.membrane.density, "membrane disk density, kg/m^3 (Table 1)")->capture_default_str();
  cmd->add_option("--membrane-kn", c->test.membrane.kn, "membrane contact stiffness kn = ks, N/m per m (Table 1: 1000 kPa)")
      ->capture_default_str()
      ->each([c](const std::string&) { c->test.membrane.ks = c->test.membrane.kn; });
  cmd->add_option("--membrane-friction", c->test.membrane.friction, "membrane friction (Table 1)")->capture_default_str();
  cmd->add_option("--bond-stiffness", c->test.membrane.bond_stiffness, "stiffness of the bonds between membrane disks, N/m per m (Table 1)")
      ->capture_default_str();
  cmd->add_option("--platen-kn", c->test.platen_kn, "platen stiffness, N/m per m (Table 1: 1.0e6 kPa)")->capture_default_str();
  cmd->add_option("--sample-gravity", c->sample_gravity, "gravity the sample settles in its mould at, m/s^2")->capture_default_str();
  add_bed_options(cmd, c->bed, false);
  cmd->add_option("--threads", c->threads, "worker threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--bed-cache", c->bed_cache, "folder of settled samples and beds by key (default: the wheel's bed cache)");
  cmd->add_flag("--no-bed-cache", c->no_bed_cache, "always make the sample, and do not store it");
  cmd->add_option("--out", c->out, "write series_<sigma3>.csv and summary.json to this folder");
  cmd->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([c, cmd] { run_biaxial(*c, *cmd); });
}

}  // namespace runner
