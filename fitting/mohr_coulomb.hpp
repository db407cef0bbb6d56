// The Mohr-Coulomb envelope of a set of biaxial (or triaxial) tests at failure, fitted with
// Ceres: each test's Mohr circle (centre s = (sigma1 + sigma3) / 2, radius t = (sigma1 - sigma3) / 2)
// touches tau = c + sigma tan(phi) when t = c cos(phi) + s sin(phi).
#pragma once

#include <string>
#include <vector>

namespace fitting {

struct FailurePoint {
  double sigma3 = 0;  // confining pressure, Pa
  double sigma1 = 0;  // axial stress at failure, Pa
  std::string label;  // names the test in messages
};

struct MohrCoulombFit {
  double cohesion = 0, friction_angle = 0;        // Pa, degrees
  double cohesion_se = 0, friction_angle_se = 0;  // NaN with two tests (no scatter to judge them by)
  double rmse = 0;                                // of t, Pa
  bool converged = false;
  int points = 0;
};

// Throws std::invalid_argument when fewer than two distinct confining pressures are given, or
// a point is not finite or has sigma1 below sigma3 (naming it).
MohrCoulombFit fit_mohr_coulomb(const std::vector<FailurePoint>& points);

}  // namespace fitting
