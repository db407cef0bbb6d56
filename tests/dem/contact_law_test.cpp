// The contact law through prescribed kinematics: alone (the stateless functions) and inside
// the world (a disk moved against a wall and against another disk at set velocities).
#include <gtest/gtest.h>

#include <cmath>

#include "dem/contact_law.hpp"
#include "dem/scenes/validation.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

TEST(ContactLaw, NormalForceIsSpringPlusDashpotClippedAtZero) {
  EXPECT_DOUBLE_EQ(normal_force(5e7, 10.0, 1e-6, 0.0), 50.0);
  EXPECT_DOUBLE_EQ(normal_force(5e7, 10.0, 1e-6, 2.0), 70.0);
  // Separating fast: the dashpot would pull; the link carries no tension.
  EXPECT_EQ(normal_force(5e7, 10.0, 1e-6, -6.0), 0.0);
}

TEST(ContactLaw, TangentialSpringAccumulatesAndCapsAtCoulomb) {
  const double ks = 5e7, dt = 1e-6, vs = 0.01, mu = 0.18, fn = 10.0;
  double spring = 0;
  int steps_to_slide = 0;
  for (int k = 1; k <= 100; ++k) {
    const TangentialForce t = tangential_force(ks, 0.0, mu, fn, spring, vs, dt);
    spring = t.spring;
    if (!t.sliding) {
      EXPECT_NEAR(t.force, -ks * vs * dt * k, 1e-9);  // F = -ks * displacement
    } else {
      EXPECT_DOUBLE_EQ(t.force, -mu * fn);  // full slide: exactly mu Fn against the motion
      EXPECT_DOUBLE_EQ(t.spring, -mu * fn);
      if (!steps_to_slide) steps_to_slide = k;
    }
  }
  // The spring reaches mu Fn = 1.8 N/m after 1.8 / (ks vs dt) = 3.6 steps.
  EXPECT_EQ(steps_to_slide, 4);
  // Reversing the motion unloads the spring elastically from the cap.
  const TangentialForce back = tangential_force(ks, 0.0, mu, fn, spring, -vs, dt);
  EXPECT_FALSE(back.sliding);
  EXPECT_NEAR(back.force, -mu * fn + ks * vs * dt, 1e-12);
}

TEST(ContactLaw, DashpotDoesNotAccumulateInHistory) {
  const TangentialForce t = tangential_force(5e7, 3.0, 1.0, 1e3, 0.0, 0.01, 1e-6);
  EXPECT_NEAR(t.force, -5e7 * 0.01 * 1e-6 - 3.0 * 0.01, 1e-12);
  EXPECT_NEAR(t.spring, -5e7 * 0.01 * 1e-6, 1e-12);
}

TEST(ContactLaw, RollingResistanceCapsAtMobilisationTorque) {
  PairParams p;
  p.kn = 5e7;
  p.rolling_friction = 0.1;
  p.rolling_stiffness_coeff = 2.25;
  p.rolling = RollingModel::elastic_plastic;
  const double rr = 0.5e-3, fn = 2.0, cap = 0.1 * rr * fn;
  double spring = 0;
  for (int k = 0; k < 100000; ++k) spring = rolling_torque(p, rr, fn, spring, 1.0, 1e-6).spring;
  EXPECT_DOUBLE_EQ(spring, -cap);
  p.rolling = RollingModel::constant;
  EXPECT_DOUBLE_EQ(rolling_torque(p, rr, fn, 0, 2.0, 1e-6).torque, -cap);
  EXPECT_DOUBLE_EQ(rolling_torque(p, rr, fn, 0, -2.0, 1e-6).torque, cap);
}

TEST(ContactLaw, ClosedFormsOfTheLinearDashpot) {
  // Textbook value for zeta = 0.7 (PAPER.md Table 2) and the no-tension one, computed by hand
  // from omega_d t_c = pi - atan(2 zeta sqrt(1-zeta^2) / (1 - 2 zeta^2)).
  EXPECT_NEAR(closed_form::restitution_unclipped(0.7), 0.04598, 1e-5);
  EXPECT_NEAR(closed_form::restitution_clipped(0.7), 0.21028, 1e-5);
  EXPECT_DOUBLE_EQ(closed_form::restitution_clipped(0.0), 1.0);
  EXPECT_NEAR(closed_form::contact_time_clipped(0.0, 2.0), M_PI / 2.0, 1e-15);
  // Above 1/sqrt(2) the force vanishes before a quarter period of the damped sine.
  EXPECT_LT(closed_form::contact_time_clipped(0.9, 1.0) * std::sqrt(1 - 0.81), M_PI / 2);
}

// A disk of radius R moved at prescribed velocities against a fixed horizontal wall.
struct WallRig {
  explicit WallRig(double mu) {
    MaterialDef g = scenes::table2_material();
    g.friction = mu;
    g.damping_ratio = g.damping_ratio_t = 0.7;  // inactive: both sides are prescribed
    MaterialTable m;
    m.add(g);
    g.boundary = true;
    m.add(g);
    WorldDef def;
    def.gx = def.gy = 0;
    def.xmin = def.ymin = -0.01;
    def.xmax = def.ymax = 0.01;
    def.dt = 1e-6;
    world = std::make_unique<World>(def, m);
    world->add_wall(-0.005, 0, 0.005, 0, 1);
    BodyDef d;
    d.disks.push_back({0, R, R, 0});
    d.fix = kFixAll;
    disk = world->add_body(d);
  }
  double overlap() const { return R - world->body_y()[disk]; }
  static constexpr double R = 0.5e-3;
  std::unique_ptr<World> world;
  int disk = -1;
};

TEST(ContactLaw, LoadingAndUnloadingPathInTheWorld) {
  WallRig rig(0.18);
  const double kn = 5e7, v = 1e-3;  // m/s
  rig.world->set_velocity(rig.disk, 0, -v, 0);
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(rig.world->step().ok());
    EXPECT_NEAR(rig.world->body_fy()[rig.disk], kn * rig.overlap(), 1e-9 * kn * 1e-7);
  }
  const double peak = rig.world->body_fy()[rig.disk];
  EXPECT_GT(peak, 0);
  rig.world->set_velocity(rig.disk, 0, v, 0);
  for (int k = 0; k < 150; ++k) {
    ASSERT_TRUE(rig.world->step().ok());
    const double u = rig.overlap();
    EXPECT_NEAR(rig.world->body_fy()[rig.disk], u > 0 ? kn * u : 0.0, 1e-9 * kn * 1e-7);
  }
  EXPECT_EQ(rig.world->body_fy()[rig.disk], 0.0);
}

TEST(ContactLaw, FullSlideReachesMuFnInTheWorld) {
  const double mu = 0.18, kn = 5e7, ks = 5e7, v = 1e-3;
  WallRig rig(mu);
  rig.world->set_velocity(rig.disk, 0, -v, 0);
  rig.world->run(50);  // 50 nm of overlap
  rig.world->set_velocity(rig.disk, v, 0, 0);
  const double fn = kn * rig.overlap();
  bool slid = false;
  for (int k = 1; k <= 200; ++k) {
    ASSERT_TRUE(rig.world->step().ok());
    const double ft = rig.world->body_fx()[rig.disk];
    const double elastic = -ks * v * 1e-6 * k;
    if (std::fabs(elastic) < mu * fn) {
      EXPECT_NEAR(ft, elastic, 1e-9 * mu * fn);
    } else {
      EXPECT_NEAR(ft, -mu * fn, 1e-9 * mu * fn);
      slid = true;
    }
  }
  EXPECT_TRUE(slid);
  EXPECT_NEAR(rig.world->body_fy()[rig.disk], fn, 1e-9 * fn);
  // The contact point sits R - u/2 below the centre: T = (p - X) x F = (R - u/2) F_x.
  EXPECT_NEAR(rig.world->body_torque()[rig.disk], (WallRig::R - 0.5 * rig.overlap()) * rig.world->body_fx()[rig.disk],
              1e-12);
}

TEST(ContactLaw, ForceRotatesWithThePair) {
  // Two disks pressed together and sheared, then the pair is rotated rigidly about the first
  // disk's centre by 90 degrees: the force on the second disk must rotate with it.
  MaterialDef g = scenes::table2_material();
  g.friction = 0.5;
  MaterialTable m;
  m.add(g);
  WorldDef def;
  def.gx = def.gy = 0;
  def.xmin = def.ymin = -0.01;
  def.xmax = def.ymax = 0.01;
  def.dt = 1e-7;
  World w(def, m);
  const double R = 0.5e-3, u = 1e-6;
  BodyDef a;
  a.disks.push_back({0, 0, R, 0});
  a.fix = kFixAll;
  BodyDef b = a;
  b.disks[0].x = 2 * R - u;
  const int ia = w.add_body(a), ib = w.add_body(b);
  w.set_velocity(ib, 0, 1e-2, 0);  // shear along +y by 0.3 um
  w.run(300);
  const double d0 = std::hypot(w.body_x()[ib], w.body_y()[ib]);
  const double fx0 = w.body_fx()[ib], fy0 = w.body_fy()[ib];
  const double ang0 = std::atan2(w.body_y()[ib], w.body_x()[ib]);
  ASSERT_GT(std::fabs(fy0), 0.01 * std::fabs(fx0));  // a real tangential part
  const double omega = 1000.0;                          // rad/s
  const int steps = static_cast<int>(std::lround((M_PI / 2) / (omega * def.dt)));
  for (int k = 0; k < steps; ++k) {
    const double x = w.body_x()[ib], y = w.body_y()[ib], r = std::hypot(x, y);
    // Rigid rotation, with the radius held exactly (the orbit would otherwise drift by O(dt)).
    const double corr = (d0 - r) / def.dt;
    w.set_velocity(ib, -omega * y + corr * x / r, omega * x + corr * y / r, omega);
    w.set_velocity(ia, 0, 0, omega);
    ASSERT_TRUE(w.step().ok());
  }
  const double turned = std::atan2(w.body_y()[ib], w.body_x()[ib]) - ang0;
  const double c = std::cos(turned), s = std::sin(turned);
  const double scale = std::hypot(fx0, fy0);
  EXPECT_NEAR(turned, M_PI / 2, 1e-3);
  // The held radius wanders by O((omega dt)^2 d) = 1e-11 m a step against u = 1e-6 m.
  EXPECT_NEAR(w.body_fx()[ib], c * fx0 - s * fy0, 1e-4 * scale);
  EXPECT_NEAR(w.body_fy()[ib], s * fx0 + c * fy0, 1e-4 * scale);
}

}  // namespace
}  // namespace dem
