// The single-wheel test on a small, coarse bed (grains x 6, stiffness x 0.1, wheel x 10 speed):
// phases, kinematics, equilibrium, trends with slip and gravity, wheel geometry, charging.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <memory>
#include <map>

#include "dem/electrostatics.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/scenes/charging.hpp"
#include "dem/scenes/wheel.hpp"
#include "runner/tbb_executor.hpp"

namespace dem::scenes {
namespace {

WheelTestSpec small_test(double slip) {
  WheelTestSpec t;
  t.slip = slip;
  t.speed_scale = 10;
  t.travel = 0.12;  // the last half averages over 1.6 lug spacings
  t.wheel.material.kn = t.wheel.material.ks = 5e6;
  return t;
}

BedSpec small_bed(double gravity) {
  BedSpec b;
  b.size_scale = 6;
  b.depth = 0.04;
  b.length = required_bed_length(small_test(0));
  b.headroom = 2 * small_test(0).wheel.outer_radius() + 0.02;
  b.grain.kn = b.grain.ks = b.wall.kn = b.wall.ks = 5e6;
  b.gravity = gravity;
  return b;
}

const Bed& bed_at(double gravity) {
  static std::map<double, Bed> beds;
  auto it = beds.find(gravity);
  if (it == beds.end()) {
    runner::TbbExecutor ex(2);
    it = beds.emplace(gravity, generate_bed(small_bed(gravity), &ex)).first;
  }
  return it->second;
}

WheelResult run(const WheelTestSpec& t, double gravity) {
  runner::TbbExecutor ex(2);
  return run_wheel_test(t, bed_at(gravity), small_bed(gravity), &ex);
}

TEST(Wheel, StaticSinkageCarriesTheLoadAndDriveKinematicsAreExact) {
  ASSERT_TRUE(bed_at(9.81).stats.settled);
  WheelTestSpec t = small_test(1.0);
  t.travel = 0.01;
  const WheelResult r = run(t, 9.81);
  EXPECT_NEAR(r.load, 11.8 * 9.81, 1e-9);
  // The sinkage phase ends when the vertical contact force carries W g within 1 %.
  EXPECT_NEAR(r.static_vertical, r.load, 0.01 * r.load);
  EXPECT_GT(r.static_lug_sinkage, 0.0);
  // i = 1: spinning in place, the centre does not move forward at all.
  EXPECT_EQ(r.forward_speed, 0.0);
  ASSERT_GE(r.series.size(), 2u);
  for (const WheelSample& s : r.series) EXPECT_EQ(s.x, r.series.front().x);
  EXPECT_DOUBLE_EQ(r.slip, 1.0);
  // i = 0: the rim speed is the forward speed, and the measured slip is zero.
  WheelTestSpec t0 = small_test(0.0);
  t0.travel = 0.01;
  const WheelResult r0 = run(t0, 9.81);
  EXPECT_DOUBLE_EQ(r0.forward_speed, r0.rim_speed);
  EXPECT_NEAR(r0.slip, 0.0, 1e-12);
  EXPECT_NEAR(r0.series.back().x - r0.series.front().x, t0.travel, 0.02 * t0.travel);
}

// Stopped twice (while sinking, and mid-drive), saved, restored on another thread count and
// run on: every figure and every series sample equals the uninterrupted run's, bit for bit.
TEST(Wheel, CheckpointResumesToTheSameBits) {
  WheelTestSpec t = small_test(0.3);
  t.travel = 0.02;
  const WheelResult whole = run(t, 9.81);
  runner::TbbExecutor one(1), two(2);
  auto test = std::make_unique<WheelTest>(t, bed_at(9.81), small_bed(9.81), &two);
  while (test->phase() != WheelPhase::sink) test->advance(1);
  test->advance(50);
  std::vector<std::uint8_t> bytes = test->save();
  test = std::make_unique<WheelTest>(t, small_bed(9.81), bytes, &one);
  EXPECT_EQ(test->phase(), WheelPhase::sink);
  while (test->phase() != WheelPhase::drive) test->advance(100);
  test->advance(static_cast<std::int64_t>(0.5 * whole.drive_steps));
  bytes = test->save();
  test = std::make_unique<WheelTest>(t, small_bed(9.81), bytes, &two);
  while (!test->advance(1000)) {
  }
  const WheelResult& r = test->result();
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drawbar_pull.mean), std::bit_cast<std::uint64_t>(whole.drawbar_pull.mean));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.torque.se), std::bit_cast<std::uint64_t>(whole.torque.se));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.static_sinkage), std::bit_cast<std::uint64_t>(whole.static_sinkage));
  EXPECT_EQ(r.sink_steps, whole.sink_steps);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drive_energy_balance), std::bit_cast<std::uint64_t>(whole.drive_energy_balance));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drive_work), std::bit_cast<std::uint64_t>(whole.drive_work));
  ASSERT_EQ(r.series.size(), whole.series.size());
  EXPECT_EQ(std::memcmp(r.series.data(), whole.series.data(), r.series.size() * sizeof(WheelSample)), 0);
  ASSERT_EQ(r.snapshots.size(), whole.snapshots.size());
  EXPECT_EQ(r.snapshots.back().x, whole.snapshots.back().x);
  EXPECT_EQ(r.snapshots.back().cfy, whole.snapshots.back().cfy);
  // Damaged bytes are refused, not run.
  bytes.resize(bytes.size() / 2);
  EXPECT_THROW(WheelTest(t, small_bed(9.81), bytes, &one), std::runtime_error);
}

// Far-field freezing: the grains away from the wheel are frozen while it drives, the energy
// books still close, and a run stopped mid-drive and resumed on another thread count gives the
// uninterrupted run's figures bit for bit (the frozen grains are part of the saved world).
TEST(Wheel, FarFieldFreezingKeepsTheBooksAndResumesToTheSameBits) {
  WheelTestSpec t = small_test(0.3);
  t.travel = 0.02;
  t.freeze_radius = 1.5;
  runner::TbbExecutor one(1), two(2);
  WheelTest whole(t, bed_at(9.81), small_bed(9.81), &two);
  while (whole.phase() != WheelPhase::drive) whole.advance(100);
  whole.advance(2 * kFreezeEvery + 7);  // between two freezing rounds
  const std::vector<std::uint8_t> bytes = whole.save();
  while (!whole.advance(1000)) {
  }
  const WheelResult& w = whole.result();
  EXPECT_GT(w.frozen_share, 0.2);  // measured: 0.46
  EXPECT_LT(std::fabs(w.drive_energy_balance), 0.05);
  WheelTest resumed(t, small_bed(9.81), bytes, &one);
  while (!resumed.advance(1000)) {
  }
  const WheelResult& r = resumed.result();
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drawbar_pull.mean), std::bit_cast<std::uint64_t>(w.drawbar_pull.mean));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.frozen_share), std::bit_cast<std::uint64_t>(w.frozen_share));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drive_energy_balance), std::bit_cast<std::uint64_t>(w.drive_energy_balance));
  t.freeze_radius = 1.2;
  EXPECT_THROW(validate(t), std::invalid_argument);
}

// One wheel sunk at rest serves every slip: held there, saved, restored with another slip's
// spec (and another series length) and driven, it gives that slip's uninterrupted run bit for bit.
TEST(Wheel, AWheelAtRestStartsAnySlipsDriveToTheSameBits) {
  WheelTestSpec a = small_test(0.1), b = small_test(0.6);
  a.travel = b.travel = 0.02;
  b.series_points = 37;
  const WheelResult whole = run(b, 9.81);
  runner::TbbExecutor two(2);
  WheelTest held(a, bed_at(9.81), small_bed(9.81), &two);
  held.hold_at_rest();
  EXPECT_THROW(held.drive_from_rest(), std::logic_error);  // lowering: not at rest yet
  while (!held.at_rest()) ASSERT_FALSE(held.advance(1000));
  EXPECT_EQ(held.phase(), WheelPhase::sink);
  const std::vector<std::uint8_t> rest = held.save();
  EXPECT_FALSE(held.advance(1000));  // still held
  WheelTest test(b, small_bed(9.81), rest, &two);
  test.drive_from_rest();
  while (!test.advance(1000)) {
  }
  const WheelResult& r = test.result();
  EXPECT_EQ(r.lower_steps, whole.lower_steps);
  EXPECT_EQ(r.sink_steps, whole.sink_steps);
  EXPECT_EQ(r.drive_steps, whole.drive_steps);
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.static_sinkage), std::bit_cast<std::uint64_t>(whole.static_sinkage));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drawbar_pull.mean), std::bit_cast<std::uint64_t>(whole.drawbar_pull.mean));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.slip), std::bit_cast<std::uint64_t>(whole.slip));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.drive_energy_balance), std::bit_cast<std::uint64_t>(whole.drive_energy_balance));
  ASSERT_EQ(r.series.size(), whole.series.size());
  EXPECT_EQ(std::memcmp(r.series.data(), whole.series.data(), r.series.size() * sizeof(WheelSample)), 0);
  // (The held test driving on itself is what regolith run does for a setting's first job:
  // Store.QueueRunStopKillResumeToTheSameBits compares stores that reused differently.)
}

TEST(Wheel, DrawbarPullGrowsWithSlip) {
  WheelTestSpec lo = small_test(0.1), hi = small_test(0.6);
  lo.speed_scale = hi.speed_scale = 4;  // lugs hitting soft grains at 10x speed overlap them too far
  const WheelResult low = run(lo, 9.81);
  const WheelResult high = run(hi, 9.81);
  // On this coarse bed (grains 3-12 mm against 25 mm lugs) the window holds under two lug
  // passes and the difference is about one standard error: the trend, not its size, is tested.
  EXPECT_GT(high.drawbar_pull.mean, low.drawbar_pull.mean)
      << "DP at i = 0.1: " << low.drawbar_pull.mean << " +- " << low.drawbar_pull.se << " N, at i = 0.6: "
      << high.drawbar_pull.mean << " +- " << high.drawbar_pull.se << " N";
  EXPECT_GT(high.torque.mean, 0.0);
  // The drive's energy books close: the change of mechanical energy plus what the dashpots and
  // sliding took equals the work of the prescribed motion, to the integrator's bookkeeping
  // error (dissipation is booked at half-step velocities: O(dt / t_contact), under 1 % here).
  for (const WheelResult* r : {&low, &high}) {
    EXPECT_GT(r->drive_work, 0.0);
    EXPECT_GT(r->drive_dissipated, 0.0);
    EXPECT_LT(std::fabs(r->drive_energy_balance), 0.02) << "work " << r->drive_work << " J, dissipated " << r->drive_dissipated << " J";
  }
  EXPECT_GT(high.drive_work, low.drive_work);  // more slip, more work for the same travel
  // The work is that of the drive: torque times spin less drawbar pull times forward speed,
  // integrated over the stored series (400 samples of a fluctuating force: to a few per cent).
  for (const auto& [r, spec] : {std::pair{&low, &lo}, std::pair{&high, &hi}}) {
    const double omega = r->rim_speed / (0.5 * spec->wheel.diameter), v = r->forward_speed;
    double w = 0;
    for (std::size_t k = 1; k < r->series.size(); ++k) {
      const WheelSample &a = r->series[k - 1], &b = r->series[k];
      w += 0.5 * ((a.torque + b.torque) * omega - (a.drawbar_pull + b.drawbar_pull) * v) * (b.t - a.t);
    }
    EXPECT_NEAR(w, r->drive_work, 0.05 * r->drive_work);  // 0.4 % and 1.1 % when written
  }
}

// The same bed, formed at 9.81 m/s^2 as a lab bed would be, tested at Earth gravity and taken
// to lunar gravity: the grains and the wheel weigh 6x less and the contacts give 6x less.
// Frictional grains far stiffer than the load (overlaps ~1e-4 of a radius) have a strength
// that scales with g as the load does, so the static sinkage does not depend on g
// (W / (rho g b D^2) is the same). On this coarse bed the 25 mm lugs go nearly all the way
// in and the rim rests on the heave, so a lug tip's depth is fixed only to the grain it stops
// on: the two sinkages must agree within half a median grain. (A lighter wheel on the same
// soil, load_gravity 1.63 at g 9.81, sinks as far here, 22.2 against 22.7 mm: the paper's
// deeper Earth wheel, 37.8 against 26.0 mm, needs a bed fine and deep enough to fail under
// the rim, which is not a unit test's.)
TEST(Wheel, StaticSinkageOfTheSameBedDoesNotDependOnGravity) {
  WheelTestSpec t = small_test(0.2);
  t.travel = 0.005;
  const WheelResult earth = run(t, 9.81);
  t.gravity = 1.63;
  const WheelResult moon = run(t, 9.81);
  const BedSpec bed = small_bed(9.81);
  const double half_grain = 0.5 * bed.gsd.diameter_at(0.5) * bed.size_scale;
  EXPECT_NEAR(moon.static_lug_sinkage, earth.static_lug_sinkage, half_grain);
  EXPECT_NEAR(moon.static_sinkage, earth.static_sinkage, half_grain);
  EXPECT_GT(earth.static_lug_sinkage, 0.5 * t.wheel.lug_height);
  EXPECT_NEAR(moon.load, 11.8 * 1.63, 1e-9);
  EXPECT_NEAR(moon.static_vertical, moon.load, 0.01 * moon.load);
  EXPECT_GT(moon.resettle_steps, 0);
}

TEST(Wheel, ExactAndClumpGeometryGiveTheSameStaticSinkage) {
  WheelTestSpec t = small_test(0.2);
  t.travel = 0.005;
  const WheelResult exact = run(t, 9.81);
  t.wheel.geometry = WheelGeometry::clump;
  const WheelResult clump = run(t, 9.81);
  EXPECT_NEAR(clump.static_lug_sinkage, exact.static_lug_sinkage, 0.05 * exact.static_lug_sinkage);
}

TEST(Electrostatics, ForceIsEquation11) {
  ChargeSpec c;
  c.scale = 1;
  const double r = 0.5e-3;
  // Q = 4 pi eps0 R (Ec - W)/e, F = Q E cos(theta): 4.4 V on a 0.5 mm grain in 9.9 V/m.
  const double q = 4 * M_PI * 8.854e-12 * r * (10.2 - 5.8);
  EXPECT_NEAR(grain_charge(c, r), q, 1e-12 * q);
  EXPECT_NEAR(electrostatic_force(c, r), q * 9.9, 1e-12 * q * 9.9);
  c.subsolar_angle_deg = 6;
  EXPECT_NEAR(electrostatic_force(c, r), q * 9.9 * std::cos(6 * M_PI / 180), 1e-12 * q * 9.9);
  // PAPER.md: about 1e-6 of the lunar weight of a 0.5 mm grain.
  const double ratio = electrostatic_force(c, r) / spherical_weight(r, 2770, 1.63);
  EXPECT_GT(ratio, 0.5e-6);
  EXPECT_LT(ratio, 2e-6);
}

TEST(Electrostatics, ChargeActsAsABodyForceAndZeroChargeChangesNothing) {
  const Bed& bed = bed_at(9.81);
  World plain = World::load(bed.world);
  World charged = World::load(bed.world);
  ChargeSpec none;  // scale 0
  const auto [zmax, zmean] = apply_charge(charged, Bed::kFirstGrain, none, 2770, 9.81);
  EXPECT_EQ(zmax, 0.0);
  EXPECT_EQ(zmean, 0.0);
  ASSERT_TRUE(plain.run(200).ok());
  ASSERT_TRUE(charged.run(200).ok());
  EXPECT_EQ(plain.state_hash(), charged.state_hash());
  // A charge large enough to matter: the ratio follows Eq. 11 over Eq. 12 grain by grain.
  World strong = World::load(bed.world);
  ChargeSpec big;
  big.scale = 1e6;
  const auto [rmax, rmean] = apply_charge(strong, Bed::kFirstGrain, big, 2770, 9.81);
  EXPECT_GT(rmax, rmean);
  const auto m = strong.body_mass();
  double sum = 0, largest = 0;
  for (std::size_t b = Bed::kFirstGrain; b < m.size(); ++b) {
    const double r = std::sqrt(m[b] / (M_PI * 2770));  // equivalent radius of the plane grain
    const double ratio = electrostatic_force(big, r) / spherical_weight(r, 2770, 9.81);
    sum += ratio;
    largest = std::max(largest, ratio);
  }
  EXPECT_NEAR(rmax, largest, 1e-12 * largest);
  EXPECT_NEAR(rmean, sum / static_cast<double>(m.size() - Bed::kFirstGrain), 1e-12 * rmean);
  // Ratio ~ 1/R^2: the finest grains feel it most.
  EXPECT_GT(rmax, 1.5 * rmean);
}

}  // namespace
}  // namespace dem::scenes

namespace dem::scenes {
namespace {

TEST(Electrostatics, ScreenedRepulsionBetweenTwoGrains) {
  // Unscreened limit: Coulomb's law; screening only weakens it.
  const double q = 1e-12, d = 2e-3;
  const double coulomb = q * q / (4 * M_PI * 8.854e-12 * d * d);
  EXPECT_NEAR(screened_coulomb_force(q, q, d, 1e9), coulomb, 1e-9 * coulomb);
  EXPECT_LT(screened_coulomb_force(q, q, d, 1e-3), coulomb);
  // Two equal grains side by side, no gravity: field force up, repulsion apart, each
  // scaled from the sphere to the slice by model mass over sphere mass.
  MaterialTable mats;
  mats.add(MaterialDef{});
  WorldDef def;
  def.gy = 0;
  World w(def, mats);
  const double r = 0.5e-3;
  for (double x : {0.0, d}) {
    BodyDef b;
    b.disks.push_back({x, 0, r, 0});
    w.add_body(b);
  }
  ChargeSpec c;
  c.scale = 1e3;
  c.coulomb = true;
  const ChargeForces f(w, 0, c, 2770);
  f.apply(w);
  const double qg = grain_charge(c, r), slice = w.body_mass()[0] / spherical_weight(r, 2770, 1.0);
  const double pair = screened_coulomb_force(qg, qg, d, c.debye_length) * slice;
  EXPECT_NEAR(w.body_force_x()[0], -pair, 1e-12 * pair);
  EXPECT_NEAR(w.body_force_x()[1], pair, 1e-12 * pair);
  EXPECT_NEAR(w.body_force_y()[0], qg * c.field * slice, 1e-12 * qg * c.field * slice);
  // Beyond the cutoff (three diameters) the pair force is gone.
  c.cutoff = 0.5 * d;
  const ChargeForces near_only(w, 0, c, 2770);
  near_only.apply(w);
  EXPECT_EQ(w.body_force_x()[0], 0.0);
}

}  // namespace
}  // namespace dem::scenes
