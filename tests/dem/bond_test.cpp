// Bonds between bodies and their substeps (World::add_bond): the bonded pair against the
// closed form of the damped oscillator, energy, contact exclusion, threads and checkpoints.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/scenes/packing.hpp"
#include "dem/world.hpp"
#include "runner/tbb_executor.hpp"

namespace dem {
namespace {

constexpr double kR = 1e-3, kRho = 100, kBond = 1e10;  // PAPER.md Table 1's membrane disk and bond

MaterialTable membrane_material() {
  MaterialDef m;
  m.name = "membrane";
  m.density = kRho;
  m.kn = m.ks = 1e6;
  m.friction = 0.2;
  MaterialTable t;
  t.add(m);
  m.boundary = true;
  t.add(m);
  return t;
}

WorldDef no_gravity(double dt = 0, double bond_safety = 0.3) {
  WorldDef d;
  d.bond_safety = bond_safety;
  d.gx = d.gy = 0;
  d.xmin = d.ymin = -0.1;
  d.xmax = d.ymax = 0.1;
  d.dt = dt;
  return d;
}

// Two disks Rb apart (overlapping by half: bonded, they do not touch) moving apart at v.
struct Pair {
  World w;
  double m, omega0;
};
Pair bonded_pair(double zeta, double v, double dt = 0, double bond_safety = 0.3) {
  World w(no_gravity(dt, bond_safety), membrane_material());
  BodyDef a, b;
  a.disks.push_back({0, 0, kR, 0});
  b.disks.push_back({kR, 0, kR, 0});
  a.vx = -0.5 * v;
  b.vx = 0.5 * v;
  w.add_body(a);
  w.add_body(b);
  w.add_bond(0, 1, kBond, zeta);
  const double m = kRho * M_PI * kR * kR;
  return {std::move(w), m, std::sqrt(kBond / (0.5 * m))};
}

// x(t) = v / omega_d exp(-zeta omega0 t) sin(omega_d t): the stretch of a damped oscillator
// started at rest length with stretch rate v.
double stretch_exact(double v, double zeta, double omega0, double t) {
  const double wd = omega0 * std::sqrt(1 - zeta * zeta);
  return v / wd * std::exp(-zeta * omega0 * t) * std::sin(wd * t);
}

double stretch(const World& w) { return w.body_x()[1] - w.body_x()[0] - kR; }

// Steps to t_end, tracking the largest gap to the closed form relative to the amplitude.
double worst_gap(Pair& p, double v, double zeta, double t_end) {
  double worst = 0;
  while (p.w.time() < t_end) {
    EXPECT_TRUE(p.w.step().ok()) << p.w.status().message;
    worst = std::max(worst, std::fabs(stretch(p.w) - stretch_exact(v, zeta, p.omega0, p.w.time())));
  }
  return worst / (v / p.omega0);
}

TEST(Bond, UndampedPairFollowsTheHarmonicOscillatorInOneStepPerSubstep) {
  // A main step short enough for the bond: no substeps, plain velocity Verlet, whose phase
  // error after n periods is about 2 pi n (omega dt)^2 / 24.
  const double v = 0.01;
  Pair p = bonded_pair(0.0, v, 0.0);
  const double period = 2 * M_PI / p.omega0;
  p = bonded_pair(0.0, v, period / 200);
  p.w.prepare();
  EXPECT_EQ(p.w.substeps(), 1);
  EXPECT_LT(worst_gap(p, v, 0.0, 3 * period), 3 * 2 * M_PI * std::pow(2 * M_PI / 200, 2) / 24 + 1e-3);
}

TEST(Bond, SubstepsCarryTheBondThroughALongStep) {
  // The main step the contacts allow holds periods of the bond: it is stepped in substeps
  // (omega x substep = 2 bond_safety at most, less with a dashpot), and the pair follows the
  // closed form, damped and undamped, to Verlet's phase error 2 pi (omega ds)^2 / 24 a period.
  for (double zeta : {0.0, 0.3}) {
    const double v = 0.01;
    Pair p = bonded_pair(zeta, v, 0.0, 0.025);
    p.w.prepare();
    const double period = 2 * M_PI / p.omega0;
    EXPECT_GT(p.w.dt(), period);
    EXPECT_GT(p.w.substeps(), 20);
    EXPECT_LE(p.w.dt() / p.w.substeps() * p.omega0, 0.05);
    EXPECT_LT(worst_gap(p, v, zeta, 10 * period), 0.02) << "zeta " << zeta;
  }
}

TEST(Bond, UndampedBondKeepsItsEnergyAndTheDampedOneLosesItToTheDashpot) {
  const double v = 0.01;
  Pair p = bonded_pair(0.0, v);
  const double e0 = 0.5 * p.m * v * v / 2;  // two bodies at v/2
  ASSERT_TRUE(p.w.run(20).ok());
  const Energy& e = p.w.energy();
  // Verlet's energy error stays bounded, of order (omega ds)^2 / 8 (omega ds = 0.6 here).
  EXPECT_NEAR(e.kinetic_translational + e.elastic, e0, 0.06 * e0);
  EXPECT_NEAR(p.w.energy_residual(), 0.0, 0.06 * e0);
  Pair d = bonded_pair(0.5, v);
  ASSERT_TRUE(d.w.run(20).ok());
  EXPECT_LT(d.w.energy().mechanical(), 1e-6 * e0);  // hundreds of periods at zeta 0.5
  EXPECT_NEAR(d.w.energy().dissipated_damping, e0, 0.02 * e0);
}

TEST(Bond, BondedAndExcludedBodiesMakeNoContact) {
  Pair p = bonded_pair(0.0, 0.0);
  ASSERT_TRUE(p.w.run(50).ok());
  EXPECT_EQ(p.w.counters().touching, 0);
  EXPECT_TRUE(p.w.neighbour_pairs().empty());
  EXPECT_TRUE(p.w.brute_force_pairs().empty());
  EXPECT_EQ(p.w.body_vx()[0], 0.0);
  // A disk resting half inside a wall it is excluded from feels nothing; another one does.
  World w(no_gravity(), membrane_material());
  BodyDef a, b;
  a.disks.push_back({0, 0.5 * kR, kR, 0});
  b.disks.push_back({0.01, 0.5 * kR, kR, 0});
  w.add_body(a);
  w.add_body(b);
  const int wall = w.add_wall(-0.02, 0, 0.02, 0, 1);
  w.exclude_contact(0, wall);
  ASSERT_TRUE(w.run(20).ok());
  EXPECT_EQ(w.body_vy()[0], 0.0);
  EXPECT_GT(w.body_vy()[1], 0.0);
}

TEST(Bond, BadBondsAreRefusedByName) {
  World w(no_gravity(), membrane_material());
  BodyDef a;
  a.disks.push_back({0, 0, kR, 0});
  w.add_body(a);
  EXPECT_THROW(w.add_bond(0, 0, kBond, 0), std::invalid_argument);
  EXPECT_THROW(w.add_bond(0, 3, kBond, 0), std::invalid_argument);
  w.add_body(a);  // the same place: a bond needs a length
  EXPECT_THROW(w.add_bond(0, 1, kBond, 0), std::invalid_argument);
  try {
    w.add_bond(0, 1, -1, 0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bond stiffness"), std::string::npos) << e.what();
  }
}

// A chain of bonded disks dropped onto a small packed bed: threads and checkpoints.
std::vector<std::uint8_t> chain_on_bed() {
  scenes::DenseBedSpec spec;
  spec.elements = 600;
  spec.growth_steps = 800;
  spec.settle_steps = 200;
  World w = scenes::make_dense_bed(spec);
  const int mat = w.add_material(membrane_material().material(0));
  int prev = -1;
  for (int k = 0; k < 30; ++k) {
    BodyDef d;
    d.disks.push_back({0.002 + k * 0.5e-3, 0.03, 0.5e-3, mat});
    const int id = w.add_body(d);
    if (prev >= 0) w.add_bond(prev, id, kBond, 0.7);
    prev = id;
  }
  return w.save();
}

TEST(Bond, ChainIsBitIdenticalForAnyThreadCountAndAfterAResume) {
  const std::vector<std::uint8_t> start = chain_on_bed();
  std::uint64_t reference = 0;
  for (int threads : {1, 2, 4}) {
    World w = World::load(start);
    runner::TbbExecutor ex(threads);
    w.set_executor(&ex);
    ASSERT_TRUE(w.run(4000).ok()) << w.status().message;
    EXPECT_GT(w.substeps(), 1);
    if (threads == 1) reference = w.state_hash();
    EXPECT_EQ(w.state_hash(), reference) << threads << " threads";
  }
  World straight = World::load(start);
  ASSERT_TRUE(straight.run(2000).ok());
  World resumed = World::load(straight.save());
  ASSERT_TRUE(straight.run(2000).ok());
  ASSERT_TRUE(resumed.run(2000).ok());
  EXPECT_EQ(resumed.state_hash(), straight.state_hash());
  EXPECT_EQ(resumed.state_hash(), reference);
  // The chain is intact: no bond stretched by more than a part in a thousand of its length.
  for (double s : resumed.bond_strains()) EXPECT_LT(std::fabs(s), 1e-3);
}

// A chain of 20 bonded membrane disks (PAPER.md Table 1) pushed up and down in turn, as grains
// push a biaxial test's membrane, by +-F on alternate disks and a small f more on every one.
// Under local damping on every axis each disk's brake is alpha |F| dt / m, far above the chain's
// net push, so the chain stays where it is and carries the load 20 f that nothing holds. Left
// out of the vertical damping (damp_local's free_y_from), it takes up the speed 20 f t / M of
// a free body, to the rounding of the bonds' substeps.
TEST(Bond, LocalDampingLeftOffAChainsVerticalSpeedLetsItMoveAsOneBody) {
  const int n = 20;
  const double F = 1.0, f = 1e-3;  // N/m
  const auto chain = [&](World& w) {
    std::vector<int> ids;
    for (int k = 0; k < n; ++k) {
      BodyDef d;
      d.disks.push_back({0, k * kR, kR, 0});
      ids.push_back(w.add_body(d));
      if (k > 0) w.add_bond(ids[k - 1], ids[k], kBond, 0.7);
    }
    std::vector<double> fx(n, 0.0), fy(n);
    for (int k = 0; k < n; ++k) fy[k] = (k % 2 ? -F : F) + f;
    w.set_body_forces(fx, fy);
    return ids;
  };
  const int steps = 4000;
  double speed[2], mass = 0;
  WorldDef def = no_gravity();
  def.check_energy = false;  // from rest the guard's scale (kinetic + elastic) is next to nothing
  for (const int free_y : {0, 1}) {
    World w(def, membrane_material());
    const std::vector<int> ids = chain(w);
    for (int s = 0; s < steps; ++s) {
      ASSERT_TRUE(w.step().ok()) << w.status().message;
      w.damp_local(0.7, free_y ? ids.front() : -1);
    }
    double p = 0;
    mass = 0;
    for (int b : ids) p += w.body_mass()[b] * w.body_vy()[b], mass += w.body_mass()[b];
    speed[free_y] = p / mass;
    if (free_y) {
      EXPECT_NEAR(speed[1], n * f * (steps * w.dt()) / mass, 1e-3 * n * f * (steps * w.dt()) / mass);
    }
  }
  EXPECT_LT(std::fabs(speed[0]), 0.01 * speed[1]);  // braked, the chain hardly moves
  World w(no_gravity(), membrane_material());
  chain(w);
  EXPECT_THROW(w.damp_local(0.7, n + 1), std::invalid_argument);
}

}  // namespace
}  // namespace dem
