#include "fitting/terramech.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fitting {
namespace {

constexpr double kPi = std::numbers::pi;

// Composite 8-point Gauss-Legendre over [a, b] in `panels` panels.
template <class F>
double integrate(F f, double a, double b, int panels = 32) {
  if (b <= a) return 0.0;
  static constexpr double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
  static constexpr double w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  double sum = 0;
  const double h = (b - a) / panels;
  for (int p = 0; p < panels; ++p) {
    const double mid = a + (p + 0.5) * h, half = 0.5 * h;
    for (int k = 0; k < 4; ++k) sum += w[k] * half * (f(mid - half * x[k]) + f(mid + half * x[k]));
  }
  return sum;
}

double theta_m(const Soil& s, double theta1, double slip) { return (s.c1 + s.c2 * slip) * theta1; }

}  // namespace

std::vector<std::string> builtin_soils() { return {"carrier-lunar", "li2010"}; }

Soil builtin_soil(const std::string& name) {
  Soil s;  // the defaults are Carrier's lunar values
  if (name == "carrier-lunar") return s;
  if (name == "li2010") {
    s.c = 280;
    s.phi = 39.95 * kPi / 180;
    return s;
  }
  throw std::invalid_argument("unknown soil '" + name + "' (built-in: carrier-lunar, li2010)");
}

double bekker_static_sinkage(const Soil& s, const Wheel& w, double load) {
  const double D = 2 * w.radius;
  return std::pow(3 * load / ((3 - s.n) * (s.kc + w.width * s.kphi) * std::sqrt(D)), 2 / (2 * s.n + 1));
}

double bekker_compaction(const Soil& s, const Wheel& w, double z) {
  return w.width * (s.kc / w.width + s.kphi) * std::pow(z, s.n + 1) / (s.n + 1);
}

double contact_length(const Wheel& w, double z) { return w.radius * std::acos(std::clamp(1 - z / w.radius, -1.0, 1.0)); }

double bekker_thrust(const Soil& s, const Wheel& w, double load, double z, double slip) {
  const double L = contact_length(w, z), A = w.width * L;
  const double x = slip * L / s.K;
  // 1 - (1 - e^-x)/x, by its series near x = 0.
  const double shape = std::fabs(x) < 1e-6 ? x / 2 - x * x / 6 : 1 - (1 - std::exp(-x)) / x;
  return (A * s.c + load * std::tan(s.phi)) * shape;
}

double wong_reece_normal_stress(const Soil& s, const Wheel& w, double theta1, double slip, double theta) {
  const double k = (s.kc / w.width + s.kphi) * std::pow(w.radius, s.n);
  const double tm = theta_m(s, theta1, slip);
  // Ahead of theta_m the stress follows the sinkage there; behind it, the mirrored form.
  const double t = theta >= tm ? theta : theta1 - theta / tm * (theta1 - tm);
  const double d = std::cos(t) - std::cos(theta1);
  return d > 0 ? k * std::pow(d, s.n) : 0.0;
}

double wong_reece_shear_stress(const Soil& s, const Wheel& w, double theta1, double slip, double theta) {
  const double j = w.radius * ((theta1 - theta) - (1 - slip) * (std::sin(theta1) - std::sin(theta)));
  const double sigma = wong_reece_normal_stress(s, w, theta1, slip, theta);
  return (s.c + sigma * std::tan(s.phi)) * (1 - std::exp(-j / s.K));
}

namespace {
// The vertical force alone, for the load balance.
double wong_reece_vertical(const Soil& s, const Wheel& w, double theta1, double slip, int panels) {
  const auto f = [&](double t) {
    return wong_reece_normal_stress(s, w, theta1, slip, t) * std::cos(t) + wong_reece_shear_stress(s, w, theta1, slip, t) * std::sin(t);
  };
  const double tm = theta_m(s, theta1, slip);
  return w.radius * w.width * (integrate(f, 0.0, tm, panels) + integrate(f, tm, theta1, panels));
}
}  // namespace

WheelForces wong_reece_at(const Soil& s, const Wheel& w, double theta1, double slip) {
  const double r = w.radius, b = w.width;
  const auto sigma = [&](double t) { return wong_reece_normal_stress(s, w, theta1, slip, t); };
  const auto tau = [&](double t) { return wong_reece_shear_stress(s, w, theta1, slip, t); };
  // The stress has a kink at theta_m: integrate each side on its own.
  const double tm = theta_m(s, theta1, slip);
  const auto both = [&](auto f) { return integrate(f, 0.0, tm) + integrate(f, tm, theta1); };
  WheelForces out;
  out.theta1 = theta1;
  out.sinkage = r * (1 - std::cos(theta1));
  out.vertical = r * b * both([&](double t) { return sigma(t) * std::cos(t) + tau(t) * std::sin(t); });
  out.drawbar_pull = r * b * both([&](double t) { return tau(t) * std::cos(t) - sigma(t) * std::sin(t); });
  out.torque = r * r * b * both(tau);
  return out;
}

WheelForces wong_reece(const Soil& s, const Wheel& w, double load, double slip) {
  // Illinois (modified regula falsi) on W(theta1) - load, bracketed in (0, pi/2]: W grows
  // with theta1 from 0. The balance is then polished with the full-accuracy quadrature.
  const auto g = [&](double t, int panels) { return wong_reece_vertical(s, w, t, slip, panels) - load; };
  double a = 0, fa = -load, b = kPi / 2, fb = g(b, 32);
  if (fb < 0)
    throw std::domain_error("Wong-Reece: the soil cannot carry " + std::to_string(load) + " N even with the wheel sunk to its axle");
  int side = 0;
  for (int k = 0; k < 200 && b - a > 1e-14; ++k) {
    const double c = (a * fb - b * fa) / (fb - fa);
    const double fc = g(c, 32);
    if (fc == 0) {
      a = b = c;
      break;
    }
    if ((fc < 0) == (fa < 0)) {
      a = c, fa = fc;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = c, fb = fc;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
    if (std::fabs(fc) < 1e-13 * load) {
      a = b = c;
      break;
    }
  }
  return wong_reece_at(s, w, 0.5 * (a + b), slip);
}

}  // namespace fitting
