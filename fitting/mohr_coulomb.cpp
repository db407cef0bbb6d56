#include "fitting/mohr_coulomb.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <set>
#include <stdexcept>

#include "fitting/fit.hpp"

namespace fitting {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// t = c cos(phi) + s sin(phi), with s carried in Point::slip and phi in degrees.
class Envelope final : public Model {
 public:
  std::string name() const override { return "mohr-coulomb"; }
  std::string equation() const override { return "(s1 - s3)/2 = c cos(phi) + (s1 + s3)/2 sin(phi)"; }
  std::vector<ParamInfo> params() const override {
    return {{"c", "Pa", -1e9, 1e9, 0}, {"phi", "deg", 0, 89.9, 30}};
  }
  double value(const std::vector<double>& p, const Point& x) const override {
    return p[0] * std::cos(p[1] * kDeg) + x.slip * std::sin(p[1] * kDeg);
  }
  // The straight line through the points in (s, t): slope sin(phi), intercept c cos(phi).
  std::vector<double> start(const std::vector<Point>& d) const override {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = static_cast<double>(d.size());
    for (const Point& x : d) sx += x.slip, sy += x.value, sxx += x.slip * x.slip, sxy += x.slip * x.value;
    const double slope = std::clamp((n * sxy - sx * sy) / (n * sxx - sx * sx), 0.0, 0.999);
    const double phi = std::asin(slope);
    return {(sy - slope * sx) / n / std::cos(phi), phi / kDeg};
  }
};

}  // namespace

MohrCoulombFit fit_mohr_coulomb(const std::vector<FailurePoint>& points) {
  std::set<double> pressures;
  std::vector<Point> data;
  for (const FailurePoint& p : points) {
    const std::string who = p.label.empty() ? "sigma3 = " + std::to_string(p.sigma3) + " Pa" : p.label;
    if (!std::isfinite(p.sigma1) || !std::isfinite(p.sigma3) || !(p.sigma3 >= 0))
      throw std::invalid_argument("Mohr-Coulomb fit: " + who + " is not a finite stress state with sigma3 >= 0");
    if (p.sigma1 < p.sigma3)
      throw std::invalid_argument("Mohr-Coulomb fit: " + who + " has sigma1 below sigma3: it did not fail in compression");
    pressures.insert(p.sigma3);
    Point x;
    x.slip = 0.5 * (p.sigma1 + p.sigma3);
    x.value = 0.5 * (p.sigma1 - p.sigma3);
    x.se = 1.0;
    x.label = who;
    data.push_back(x);
  }
  if (pressures.size() < 2)
    throw std::invalid_argument("Mohr-Coulomb fit: needs tests at two or more confining pressures (got " +
                                std::to_string(pressures.size()) + ")");
  const Envelope model;
  const FitResult r = fit(model, data);
  MohrCoulombFit out;
  out.cohesion = r.params[0];
  out.friction_angle = r.params[1];
  out.points = r.points;
  out.rmse = r.rmse;
  out.converged = r.converged;
  const bool scatter = r.points > 2 && r.covariance_ok;
  out.cohesion_se = scatter ? r.se[0] : std::numeric_limits<double>::quiet_NaN();
  out.friction_angle_se = scatter ? r.se[1] : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace fitting
