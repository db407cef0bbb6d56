// Gauss-Legendre quadrature nodes and weights, for the integrals of clump mass properties
// and the validation scenes' reference integrals.
#pragma once

#include <cmath>
#include <utility>
#include <vector>

namespace dem {

// Nodes and weights on [-1, 1] by Newton iteration on the Legendre polynomial P_n.
inline std::vector<std::pair<double, double>> gauss_legendre(int n) {
  std::vector<std::pair<double, double>> rule;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1;
    for (int iter = 0; iter < 100; ++iter) {
      double p0 = 1, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1);
      const double step = p1 / dp;
      x -= step;
      if (std::abs(step) < 1e-16) break;
    }
    rule.emplace_back(x, 2 / ((1 - x * x) * dp * dp));
  }
  return rule;
}

}  // namespace dem
