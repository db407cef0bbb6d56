// Curve models and their fits: recovery of known parameters from noisy synthetic data,
// standard errors against the scatter of repeated fits, classical terramechanics against
// closed forms and an independent quadrature, and the errors for unusable data.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "fitting/fit.hpp"
#include "fitting/terramech.hpp"

namespace fitting {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<Point> synthetic(const Model& m, const std::vector<double>& p, double noise, std::mt19937_64& rng,
                             const std::function<void(Point&)>& aux = {}) {
  std::normal_distribution<double> g(0.0, noise);
  std::vector<Point> d;
  for (int k = 0; k <= 10; ++k) {
    Point x;
    x.slip = 0.05 + 0.09 * k;
    if (aux) aux(x);
    x.value = m.value(p, x) + g(rng);
    x.se = noise;
    d.push_back(x);
  }
  return d;
}

// One fit recovers the parameters within 3 standard errors; over repetitions, the mean
// reported standard error matches the scatter of the estimates within 30 %.
void check_recovery(const Model& m, const std::vector<double>& truth, double noise, int reps,
                    const std::function<void(Point&)>& aux = {}) {
  std::mt19937_64 rng(7);
  const std::size_t k = truth.size();
  std::vector<double> sum(k), sum2(k), se(k);
  for (int r = 0; r < reps; ++r) {
    const FitResult f = fit(m, synthetic(m, truth, noise, rng, aux));
    ASSERT_TRUE(f.converged) << m.name() << ": " << f.message;
    ASSERT_TRUE(f.covariance_ok) << m.name();
    for (std::size_t j = 0; j < k; ++j) {
      if (r == 0) {
        EXPECT_NEAR(f.params[j], truth[j], 3 * f.se[j]) << m.name() << " " << f.info[j].name;
      }
      sum[j] += f.params[j], sum2[j] += f.params[j] * f.params[j], se[j] += f.se[j];
    }
  }
  if (reps < 10) return;
  for (std::size_t j = 0; j < k; ++j) {
    const double mean = sum[j] / reps, scatter = std::sqrt(sum2[j] / reps - mean * mean);
    EXPECT_NEAR(se[j] / reps, scatter, 0.3 * scatter) << m.name() << " " << m.params()[j].name;
  }
}

TEST(Fit, SaturatingCurveRecoversItsParametersAndHonestErrors) {
  check_recovery(*saturating(), {0.45, 0.12, 0.05}, 0.01, 50);
}

TEST(Fit, PolynomialRecoversItsCoefficientsAndAiccPicksItsDegree) {
  check_recovery(*polynomial(2), {0.05, 0.8, -0.5}, 0.01, 50);
  std::mt19937_64 rng(3);
  const auto quad = polynomial(2);
  EXPECT_EQ(choose_degree(synthetic(*quad, {0.05, 0.8, -0.5}, 0.002, rng), false), 2);
}

TEST(Fit, BekkerRecoversSoilParametersFromDrawbarPull) {
  const Wheel w{0.11, 0.16};
  // Sinkage growing with slip as DEM gives it; one load, so cohesion is held (at its true value).
  const auto aux = [](Point& x) {
    x.load = 115.8;
    x.sinkage = 0.01 + 0.02 * x.slip;
  };
  std::vector<Point> shape(11);
  for (Point& x : shape) aux(x);
  const auto m = bekker(w, false, 250, shape);
  EXPECT_EQ(m->params().size(), 3u);
  check_recovery(*m, {0.65, 0.015, 3.0}, 0.2, 50, aux);
  // Two loads (Earth and Moon jobs together): cohesion is fitted too.
  std::vector<Point> both = shape;
  for (std::size_t k = 0; k < both.size(); k += 2) both[k].load = 19.2;
  EXPECT_EQ(bekker(w, false, 250, both)->params().size(), 4u);
}

TEST(Fit, WongReeceRecoversSoilParametersAndHonestErrors) {
  const Wheel w{0.11, 0.16};
  const auto m = wong_reece_model(w, Quantity::drawbar_pull, builtin_soil("carrier-lunar"));
  check_recovery(*m, {std::log10(600e3), 0.55, 0.025}, 0.05, 50, [](Point& x) { x.load = 19.2; });
}

// Adaptive Simpson, independent of the model's Gauss-Legendre panels.
double adaptive(const std::function<double(double)>& f, double a, double b, double tol) {
  const std::function<double(double, double, double, double, double, double, int)> step =
      [&](double a0, double b0, double fa, double fm, double fb, double whole, int depth) {
        const double m = 0.5 * (a0 + b0), lm = 0.5 * (a0 + m), rm = 0.5 * (m + b0);
        const double flm = f(lm), frm = f(rm);
        const double left = (m - a0) / 6 * (fa + 4 * flm + fm), right = (b0 - m) / 6 * (fm + 4 * frm + fb);
        if (depth > 40 || std::fabs(left + right - whole) < 15 * tol) return left + right + (left + right - whole) / 15;
        return step(a0, m, fa, flm, fm, left, depth + 1) + step(m, b0, fm, frm, fb, right, depth + 1);
      };
  const double fa = f(a), fb = f(b), fm = f(0.5 * (a + b));
  return step(a, b, fa, fm, fb, (b - a) / 6 * (fa + 4 * fm + fb), 0);
}

TEST(Terramech, WongReeceForcesAgreeWithAnIndependentQuadrature) {
  const Soil s = builtin_soil("li2010");
  const Wheel w{0.11, 0.16};
  const double theta1 = 0.45, slip = 0.3;
  const WheelForces f = wong_reece_at(s, w, theta1, slip);
  const auto sigma = [&](double t) { return wong_reece_normal_stress(s, w, theta1, slip, t); };
  const auto tau = [&](double t) { return wong_reece_shear_stress(s, w, theta1, slip, t); };
  const double r = w.radius, b = w.width;
  const double W = r * b * adaptive([&](double t) { return sigma(t) * std::cos(t) + tau(t) * std::sin(t); }, 0, theta1, 1e-12);
  const double DP = r * b * adaptive([&](double t) { return tau(t) * std::cos(t) - sigma(t) * std::sin(t); }, 0, theta1, 1e-12);
  const double T = r * r * b * adaptive(tau, 0, theta1, 1e-12);
  EXPECT_NEAR(f.vertical, W, 1e-6 * std::fabs(W));
  EXPECT_NEAR(f.drawbar_pull, DP, 1e-6 * std::fabs(DP));
  EXPECT_NEAR(f.torque, T, 1e-6 * std::fabs(T));
  // The stresses themselves, written out here from Wong and Reece: ahead of theta_m and behind it.
  const double k = (s.kc / b + s.kphi) * std::pow(r, s.n), tm0 = (s.c1 + s.c2 * slip) * theta1;
  const double front = 0.8 * theta1, rear = 0.5 * tm0;
  EXPECT_NEAR(sigma(front), k * std::pow(std::cos(front) - std::cos(theta1), s.n), 1e-9 * sigma(front));
  const double mapped = theta1 - rear / tm0 * (theta1 - tm0);
  EXPECT_NEAR(sigma(rear), k * std::pow(std::cos(mapped) - std::cos(theta1), s.n), 1e-9 * sigma(rear));
  const double j = r * ((theta1 - rear) - (1 - slip) * (std::sin(theta1) - std::sin(rear)));
  EXPECT_NEAR(tau(rear), (s.c + sigma(rear) * std::tan(s.phi)) * (1 - std::exp(-j / s.K)), 1e-9 * tau(rear));
  // The stress peaks at theta_m = (c1 + c2 i) theta1 and vanishes at both ends.
  EXPECT_NEAR(sigma(theta1), 0, 1e-9);
  EXPECT_NEAR(sigma(0), 0, 1e-9);
  const double tm = (s.c1 + s.c2 * slip) * theta1;
  EXPECT_GT(sigma(tm), sigma(tm * 0.9));
  EXPECT_GT(sigma(tm), sigma(tm + 0.1 * (theta1 - tm)));
}

TEST(Terramech, WongReeceSinkageCarriesTheLoad) {
  const Soil s = builtin_soil("carrier-lunar");
  const Wheel w{0.11, 0.16};
  for (double slip : {0.0, 0.2, 0.6}) {
    const double load = 11.8 * 1.63;
    const WheelForces f = wong_reece(s, w, load, slip);
    EXPECT_NEAR(f.vertical, load, 1e-9 * load) << slip;
    EXPECT_NEAR(f.sinkage, w.radius * (1 - std::cos(f.theta1)), 1e-15);
  }
  // More slip, more drawbar pull; no slip, a drag.
  EXPECT_LT(wong_reece(s, w, 19.2, 0.0).drawbar_pull, 0);
  EXPECT_GT(wong_reece(s, w, 19.2, 0.5).drawbar_pull, wong_reece(s, w, 19.2, 0.2).drawbar_pull);
  EXPECT_THROW(wong_reece(s, w, 1e7, 0.2), std::domain_error);
}

TEST(Terramech, BekkerStaticSinkageOfCarriersLunarSoil) {
  const Soil s = builtin_soil("carrier-lunar");  // kc 1.4 kN/m^2, kphi 820 kN/m^3, n 1
  const Wheel w{0.11, 0.16};
  const double W = 11.8 * 1.63;
  // z0 = [3 W / ((3 - n)(kc + b kphi) sqrt(D))]^(2/(2n+1)) with n = 1.
  const double z0 = std::pow(3 * W / (2 * (1400 + 0.16 * 820e3) * std::sqrt(0.22)), 2.0 / 3.0);
  EXPECT_NEAR(bekker_static_sinkage(s, w, W), z0, 1e-15);
  EXPECT_NEAR(z0, 6.0e-3, 0.1e-3);
  // And away from n = 1.
  Soil soft = s;
  soft.n = 0.8;
  EXPECT_NEAR(bekker_static_sinkage(soft, w, W),
              std::pow(3 * W / (2.2 * (1400 + 0.16 * 820e3) * std::sqrt(0.22)), 2.0 / 2.6), 1e-15);
  // Compaction resistance b (kc/b + kphi) z^2 / 2 at n = 1.
  EXPECT_NEAR(bekker_compaction(s, w, z0), 0.16 * (1400 / 0.16 + 820e3) * z0 * z0 / 2, 1e-12);
  // Thrust saturates at A c + W tan(phi) for large slip L / K.
  const double L = contact_length(w, z0), H = bekker_thrust(s, w, W, z0, 1.0);
  EXPECT_NEAR(H, (0.16 * L * s.c + W * std::tan(s.phi)) * (1 - s.K / L * (1 - std::exp(-L / s.K))), 1e-12);
  EXPECT_NEAR(bekker_thrust(s, w, W, z0, 0.0), 0.0, 1e-15);
  EXPECT_THROW(builtin_soil("mars"), std::invalid_argument);
}

TEST(Fit, UnusableDataIsRefusedWithTheReason) {
  const auto m = saturating();
  const auto pt = [](double slip, double value, const std::string& label = "") {
    Point p;
    p.slip = slip, p.value = value, p.se = 0.01, p.label = label;
    return p;
  };
  std::vector<Point> two{pt(0.1, 0.2), pt(0.2, 0.3)};
  EXPECT_THROW(
      {
        try {
          fit(*m, two);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("2 points are fewer than its 3 parameters"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
  std::vector<Point> one_slip{pt(0.3, 0.2), pt(0.3, 0.25), pt(0.3, 0.22), pt(0.3, 0.21)};
  try {
    fit(*m, one_slip);
    ADD_FAILURE() << "one slip accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("all 4 points are at slip 0.3"), std::string::npos) << e.what();
  }
  std::vector<Point> nan{pt(0.1, 0.2), pt(0.2, std::nan(""), "job 7"), pt(0.3, 0.3), pt(0.4, 0.3)};
  try {
    fit(*m, nan);
    ADD_FAILURE() << "NaN accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("job 7"), std::string::npos) << e.what();
  }
  EXPECT_THROW(choose_degree(two, false), std::invalid_argument);
}

}  // namespace
}  // namespace fitting

#include "fitting/surrogate.hpp"

namespace fitting {
namespace {

// A known traction surface: saturating in slip, linear in gravity.
double known(double slip, double g) { return (0.30 + 0.02 * g) * (1 - std::exp(-slip / 0.15)) - 0.05; }

std::vector<SurrogateGroup> groups_of(const std::vector<double>& gs, double noise, std::mt19937_64& rng, int per_slip = 1) {
  std::normal_distribution<double> e(0, noise);
  std::vector<SurrogateGroup> out;
  for (double g : gs) {
    SurrogateGroup grp;
    grp.key = "gravity=" + std::to_string(g);
    grp.at = {g};
    for (int k = 0; k <= 10; ++k)
      for (int r = 0; r < per_slip; ++r) {
        Point p;
        p.slip = 0.1 * k;
        p.value = known(p.slip, g) + e(rng);
        p.se = noise;
        grp.points.push_back(p);
      }
    out.push_back(grp);
  }
  return out;
}

TEST(Surrogate, ReproducesItsGroupsAndInterpolatesBetweenThem) {
  std::mt19937_64 rng(5);
  const Surrogate s = Surrogate::build({"gravity"}, groups_of({1.63, 3.71, 9.81}, 1e-4, rng), true);
  for (double slip : {0.05, 0.35, 0.9}) {
    const auto at_moon = s.predict(slip, {1.63});
    EXPECT_NEAR(at_moon.value, known(slip, 1.63), 5e-4) << slip;
    EXPECT_FALSE(at_moon.extrapolation) << at_moon.note;
    // Between Moon and Mars, and between Mars and Earth: linear in gravity, so exact up to the fits.
    EXPECT_NEAR(s.predict(slip, {2.5}).value, known(slip, 2.5), 5e-4);
    EXPECT_NEAR(s.predict(slip, {6.0}).value, known(slip, 6.0), 5e-4);
    EXPECT_FALSE(s.predict(slip, {6.0}).extrapolation) << s.predict(slip, {6.0}).note;
  }
  const auto beyond = s.predict(0.3, {20.0});
  EXPECT_TRUE(beyond.extrapolation);
  EXPECT_NE(beyond.note.find("gravity outside"), std::string::npos) << beyond.note;
  EXPECT_TRUE(s.predict(1.5, {3.71}).extrapolation);
}

// The reported leave-one-job-out error predicts the error on new jobs, at any gravity between
// the groups', within a factor of 2.
TEST(Surrogate, CrossValidatedErrorMatchesTheErrorOnNewJobs) {
  std::mt19937_64 rng(9);
  const double noise = 0.01;
  const Surrogate s = Surrogate::build({"gravity"}, groups_of({1.63, 3.71, 5.0, 9.81}, noise, rng, 2), true);
  ASSERT_TRUE(std::isfinite(s.loo_job_rmse()));
  std::normal_distribution<double> e(0, noise);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double sum = 0;
  const int n = 2000;
  // New jobs anywhere between the groups: the blend between curves is part of the error.
  std::uniform_real_distribution<double> between(1.63, 9.81);
  for (int k = 0; k < n; ++k) {
    const double g = between(rng), slip = u(rng);
    const double err = known(slip, g) + e(rng) - s.predict(slip, {g}).value;
    sum += err * err;
  }
  const double actual = std::sqrt(sum / n);
  EXPECT_GT(s.loo_job_rmse(), actual / 2);
  EXPECT_LT(s.loo_job_rmse(), actual * 2);
  // Leaving a whole group out interpolates across a wider gap: a larger, finite error.
  EXPECT_TRUE(std::isfinite(s.loo_group_rmse()));
  EXPECT_GE(s.loo_group_rmse(), 0.5 * s.loo_job_rmse());
}

TEST(Surrogate, TwoAxesSweptTogetherAreAPlaneNotAGrid) {
  // Earth, Moon, and the reduced-weight Earth test: (gravity, load gravity).
  std::mt19937_64 rng(1);
  const auto surface = [](double slip, double g, double lg) { return (0.2 + 0.01 * g + 0.02 * lg) * (1 - std::exp(-slip / 0.2)); };
  std::vector<SurrogateGroup> gr;
  for (auto [g, lg] : std::vector<std::pair<double, double>>{{9.81, 9.81}, {1.63, 1.63}, {9.81, 1.63}}) {
    SurrogateGroup x;
    x.key = std::to_string(g) + "/" + std::to_string(lg);
    x.at = {g, lg};
    for (int k = 0; k <= 10; ++k) {
      Point p;
      p.slip = 0.1 * k;
      p.value = surface(p.slip, g, lg);
      p.se = 1e-4;
      x.points.push_back(p);
    }
    gr.push_back(x);
  }
  const Surrogate s = Surrogate::build({"gravity", "load_gravity"}, gr, true);
  // Mars with its own load: inside the triangle, linear in both: exact up to the fits.
  const auto mars = s.predict(0.4, {3.71, 3.71});
  EXPECT_NEAR(mars.value, surface(0.4, 3.71, 3.71), 1e-3);
  EXPECT_FALSE(mars.extrapolation) << mars.note;
  // A heavier-than-Earth load lies outside the triangle.
  EXPECT_TRUE(s.predict(0.4, {5.0, 9.0}).extrapolation);
}

TEST(Surrogate, KeysSweptTogetherAreOneDirection) {
  // Charge swept with gravity (zero on Earth, one on the Moon): the groups lie on a line.
  std::mt19937_64 rng(2);
  std::vector<SurrogateGroup> gr = groups_of({1.63, 5.0, 9.81}, 1e-4, rng);
  for (SurrogateGroup& g : gr) g.at.push_back((9.81 - g.at[0]) / 8.18);
  const Surrogate s = Surrogate::build({"gravity", "charge_scale"}, gr, true);
  const auto on = s.predict(0.3, {3.71, (9.81 - 3.71) / 8.18});
  EXPECT_FALSE(on.extrapolation) << on.note;
  EXPECT_NEAR(on.value, known(0.3, 3.71), 5e-4);
  const auto off = s.predict(0.3, {3.71, 0.0});
  EXPECT_TRUE(off.extrapolation);
  EXPECT_NE(off.note.find("off the groups' span"), std::string::npos) << off.note;
}

}  // namespace
}  // namespace fitting
