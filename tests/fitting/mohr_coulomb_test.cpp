// The Mohr-Coulomb envelope: known c and phi back from synthetic failure states, exactly and
// under scatter (with standard errors that match it), and the errors for unusable tests.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "fitting/mohr_coulomb.hpp"

namespace fitting {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

// sigma1 at failure for sigma3 under tau = c + sigma tan(phi): sigma3 Kp + 2 c sqrt(Kp),
// Kp = tan^2(45 deg + phi / 2).
double sigma1_at_failure(double sigma3, double c, double phi_deg) {
  const double kp = std::pow(std::tan((45.0 + 0.5 * phi_deg) * kRad), 2);
  return sigma3 * kp + 2 * c * std::sqrt(kp);
}

TEST(MohrCoulomb, RecoversThePapersTerrainFromExactPeaks) {
  // PAPER.md Table 3: c = 0.28 kPa, phi = 39.95 deg.
  std::vector<FailurePoint> p;
  for (double s3 : {13e3, 26e3, 52e3}) p.push_back({s3, sigma1_at_failure(s3, 280, 39.95), ""});
  const MohrCoulombFit f = fit_mohr_coulomb(p);
  EXPECT_TRUE(f.converged);
  EXPECT_NEAR(f.cohesion, 280, 1e-3);
  EXPECT_NEAR(f.friction_angle, 39.95, 1e-6);
  EXPECT_LT(f.rmse, 1e-3);
  // Two tests fix the line but leave nothing to judge its errors by.
  p.pop_back();
  const MohrCoulombFit two = fit_mohr_coulomb(p);
  EXPECT_NEAR(two.friction_angle, 39.95, 1e-6);
  EXPECT_TRUE(std::isnan(two.friction_angle_se));
}

TEST(MohrCoulomb, StandardErrorsMatchTheScatterOfRepeatedFits) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);  // 2 % scatter of the peak deviator
  double sum = 0, sum2 = 0, se = 0;
  const int reps = 300;
  for (int r = 0; r < reps; ++r) {
    std::vector<FailurePoint> p;
    for (double s3 : {10e3, 20e3, 30e3, 40e3, 50e3, 60e3}) {
      const double q = sigma1_at_failure(s3, 500, 35) - s3;
      p.push_back({s3, s3 + q * (1 + noise(rng)), ""});
    }
    const MohrCoulombFit f = fit_mohr_coulomb(p);
    sum += f.friction_angle, sum2 += f.friction_angle * f.friction_angle, se += f.friction_angle_se;
  }
  const double mean = sum / reps, sd = std::sqrt(sum2 / reps - mean * mean);
  EXPECT_NEAR(mean, 35, 3 * sd / std::sqrt(reps));
  EXPECT_NEAR(se / reps, sd, 0.3 * sd);
}

TEST(MohrCoulomb, UnusableTestsAreRefusedByName) {
  EXPECT_THROW(fit_mohr_coulomb({{26e3, 80e3, "a"}, {26e3, 81e3, "b"}}), std::invalid_argument);  // one pressure
  try {
    fit_mohr_coulomb({{26e3, 80e3, "a"}, {52e3, 40e3, "the 52 kPa test"}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the 52 kPa test"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_mohr_coulomb({{26e3, NAN, "a"}, {52e3, 90e3, "b"}}), std::invalid_argument);
}

}  // namespace
}  // namespace fitting
