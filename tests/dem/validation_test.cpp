// The validation scenes against their closed forms, with tolerances from the method.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/contact_law.hpp"
#include "dem/scenes/validation.hpp"
#include "runner/tbb_executor.hpp"

namespace dem::scenes {
namespace {

TEST(Validation, NormalImpactMatchesTheNoTensionClosedForm) {
  for (bool wall : {false, true})
    for (double zeta : {0.0, 0.1, 0.3, 0.7}) {
      const ImpactResult r = normal_impact(zeta, wall, 200);
      // First order in dt/t_c for damped contacts: 200 steps per contact keep e within 1 %;
      // the contact time is counted in whole steps, so within 2 steps.
      EXPECT_NEAR(r.restitution, r.expected_restitution, 0.01 * r.expected_restitution + 1e-6)
          << "zeta " << zeta << " wall " << wall;
      EXPECT_NEAR(r.contact_time, r.expected_contact_time, 2 * r.dt) << "zeta " << zeta << " wall " << wall;
      if (zeta == 0.7) {
        // The clip matters: the textbook e = 0.046 is far from what the law gives.
        EXPECT_GT(r.restitution, 4 * r.textbook_restitution);
      }
    }
}

TEST(Validation, ImpactErrorShrinksWithTheStep) {
  const double coarse = std::fabs(normal_impact(0.3, false, 25).restitution - closed_form::restitution_clipped(0.3));
  const double fine = std::fabs(normal_impact(0.3, false, 400).restitution - closed_form::restitution_clipped(0.3));
  EXPECT_LT(fine, coarse / 4);
}

TEST(Validation, UndampedGasConservesEnergy) {
  const GasResult g = energy_gas(500, 100000, 7, 0.2);
  ASSERT_GT(g.contact_free_steps, 1000);
  ASSERT_GT(g.contact_steps, 10000);
  EXPECT_LT(g.max_relative_drift, 1e-4);
  // During a collision the swing is O((omega dt)^2) of the pair's energy, a small part of the
  // total, and bounded.
  EXPECT_LT(g.max_relative_fluctuation, 1e-3);
}

TEST(Validation, IsolatedClusterConservesMomentum) {
  const MomentumResult m = isolated_cluster(60, 20000, 11);
  ASSERT_GT(m.contacts_seen, 500);
  EXPECT_LT(m.linear_relative, 1e-12);
  EXPECT_LT(m.angular_relative, 1e-12);
}

TEST(Validation, ClumpOnInclineSticksBelowAndSlidesAboveFriction) {
  const double mu = 0.18;
  const InclineResult stick = block_on_incline(0.8 * mu, mu);
  EXPECT_NEAR(stick.acceleration, 0.0, 1e-3 * 9.81);
  EXPECT_LT(std::fabs(stick.travel), 1e-9);
  const InclineResult slide = block_on_incline(1.5 * mu, mu);
  EXPECT_NEAR(slide.acceleration, slide.expected_acceleration, 0.01 * slide.expected_acceleration);
  EXPECT_GT(slide.travel, 1e-4);
}

TEST(Validation, DiskRollsWithoutSlipping) {
  const InclineResult disk = disk_rolling(20.0, MassModel::disk);
  EXPECT_NEAR(disk.acceleration, 2.0 / 3.0 * 9.81 * std::sin(20.0 * M_PI / 180), 0.01 * disk.expected_acceleration);
  const InclineResult sphere = disk_rolling(20.0, MassModel::sphere);
  EXPECT_NEAR(sphere.acceleration, 5.0 / 7.0 * 9.81 * std::sin(20.0 * M_PI / 180), 0.01 * sphere.expected_acceleration);
}

TEST(Validation, TwoDiskClumpAreaAndInertia) {
  for (double d : {0.4e-3, 1.1e-3, 1.6e-3}) {  // between containment and separation
    const ClumpResult c = two_disk_clump(1e-3, 0.7e-3, d, 2770);
    EXPECT_NEAR(c.area, c.expected_area, 1e-4 * c.expected_area) << d;
    EXPECT_NEAR(c.inertia, c.expected_inertia, 1e-4 * c.expected_inertia) << d;
  }
  // The sweep itself: a lone disk's polar moment is pi r^4 / 2.
  EXPECT_NEAR(union_polar_by_sweep({{0.3, -0.2, 2.0}}, 0.3, -0.2), M_PI * 8, 1e-9);
}

TEST(Validation, PileSettlesToADenseRandomPacking) {
  runner::TbbExecutor ex(1);
  const PileResult p = pile(2000, 0.25e-3, 1.0e-3, 3, 1e-8, 2000000, &ex);
  ASSERT_TRUE(p.settled) << "kinetic/released = " << p.ke_ratio << " after " << p.steps << " steps";
  EXPECT_LT(p.ke_ratio, 1e-8);
  EXPECT_GE(p.packing_fraction, 0.80);
  EXPECT_LE(p.packing_fraction, 0.86);
  EXPECT_GE(p.coordination, 3.0);
  EXPECT_LE(p.coordination, 4.0);
}

}  // namespace
}  // namespace dem::scenes
