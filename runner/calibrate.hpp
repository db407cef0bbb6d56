// Calibration of the contact micro-parameters against a soil's strength (PAPER.md §2.3):
// biaxial tests over a design of micro-parameters, a response surface in the dimensionless
// groups of the dimensional analysis, the parameters that hit the targets, and a fresh run
// that verifies them. Every test is a job of the store's queue (study "calibration.NAME"),
// done by this process's job slots and by any `regolith run` that shares the store, and its
// result lands in the biaxial_tests table by key: a calibration that stops resumes where it
// was, one that asks for a test already run reuses it, and several machines can share one.
//
// Dimensionless groups (the paper's Buckingham analysis; its exact forms are garbled, these
// are the project's): with 2D stiffnesses in N/m per m (= Pa),
//   Pi_E = E50 / kn          stiffness group: the sample's modulus over the contact stiffness
//   Pi_c = c / sigma_ref     strength group: cohesion over the reference confining pressure
//   Pi_3 = kn / ks           stiffness ratio
//   Pi_4 = mu                friction (and mu_r, rolling friction, for disks)
// plus phi, dimensionless already, and for clumps the shape set, a categorical factor (each
// set after the first adds an offset to the surface). With sigma_ref / kn small (rigid grains), phi, Pi_c and
// Pi_E depend on Pi_3 and Pi_4 only: the surface is fitted in them, and kn follows from the
// E50 target as kn = E50 / Pi_E.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/scenes/biaxial.hpp"
#include "runner/scene_options.hpp"

namespace runner {

struct CalibrationSpec {
  std::string name, description, fidelity = "draft", source;
  std::string text;               // the file as read: the study's spec
  dem::scenes::BiaxialSpec test;  // sigma3 is set per test
  BedOptions bed;                 // the grains; friction, kn, ks, rolling friction come from the design
  std::vector<double> sigma3{13e3, 26e3, 52e3};  // Pa
  double reference_sigma3 = 0;    // Pa, where E50 is compared (0 = the middle of sigma3)
  std::vector<unsigned long long> seeds{1};
  // Targets; a stiffness target of 0 leaves kn at its first design value. The friction angle
  // picks mu (and E50 picks kn); no factor of the design sets the cohesion of cohesionless
  // grains (it comes from interlocking), so the achieved c is reported against its target.
  double cohesion = 0, friction_angle = 0, e50 = 0;  // Pa, degrees, Pa
  // The design: every combination of these is a point.
  std::vector<double> friction{0.1, 0.3, 0.6}, kn{5e7}, kn_ks{1.0}, rolling_friction{0.0};
  // Shape sets (clumps): each a list of built-in templates the grains are drawn from, as
  // --shapes takes them. A factor of the design like the others, but categorical: the surface
  // gets one offset per set after the first.
  std::vector<std::vector<std::string>> shape_sets{BedOptions{}.shapes};
};

// A shape set as it is printed and stored: its template names joined by '+'.
std::string shape_set_name(const std::vector<std::string>& set);

// Throws std::invalid_argument naming the file, line and key.
CalibrationSpec parse_calibration(const std::string& text, const std::string& source);
CalibrationSpec load_calibration(const std::string& path);

struct CalibrationPoint {
  double friction = 0, kn = 0, kn_ks = 1, rolling_friction = 0;
  int shape_set = 0;   // index into CalibrationSpec::shape_sets
  std::string shapes;  // its name (shape_set_name)
  // Measured: Mohr-Coulomb through every test's peak (all pressures and seeds), E50 at the
  // reference pressure (mean over the seeds), and the groups.
  double cohesion = 0, cohesion_se = 0, friction_angle = 0, friction_angle_se = 0, e50 = 0;
  double pi_e = 0, pi_c = 0;
  double seconds = 0;  // of the tests run now (0 when all were reused)
  int tests = 0, reused = 0;
};

struct CalibrationResult {
  std::vector<CalibrationPoint> design;
  std::vector<std::string> failed;         // design points left out, with why
  // The surface: phi, Pi_c and Pi_E as least-squares polynomials in the design's factors.
  std::vector<std::string> terms;          // "1", "mu", "mu^2", "mu_r", "ln(kn/ks)", "shapes=SET"
  std::vector<double> phi_coef, pi_c_coef, pi_e_coef;
  double phi_rmse = 0;                     // of the surface at the design points, degrees
  CalibrationPoint proposed;               // the parameters that hit the targets on the surface ...
  double predicted_cohesion = 0, predicted_friction_angle = 0, predicted_e50 = 0;
  CalibrationPoint achieved;               // ... and what a fresh run of them gives
  int tests_run = 0, tests_reused = 0;
  // Set when the targets lie outside what the design reaches: why, and what to widen. The
  // design and the surface are there; nothing was proposed or verified.
  std::string unreachable;
  std::string study;  // the store's study that holds the tests
  int queued = 0;     // with queue_only: tests queued that the store did not hold (tests_reused: those it did)
};

// A calibration stopped by a signal or by a store that cannot be written; what finished is kept.
struct CalibrationStopped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The study that holds a calibration's tests: "calibration." and its name.
std::string study_name(const CalibrationSpec& spec);

// Queues the design's tests in the store at db_path, runs them (threads job slots; 0 = all
// cores) with whatever other runners join, fits, and queues and runs the verification.
// progress(line) says what it waits for and what it leaves out. When the targets lie outside
// what the design reaches, the result says so in `unreachable` (naming the range and the key
// to widen). queue_only: the design's tests are queued and nothing runs.
CalibrationResult calibrate(const CalibrationSpec& spec, const std::string& db_path, int threads,
                            const std::function<void(const std::string&)>& progress = {}, bool queue_only = false);

}  // namespace runner
