// `regolith calibrate FILE`: the contact micro-parameters that give a soil's strength.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "runner/calibrate.hpp"
#include "runner/cli.hpp"
#include "runner/files.hpp"
#include "runner/json.hpp"

namespace runner {
namespace {

namespace fs = std::filesystem;

struct CalibrateCommand {
  std::string file, db = "regolith.db", out, format = "table";
  int threads = 0;
  bool queue_only = false;
};

void point_json(Json& j, const CalibrationPoint& p) {
  j.begin_object()
      .field("friction", p.friction)
      .field("kn_N_per_m_per_m", p.kn)
      .field("kn_ks", p.kn_ks)
      .field("rolling_friction", p.rolling_friction)
      .field("shapes", p.shapes)
      .field("cohesion_Pa", p.cohesion)
      .field("cohesion_se_Pa", p.cohesion_se)
      .field("friction_angle_deg", p.friction_angle)
      .field("friction_angle_se_deg", p.friction_angle_se)
      .field("e50_Pa", p.e50)
      .field("pi_e", p.pi_e)
      .field("pi_c", p.pi_c)
      .field("tests", p.tests)
      .field("reused", p.reused)
      .field("seconds", p.seconds)
      .end_object();
}

// with_shapes: the design has more than one shape set, so each line names its own.
std::string point_line(const CalibrationPoint& p, bool with_shapes) {
  char b[400];
  std::snprintf(b, sizeof b, "  %smu %-6.4g kn %-9.3g kn/ks %-5.3g%s  phi %6.2f deg  c %8.4g kPa  E50 %8.4g MPa  (%d tests, %d reused, %.0f s)",
                with_shapes ? ("shapes " + p.shapes + "  ").c_str() : "",
                p.friction, p.kn, p.kn_ks, p.rolling_friction > 0 ? (" mu_r " + std::to_string(p.rolling_friction)).c_str() : "",
                p.friction_angle, p.cohesion / 1e3, p.e50 / 1e6, p.tests, p.reused, p.seconds);
  return b;
}

void run_calibrate(const CalibrateCommand& c) {
  const CalibrationSpec spec = load_calibration(c.file);
  const bool quiet = c.format == "json";
  CalibrationResult r;
  try {
    r = calibrate(spec, c.db, c.threads, [&](const std::string& what) {
      if (!quiet) std::fprintf(stderr, "regolith calibrate: %s\n", what.c_str());
    }, c.queue_only);
  } catch (const CalibrationStopped& e) {
    std::fprintf(stderr, "regolith %s\n", e.what());
    g_exit_code = 130;
    return;
  }
  if (c.queue_only) {
    if (quiet) {
      Json q;
      q.begin_object().field("calibration", spec.name).field("study", r.study).field("queued", r.queued);
      q.field("tests_reused", r.tests_reused).end_object();
      std::printf("%s\n", q.str().c_str());
      return;
    }
    std::printf("calibration %s: %d design tests queued in %s (study %s), %d already done\n"
                "  run them: regolith run --db %s --study %s   (on every machine that shares the store)\n"
                "  then:     regolith calibrate %s --db %s   fits, and queues and runs the verification\n",
                spec.name.c_str(), r.queued, c.db.c_str(), r.study.c_str(), r.tests_reused, c.db.c_str(), r.study.c_str(),
                c.file.c_str(), c.db.c_str());
    return;
  }
  Json j;
  j.begin_object().field("calibration", spec.name).field("fidelity", spec.fidelity).field("size_scale", spec.bed.size_scale);
  j.key("targets").begin_object().field("cohesion_Pa", spec.cohesion).field("friction_angle_deg", spec.friction_angle);
  j.field("e50_Pa", spec.e50 > 0 ? spec.e50 : std::nan("")).end_object();
  j.key("design").begin_array();
  for (const CalibrationPoint& p : r.design) point_json(j, p);
  j.end_array();
  j.key("left_out").begin_array();
  for (const std::string& f : r.failed) j.value(f);
  j.end_array();
  j.key("surface").begin_object();
  j.key("terms").begin_array();
  for (const std::string& t : r.terms) j.value(t);
  j.end_array();
  const auto coefs = [&](const char* key, const std::vector<double>& v) {
    j.key(key).begin_array();
    for (double x : v) j.value(x);
    j.end_array();
  };
  coefs("friction_angle_deg", r.phi_coef);
  coefs("pi_c", r.pi_c_coef);
  coefs("pi_e", r.pi_e_coef);
  j.field("friction_angle_rmse_deg", r.phi_rmse).end_object();
  if (r.unreachable.empty()) {
    j.key("proposed");
    point_json(j, r.proposed);
    j.key("predicted")
        .begin_object()
        .field("cohesion_Pa", r.predicted_cohesion)
        .field("friction_angle_deg", r.predicted_friction_angle)
        .field("e50_Pa", r.predicted_e50)
        .end_object();
    j.key("achieved");
    point_json(j, r.achieved);
  }
  j.field("tests_run", r.tests_run).field("tests_reused", r.tests_reused);
  if (!r.unreachable.empty()) j.field("unreachable", r.unreachable);
  j.end_object();
  if (!c.out.empty()) {
    fs::create_directories(c.out);
    std::string csv = "shapes,friction,kn,kn_ks,rolling_friction,cohesion_Pa,cohesion_se_Pa,friction_angle_deg,friction_angle_se_deg,e50_Pa,pi_e,pi_c\n";
    for (const CalibrationPoint& p : r.design) {
      char line[400];
      std::snprintf(line, sizeof line, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", p.friction, p.kn, p.kn_ks,
                    p.rolling_friction, p.cohesion, p.cohesion_se, p.friction_angle, p.friction_angle_se, p.e50, p.pi_e, p.pi_c);
      csv += p.shapes + line;
    }
    write_file_atomic(fs::path(c.out) / "design.csv", csv);
    write_file_atomic(fs::path(c.out) / "calibration.json", j.str() + "\n");
  }
  if (quiet) {
    std::printf("%s\n", j.str().c_str());
    if (!r.unreachable.empty()) std::fprintf(stderr, "regolith calibrate: %s\n", r.unreachable.c_str()), g_exit_code = 1;
    return;
  }
  std::printf("calibration %s: fidelity %s (grain size x %.3g), sigma3 ", spec.name.c_str(), spec.fidelity.c_str(), spec.bed.size_scale);
  for (double s : spec.sigma3) std::printf("%.4g ", s / 1e3);
  std::printf("kPa, %zu seed(s)\n  targets: c %.4g kPa, phi %.2f deg", spec.seeds.size(), spec.cohesion / 1e3, spec.friction_angle);
  if (spec.e50 > 0) std::printf(", E50 %.4g MPa", spec.e50 / 1e6);
  std::printf("\ndesign (Mohr-Coulomb through every peak; E50 at the reference pressure):\n");
  const bool sets = spec.shape_sets.size() > 1 && spec.bed.shape_model == "clump";
  for (const CalibrationPoint& p : r.design) std::printf("%s\n", point_line(p, sets).c_str());
  for (const std::string& f : r.failed) std::printf("  left out: %s\n", f.c_str());
  std::printf("surface: phi = ");
  for (std::size_t k = 0; k < r.terms.size(); ++k) std::printf("%s%.4g %s", k ? " + " : "", r.phi_coef[k], r.terms[k].c_str());
  std::printf(" (rmse %.2g deg at the design points)\n", r.phi_rmse);
  if (!r.unreachable.empty()) {
    std::fprintf(stderr, "regolith calibrate: %s\n", r.unreachable.c_str());
    g_exit_code = 1;
    return;
  }
  std::printf("proposed: %smu %.4g, kn %.4g N/m per m, kn/ks %.3g%s\n", sets ? ("shapes " + r.proposed.shapes + ", ").c_str() : "",
              r.proposed.friction, r.proposed.kn, r.proposed.kn_ks,
              r.proposed.rolling_friction > 0 ? (", mu_r " + std::to_string(r.proposed.rolling_friction)).c_str() : "");
  std::printf("  predicted: phi %.2f deg, c %.4g kPa", r.predicted_friction_angle, r.predicted_cohesion / 1e3);
  if (std::isfinite(r.predicted_e50)) std::printf(", E50 %.4g MPa", r.predicted_e50 / 1e6);
  std::printf("\nverified by a fresh run:\n%s\n", point_line(r.achieved, sets).c_str());
  const auto se = [](double v) { return std::isfinite(v) ? " ± " + std::to_string(v).substr(0, 6) : std::string(); };
  std::printf("  achieved phi %.2f%s deg against %.2f; c %.4g%s kPa against %.4g", r.achieved.friction_angle,
              se(r.achieved.friction_angle_se).c_str(), spec.friction_angle, r.achieved.cohesion / 1e3,
              se(r.achieved.cohesion_se / 1e3).c_str(), spec.cohesion / 1e3);
  if (spec.e50 > 0) std::printf("; E50 %.4g MPa against %.4g", r.achieved.e50 / 1e6, spec.e50 / 1e6);
  std::printf("\n  %d tests run, %d reused from %s\n", r.tests_run, r.tests_reused, c.db.c_str());
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto c = std::make_shared<CalibrateCommand>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Find the contact micro-parameters that give a soil's strength (PAPER.md §2.3): biaxial tests over a\n"
      "design of friction mu, stiffness kn, kn/ks, shape sets (clumps) or rolling friction (disks) at several\n"
      "confining pressures; the Mohr-Coulomb c and phi of each point; a least-squares surface of phi, c / sigma_ref\n"
      "and E50 / kn in mu, kn/ks and mu_r, with an offset per shape set; the parameters where it meets the targets\n"
      "(the first shape set, in the file's order, that reaches them); a fresh run of them.\n\n"
      "Every test is a job of the store's queue, in the study calibration.NAME, and its result is kept in the\n"
      "table biaxial_tests by key. This command runs them on --threads job slots, one test per slot; any\n"
      "`regolith run --study calibration.NAME` sharing the store (another machine's, on a shared disk) takes\n"
      "tests from the same queue. Ctrl-C stops it: the finished tests are kept, and the same command goes\n"
      "on from there. A test asked for again (by this or another calibration) is reused. With --queue, the\n"
      "design's tests are queued and nothing runs: start runners, then calibrate again to fit.\n\n"
      "The file (TOML):\n"
      "  [calibration] name, description, fidelity (draft | standard | paper: the grain size), sigma3 = [Pa, ...],\n"
      "                reference_sigma3, seeds, width, height, inertial_number, max_strain, platen_kn, shape_model\n"
      "  [targets]     friction_angle (deg, required), cohesion (Pa), e50 (Pa; 0 = keep kn)\n"
      "  [search]      friction = [...], kn = [...], kn_ks = [...], rolling_friction = [...] (disks),\n"
      "                shapes = [[\"lobe1\", \"lobe2\"], [\"lobe3\", \"lobe4\"], ...] (clumps: built-in templates per set;\n"
      "                default: one set of all four)\n"
      "  [grain]       density, damping, size_scale\n"
      "Example: studies/calibrate_table2.toml");
  cmd->add_option("file", c->file, "calibration file (TOML)")->required();
  cmd->add_option("--db", c->db, "store that keeps the tests")->capture_default_str();
  cmd->add_option("--threads", c->threads, "job slots, one test each (0 = all cores)")->capture_default_str();
  cmd->add_flag("--queue", c->queue_only, "only queue the design's tests (for `regolith run --study calibration.NAME`), run nothing");
  cmd->add_option("--out", c->out, "write design.csv and calibration.json to this folder");
  cmd->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([c] { run_calibrate(*c); });
}

}  // namespace runner
