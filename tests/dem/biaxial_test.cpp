// The biaxial test (PAPER.md §2.3): membranes against F/m and against a rigid block, the
// load cell against the bottom platen, and the friction angle against the grain friction.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dem/scenes/biaxial.hpp"

namespace dem::scenes {
namespace {

MaterialTable membrane_table(const MembraneDef& m) {
  MaterialDef d;
  d.name = "membrane";
  d.density = m.density;
  d.kn = m.kn;
  d.ks = m.ks;
  d.friction = m.friction;
  MaterialTable t;
  t.add(d);
  return t;
}

WorldDef open_space() {
  WorldDef d;
  d.gx = d.gy = 0;
  d.xmin = d.ymin = -0.1;
  d.xmax = d.ymax = 0.1;
  return d;
}

TEST(Biaxial, MembranesWithNothingBetweenThemMeetAtTheAccelerationOfEq7) {
  // Table 1: each disk of a membrane is pushed with sigma3 (H0 / n) per metre; with nothing
  // inside, both chains move toward each other at a = F / m, bonds unstretched.
  const MembraneDef def;
  const double sigma3 = 26e3, h = 0.04, s = def.radius;
  const int n = static_cast<int>(h / s);
  World w(open_space(), membrane_table(def));
  const Membrane left = add_membrane(w, -0.01, 0.5 * s, n, s, 1.0, def, 0);
  const Membrane right = add_membrane(w, 0.01, 0.5 * s, n, s, -1.0, def, 0);
  std::vector<double> fx(static_cast<std::size_t>(w.body_count()), 0.0), fy(fx.size(), 0.0);
  confining_forces(w, left, sigma3, 0, h, fx);
  confining_forces(w, right, sigma3, 0, h, fx);
  for (int b : left.bodies) EXPECT_NEAR(fx[static_cast<std::size_t>(b)], sigma3 * s, 1e-9 * sigma3 * s);
  w.set_body_forces(fx, fy);
  w.prepare();
  const double m = def.density * M_PI * def.radius * def.radius;
  const double a = sigma3 * s / m;  // 8.3e4 m/s^2
  const double t_end = 1e-4;        // 0.41 mm each, well before they meet
  while (w.time() < t_end) ASSERT_TRUE(w.step().ok()) << w.status().message;
  const double t = w.time();
  for (std::size_t k = 0; k < left.bodies.size(); k += 7) {
    // Velocity Verlet is exact under a constant force.
    EXPECT_NEAR(w.body_x()[static_cast<std::size_t>(left.bodies[k])] + 0.01, 0.5 * a * t * t, 1e-9);
    EXPECT_NEAR(w.body_x()[static_cast<std::size_t>(right.bodies[k])] - 0.01, -0.5 * a * t * t, 1e-9);
  }
  for (double e : w.bond_strains()) EXPECT_LT(std::fabs(e), 1e-12);
}

TEST(Biaxial, RigidBlockInsideFeelsTheConfiningPressure) {
  // A fixed block W x H between the membranes: at rest, the contact forces on each face sum
  // to sigma3 H, the pressure of Eq. 7, within 2 %.
  const MembraneDef def;
  const double sigma3 = 26e3, h = 0.02, width = 0.01, s = def.radius;
  const int n = static_cast<int>(h / s);
  World w(open_space(), membrane_table(def));
  BodyDef block;
  block.capsules.push_back({0, 0, 0, h, 0, 0});
  block.capsules.push_back({width, 0, width, h, 0, 0});
  block.fix = kFixAll | kNoGravity;
  const int b = w.add_body(block);
  const Membrane left = add_membrane(w, -def.radius - 1e-4, 0.5 * s, n, s, 1.0, def, 0);
  const Membrane right = add_membrane(w, width + def.radius + 1e-4, 0.5 * s, n, s, -1.0, def, 0);
  std::vector<double> fx(static_cast<std::size_t>(w.body_count()), 0.0), fy(fx.size(), 0.0);
  for (int step = 0; step < 20000; ++step) {
    if (step % 10 == 0) {
      confining_forces(w, left, sigma3, 0, h, fx);
      confining_forces(w, right, sigma3, 0, h, fx);
      w.set_body_forces(fx, fy);
    }
    ASSERT_TRUE(w.step().ok()) << w.status().message;
    w.damp_local(0.7);
  }
  double on_left = 0, on_right = 0;
  for (const World::ContactView& c : w.touching_contacts()) {
    if (!c.capsule) continue;
    (c.other == 0 ? on_left : on_right) += c.fx;  // force on the membrane disk
  }
  EXPECT_NEAR(-on_left / h, sigma3, 0.02 * sigma3);
  EXPECT_NEAR(on_right / h, sigma3, 0.02 * sigma3);
  EXPECT_NEAR(w.body_fx()[static_cast<std::size_t>(b)], 0.0, 0.02 * sigma3 * h);
}

// A small sample (about 60 coarse clumps) for the tests that shear: half Table 1's mould at
// four times the grain size, platens as stiff as the grains.
struct Small {
  BiaxialSpec spec;
  BedSpec bed;
};
Small small_sample(double friction, ShapeModel shape, double inertial_number) {
  Small s;
  s.spec.width = 0.5 * 0.0391;
  s.spec.height = 0.5 * 0.080;
  s.spec.platen_kn = 5e7;
  s.spec.inertial_number = inertial_number;
  s.bed.size_scale = 4;
  s.bed.shape_model = shape;
  s.bed.grain.friction = friction;
  s.bed.wall.friction = 0;
  s.bed = biaxial_sample_spec(s.spec, s.bed);
  return s;
}

BiaxialResult shear(const Small& s) { return run_biaxial_test(s.spec, generate_bed(s.bed), s.bed); }

TEST(Biaxial, LoadCellReadsTheBottomPlatensForceOnceQuasiStatic) {
  Small s = small_sample(0.18, ShapeModel::clump, 1e-3);
  s.spec.max_strain = 0.03;
  const BiaxialResult r = shear(s);
  EXPECT_NEAR(r.inertial_number, 1e-3, 1e-9);
  EXPECT_NEAR(r.strain_rate, 1e-3 / (r.d50 * std::sqrt(2770 / s.spec.sigma3)), 1e-9);
  // At rest under sigma3 after consolidating, the two platens carry the same load. (While
  // shearing, the membranes -- held at mid-height -- carry a share by friction that comes and
  // goes: in a sample this small, a tenth or more; BiaxialResult::platen_mismatch reports it.)
  EXPECT_LT(r.consolidation_mismatch, 0.01);
  EXPECT_LT(r.consolidation_error, s.spec.consolidation_tolerance);
  // Consolidated to sigma3: the first sample reads a deviator of nearly zero.
  EXPECT_LT(std::fabs(r.series.front().deviator), 0.05 * s.spec.sigma3);
  EXPECT_GT(r.peak_deviator, 0.0);
}

TEST(Biaxial, FrictionAngleGrowsWithTheGrainFriction) {
  double last = -1;
  for (double mu : {0.0, 0.18, 0.5}) {
    const BiaxialResult r = shear(small_sample(mu, ShapeModel::clump, 1e-2));
    EXPECT_GT(r.friction_angle, last + 5) << "mu " << mu;
    if (mu == 0.0) {
      EXPECT_GT(r.friction_angle, 2.0);  // frictionless clumps still interlock
    }
    last = r.friction_angle;
  }
}

// Table 1's mould at draft grain size (x 4: about 250 grains) without friction, sheared at the
// quasi-static limit I = 1e-3 to 6 % axial strain.
BiaxialResult frictionless(ShapeModel shape) {
  Small s;
  s.spec.platen_kn = 5e7;
  s.spec.inertial_number = 1e-3;
  s.spec.max_strain = 0.06;
  s.spec.sigma3 = 26e3;
  s.bed.size_scale = 4;
  s.bed.shape_model = shape;
  s.bed.grain.friction = 0;
  s.bed.wall.friction = 0;
  s.bed = biaxial_sample_spec(s.spec, s.bed);
  return shear(s);
}

// Frictionless round disks can only slide past each other: what strength the assembly has
// comes from its fabric, about 5-6 deg in the literature for 2D disk packings (measured here:
// 4.5 deg, 240 disks). Frictionless clumps interlock: FrictionAngleGrowsWithTheGrainFriction
// checks theirs (in this mould they reach 10.1 deg, regolith biaxial --friction 0).
TEST(Biaxial, FrictionlessDisksHaveANearZeroFrictionAngle) {
  const BiaxialResult r = frictionless(ShapeModel::disk);
  EXPECT_EQ(r.grains, r.elements);
  EXPECT_GT(r.grains, 200);
  EXPECT_GT(r.friction_angle, 1.0);
  EXPECT_LT(r.friction_angle, 7.0);
}

}  // namespace
}  // namespace dem::scenes
