// Validation scenes: small scenes with exact or closed-form answers, shared by the tests and
// by `regolith validate`. Each returns what it measured next to what theory expects.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dem/executor.hpp"
#include "dem/mass_properties.hpp"
#include "dem/material.hpp"

namespace dem::scenes {

// One line of the validation table. The tolerance is absolute, in the quantity's unit, and
// follows from the method (time step, quadrature), not from what the run happened to give.
struct Check {
  std::string scene;
  std::string quantity;
  std::string unit;
  double measured = 0;
  double expected = 0;
  double tolerance = 0;
  std::string note;
  bool pass() const;
};

// Table 2 of PAPER.md: the regolith grain material.
MaterialDef table2_material();

// 1. Normal impact without gravity or friction of two equal disks (or a disk on a fixed wall),
// resolved with steps_per_contact steps over the contact.
struct ImpactResult {
  double restitution = 0;       // measured, -
  double contact_time = 0;      // measured, s
  double expected_restitution = 0;  // no-tension law, closed form
  double expected_contact_time = 0; // s
  double textbook_restitution = 0;  // exp(-pi zeta / sqrt(1 - zeta^2)), the law without the clip
  double dt = 0;                    // s
};
ImpactResult normal_impact(double zeta, bool against_wall, double steps_per_contact = 200);

// 2a. Undamped, frictionless gas of n disks in a box. Between collisions the energy is all
// kinetic and exact, so the drift is measured there: the largest relative change of the total
// energy over the run at steps with no contact. During a collision velocity Verlet's energy
// oscillates by O((omega dt)^2) of the colliding pair's energy and returns; that bounded
// fluctuation is reported apart.
struct GasResult {
  double max_relative_drift = 0;        // at contact-free steps
  double max_relative_fluctuation = 0;  // at any step
  double initial_energy = 0;            // J/m
  std::int64_t steps = 0;
  std::int64_t contact_free_steps = 0;
  std::int64_t contact_steps = 0;  // sum over steps of the contacts in progress
};
GasResult energy_gas(int n, std::int64_t steps, std::uint64_t seed, double dt_safety = 0.2, Executor* ex = nullptr);

// 2b. An isolated cluster of colliding disks and clumps (damping and friction on): change of
// total linear and angular momentum relative to their scales.
struct MomentumResult {
  double linear_relative = 0;
  double angular_relative = 0;
  std::int64_t contacts_seen = 0;
};
MomentumResult isolated_cluster(int n, std::int64_t steps, std::uint64_t seed);

// 3. A clump of three disks in a row on a plane tilted by atan(tan_alpha).
struct InclineResult {
  double acceleration = 0;           // measured along the slope, m/s^2
  double expected_acceleration = 0;  // m/s^2
  double travel = 0;                 // m, over the measuring window
};
InclineResult block_on_incline(double tan_alpha, double mu);

// 4. A disk rolling down a plane without slipping (mu = 1): a = g sin(alpha) / (1 + I/(m r^2)).
InclineResult disk_rolling(double alpha_deg, MassModel model);

// 5. A clump of two overlapping disks: union area (lens formula) and polar inertia (an
// independent sweep integration).
struct ClumpResult {
  double area = 0, expected_area = 0;        // m^2
  double inertia = 0, expected_inertia = 0;  // kg m^2/m about the centre of mass
};
ClumpResult two_disk_clump(double r1, double r2, double distance, double density);
// Independent check of the union's polar moment about (cx, cy): x-sweep with exact chords.
double union_polar_by_sweep(const std::vector<Disk>& disks, double cx, double cy);

// 7. A pile of n polydisperse disks (radius uniform in [rmin, rmax]) poured into a box with
// the Table 2 material, run until the kinetic energy is below ke_ratio of the potential
// energy released (or max_steps).
struct PileResult {
  bool settled = false;
  double ke_ratio = 0;          // kinetic / potential energy released
  double packing_fraction = 0;  // area fraction in the bulk
  double coordination = 0;      // mean contacts per grain, rattlers (< 2 contacts) excluded
  double rattler_fraction = 0;
  std::int64_t steps = 0;
  double simulated_time = 0;  // s
};
PileResult pile(int n, double rmin, double rmax, std::uint64_t seed, double ke_ratio, std::int64_t max_steps,
                Executor* ex = nullptr);

// Scenes 1-5 and 7, as `regolith validate` prints them.
std::vector<Check> validate_all(Executor* ex = nullptr);

}  // namespace dem::scenes
