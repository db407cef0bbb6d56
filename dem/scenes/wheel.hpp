// The single-wheel test (PAPER.md §3.1.2, Table 3): a rigid lugged wheel placed above a
// settled bed, lowered onto it under its dead load until the load is carried (static
// sinkage), then driven at a set slip with omega prescribed and the vertical position free.
// Measured every step: drawbar pull, vertical force, drive torque (exact moment), sinkage.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dem/executor.hpp"
#include "dem/material.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/scenes/steady_stats.hpp"
#include "dem/world.hpp"

namespace dem::scenes {

enum class WheelGeometry : std::uint8_t {
  exact,  // rim circle and lug segments with rounded ends (capsules)
  clump,  // the paper's wheel: a ring of overlapping disks and a line of disks per lug
};

struct WheelDef {  // PAPER.md Table 3
  double diameter = 0.22;        // rim, without lugs, m
  double width = 0.16;           // B: forces per metre of slice times B give the whole wheel, m
  int lugs = 18;                 // NL; 0 = smooth wheel
  double lug_thickness = 3e-3;   // m
  double lug_height = 25e-3;     // m, radially beyond the rim
  double mass = 11.8;            // W, kg; the load is W g_load
  WheelGeometry geometry = WheelGeometry::exact;
  MaterialDef material = default_material();
  static MaterialDef default_material();  // the grain's Table 2 values, as a boundary material
  double outer_radius() const { return 0.5 * diameter + (lugs > 0 ? lug_height : 0.0); }
};

struct WheelTestSpec {
  WheelDef wheel;
  double slip = 0.2;          // i = 1 - v / (omega r): 0 free rolling, 1 spinning in place, < 0 braked
  double omega = 0.5236;      // rad/s (5 rpm, PAPER.md Table 3)
  double speed_scale = 1.0;   // multiplies omega and so v (a speed knob; check the inertial number)
  // Gravity of the soil during the test, m/s^2; < 0 = the gravity the bed formed at. A bed
  // formed at another gravity (a lab bed formed at 9.81, then taken to the Moon) is brought
  // to this one and settled again before the wheel comes.
  double gravity = -1;
  double load_gravity = -1;   // m/s^2 for the wheel load W g; < 0 = the soil's gravity
  double travel = 0.1;        // rim travel omega r t of the drive phase, m
  double window = 0.5;        // averaging over this last fraction of the drive phase
  double gap = 2e-3;          // lug tips above the surface at placement, m
  double lower_speed = 0.1;   // m/s while lowering before the soil carries half the load
  double force_tolerance = 0.01;  // static: mean vertical contact force within this of W g ...
  double speed_tolerance = 2e-3;  // ... and mean |vertical speed| below this, m/s
  double check_time = 0.01;       // s: the static criteria hold over blocks this long
  double max_sink_time = 2.0;     // s: give up the sinkage phase after this
  // Density (inertia) scaling of grains and wheel for the whole test, 1-1e4, with the soil's
  // gravity divided by it: weights, elastic and friction forces stay, and so do the damping
  // ratio and the restitution (the dashpots' force at a given speed grows as sqrt(s)); the step
  // and the sinkage phase's times grow by sqrt(s). Valid while the flow stays quasi-static:
  // WheelResult::inertial_number says how far from it.
  double density_scale = 1.0;
  double skin = 0.0;              // Verlet skin of the test, m (0 = chosen at each rebuild: World::automatic_skin)
  // Far-field freezing while driving (0 = off): every kFreezeEvery steps, grains farther than
  // this many outer wheel radii from the wheel's centre (and 0.1 more: hysteresis) that move
  // slower than 1 % of the rim speed are frozen (World::freeze), and frozen grains nearer
  // than it are thawed. Pairs of frozen grains cost nothing, and runs of frozen grains no
  // half-kick or placing (World::skip_frozen_runs). At least 1.5.
  double freeze_radius = 0.0;
  int series_points = 400;        // downsampled time series length
  std::vector<double> snapshots{0.0, 0.5, 1.0};  // fractions of the drive phase
};

// Throws std::invalid_argument naming the field.
void validate(const WheelTestSpec& s);

inline constexpr int kFreezeEvery = 2000;  // drive steps between far-field freezing rounds

// The bin length the test needs: the wheel's centre starts one outer diameter from the left
// wall, travels at most `travel` forward (free rolling; (1 - i) travel when braked, i < 0),
// and keeps one outer diameter to the right wall. For driving slips (i >= 0) the length does
// not depend on the slip, so all slips of a setting share a bed.
double required_bed_length(const WheelTestSpec& s);

struct WheelSample {
  double t;             // s, since the drive started (negative before)
  double x;             // wheel centre, m
  double drawbar_pull;  // whole wheel (x B), N, positive forward
  double vertical;      // whole wheel vertical contact force, N
  double torque;        // whole wheel drive torque, N m
  double torque_paper;  // PAPER.md Eq. 10 form, sum F_S |x_c - x_0|, whole wheel, N m
  double sinkage;       // rim bottom below the undisturbed surface, m
  double lug_sinkage;   // lowest lug tip below it, m
  double slip;          // actual slip 1 - v / (|omega| r), -
};

struct WheelSnapshot {
  double t;  // s since the drive started
  std::vector<float> x, y, r;       // elements, m
  std::vector<float> vx, vy;        // their body's velocity, m/s
  std::vector<std::int32_t> body;   // their body (the wheel is the last body)
  std::vector<float> cx, cy, cfx, cfy;  // contact points and forces on the first element, N/m
  std::vector<std::int32_t> ca, cb;     // the contact's elements; cb < 0: a capsule (wall, rim, lug) of body -1 - cb
  double wheel_x, wheel_y, wheel_angle;
};

struct WheelResult {
  double load = 0;                  // W g_load, N
  double static_sinkage = 0;        // m
  double static_lug_sinkage = 0;    // m
  double static_vertical = 0;       // mean vertical contact force at the end of the sinkage phase, N
  double surface_y = 0;             // undisturbed surface under the wheel, m
  SteadyStats drawbar_pull, torque, vertical, sinkage, lug_sinkage, torque_paper;  // over the window
  double dp_over_w = 0;             // mean DP / W g
  double t_over_wr = 0;             // mean T / (W g r)
  double slip = 0;                  // actual slip over the window
  double rim_speed = 0, forward_speed = 0;  // m/s
  double charge_ratio_max = 0, charge_ratio_mean = 0;
  // The drive's energy budget, whole wheel (x B), from the end of its first step to its last: the work of
  // the prescribed motion, what the dashpots and sliding dissipated, and how far the change of
  // mechanical energy plus the dissipation misses that work, relative to the work.
  double drive_work = 0, drive_dissipated = 0, drive_energy_balance = 0;  // J, J, -
  // Checks of the speed knobs over the window: the inertial number I = gamma_dot d sqrt(rho / p)
  // (gamma_dot = rim speed / lug height, or / rim radius for a smooth wheel, whatever the slip:
  // an upper bound; d the median diameter at the surface; rho the scaled density; p the load over B times the contact chord at the lug
  // tips' sinkage), quasi-static below kQuasiStaticInertial; the contacts' mean and largest
  // overlap over the smaller radius, stiff enough below kOverlapLimit.
  double inertial_number = 0, overlap_mean = 0, overlap_max = 0;  // -, -, -
  std::int64_t memory_bytes = 0;    // the world's arrays at the end of the test
  double frozen_share = 0;          // mean share of the grains frozen over the drive (freeze_radius)
  std::int64_t resettle_steps = 0, lower_steps = 0, sink_steps = 0, drive_steps = 0;
  double gravity = 0;               // of the soil during the test, m/s^2
  double dt = 0;
  int elements = 0;
  std::vector<WheelSample> series;
  std::vector<WheelSnapshot> snapshots;
};

// Limits of the speed-knob checks (GDR MiDi 2004: quasi-static flow below I = 1e-3; a mean
// overlap of 1 % of the radius is the usual rigid-grain limit).
constexpr double kQuasiStaticInertial = 1e-3;
constexpr double kOverlapLimit = 0.01;

enum class WheelPhase : std::uint8_t { lower, sink, drive, done };
const char* to_string(WheelPhase p);

// The test as a state machine over a world: advance() runs steps until the test is done.
class WheelTest {
 public:
  WheelTest(const WheelTestSpec& spec, const Bed& bed, const BedSpec& bed_spec, Executor* ex = nullptr);
  // Resumes from save(): with the spec and bed spec the test was started with, it continues
  // to the same bits as a test that never stopped. Throws std::runtime_error on damaged bytes.
  WheelTest(const WheelTestSpec& spec, const BedSpec& bed_spec, std::span<const std::uint8_t> checkpoint,
            Executor* ex = nullptr);
  // The whole state: the world, the phase and everything measured so far.
  std::vector<std::uint8_t> save() const;

  // Runs at most max_steps steps; returns true when the test is complete. Throws
  // std::runtime_error with the engine's reason when the world stops.
  bool advance(std::int64_t max_steps);

  // Every slip of one setting lowers and sinks the same wheel into the same bed: nothing
  // before the drive depends on the slip, the drive's length, its window, series or
  // snapshots. hold_at_rest() makes advance() stop where the sinkage phase finds the wheel
  // at rest under its load, before the drive starts; at_rest() is then true, and save() holds
  // that state. drive_from_rest() starts the drive from it: on this test, or on one restored
  // from such a state with another slip's spec, which goes on to the same bits as a test of
  // that slip that never stopped. Throws std::logic_error when the test is not at rest.
  void hold_at_rest() { hold_at_rest_ = true; }
  bool at_rest() const { return at_rest_; }
  void drive_from_rest();
  WheelPhase phase() const { return phase_; }
  // Progress through the whole test, 0-1 (the sinkage phase counted by its time limit).
  double progress() const;
  // Where the drive's share of progress() begins: it runs from here to 1 over the drive steps.
  static constexpr double kDriveProgressStart = 0.3;
  const WheelResult& result() const { return result_; }
  const World& world() const { return world_; }
  int wheel_body() const { return wheel_; }

 private:
  WheelSample sample() const;
  void start_drive();
  void take_snapshot();
  bool contacts_read_after(std::int64_t step) const;  // a drive step whose contacts are read
  void freeze_far_field();
  double frozen_sum_ = 0;  // the frozen share of the grains, summed over the freezing rounds
  std::int64_t frozen_rounds_ = 0;
  void finish();

  WheelTestSpec spec_;
  World world_;
  std::shared_ptr<const class ChargeForces> charge_;  // when the grain-grain repulsion follows the grains
  int wheel_ = -1;
  WheelPhase phase_ = WheelPhase::lower;
  double load_per_m_ = 0;    // N/m
  double omega_ = 0;         // rad/s, signed (negative: rolling toward +x)
  double rim_radius_ = 0;    // m
  double surface_ = 0;       // m
  std::int64_t step_in_phase_ = 0;
  std::int64_t drive_steps_ = 0;
  double drive_t0_ = 0;
  // Sinkage-phase block means.
  double block_fy_ = 0, block_vy_ = 0;
  std::int64_t block_n_ = 0, block_len_ = 1;
  // Drive-phase samples inside the window, every step.
  std::vector<double> w_dp_, w_fz_, w_t_, w_z_, w_zl_, w_tp_, w_slip_, w_ov_;
  double grain_d50_ = 0, grain_density_ = 0;  // m, kg/m^3 (scaled) for the inertial number
  std::size_t next_snapshot_ = 0;
  std::int64_t series_every_ = 1;
  double e0_work_ = 0, e0_dissipated_ = 0, e0_residual_ = 0;  // the world's energy books after the drive's first step
  bool hold_at_rest_ = false, at_rest_ = false;  // not saved: the caller knows a state it kept at rest
  WheelResult result_;
};

// Runs the whole test. progress(phase, fraction) now and then.
WheelResult run_wheel_test(const WheelTestSpec& spec, const Bed& bed, const BedSpec& bed_spec, Executor* ex = nullptr,
                           const std::function<void(const char*, double)>& progress = {});

}  // namespace dem::scenes
