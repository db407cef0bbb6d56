#include "fitting/surrogate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <stdexcept>

namespace fitting {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Chosen {
  std::unique_ptr<Model> model;
  FitResult fit;
};

// The better of the polynomial (degree by AICc) and the saturating curve, by AICc; with
// too few points for AICc, the polynomial.
Chosen choose(const std::vector<Point>& pts, bool with_saturating, const FitOptions& o) {
  std::set<double> slips;
  for (const Point& p : pts) slips.insert(p.slip);
  const int degree = slips.size() >= 3 ? choose_degree(pts, false, o) : static_cast<int>(slips.size()) - 1;
  if (degree < 1) throw std::invalid_argument("needs jobs at two or more slips");
  Chosen best{polynomial(degree), {}};
  best.fit = fit(*best.model, pts, o);
  if (with_saturating && pts.size() >= 4) {
    Chosen s{saturating(), {}};
    try {
      s.fit = fit(*s.model, pts, o);
      if (s.fit.converged && s.fit.aicc < best.fit.aicc) best = std::move(s);
    } catch (const std::invalid_argument&) {
    }
  }
  return best;
}

SurrogateCurve curve_of(const SurrogateGroup& g, const Chosen& c) {
  SurrogateCurve s;
  s.key = g.key, s.model = c.model->name(), s.at = g.at, s.params = c.fit.params, s.points = static_cast<int>(g.points.size());
  if (c.fit.covariance_ok)
    for (int a = 0; a < c.fit.covariance.rows(); ++a)
      for (int b = 0; b < c.fit.covariance.cols(); ++b) s.covariance.push_back(c.fit.covariance(a, b));
  s.slip_min = std::numeric_limits<double>::infinity(), s.slip_max = -s.slip_min;
  for (const Point& p : g.points) s.slip_min = std::min(s.slip_min, p.slip), s.slip_max = std::max(s.slip_max, p.slip);
  return s;
}

}  // namespace

std::pair<double, double> evaluate(const SurrogateCurve& c, double slip) {
  const auto m = model_by_name(c.model);
  FitResult f;
  f.params = c.params;
  const int k = static_cast<int>(c.params.size());
  f.covariance_ok = static_cast<int>(c.covariance.size()) == k * k;
  if (f.covariance_ok) f.covariance = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(c.covariance.data(), k, k);
  Point x;
  x.slip = slip;
  return f.predict(*m, x);
}

std::unique_ptr<Model> model_by_name(const std::string& name) {
  if (name == "saturating") return saturating();
  if (name.rfind("poly", 0) == 0 && name.size() > 4) return polynomial(std::stoi(name.substr(4)));
  throw std::invalid_argument("unknown surrogate model '" + name + "'");
}

Surrogate::Surrogate(std::vector<std::string> axes, std::vector<SurrogateCurve> curves, double loo_job, double loo_group)
    : axes_(std::move(axes)), curves_(std::move(curves)), loo_job_(loo_job), loo_group_(loo_group) {}

Surrogate Surrogate::build(const std::vector<std::string>& axes, const std::vector<SurrogateGroup>& groups, bool with_saturating,
                           const FitOptions& o) {
  if (groups.empty()) throw std::invalid_argument("no groups to build a surrogate from");
  Surrogate s;
  s.axes_ = axes;
  std::vector<Chosen> chosen;
  for (const SurrogateGroup& g : groups) {
    if (g.at.size() != axes.size()) throw std::invalid_argument("group " + g.key + " has the wrong number of axis values");
    try {
      chosen.push_back(choose(g.points, with_saturating, o));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("group " + g.key + ": " + e.what());
    }
    s.curves_.push_back(curve_of(g, chosen.back()));
  }
  // Leave one job out: refit the group's chosen form without it, predict it.
  double sum = 0;
  int n = 0;
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const auto& pts = groups[gi].points;
    if (pts.size() <= chosen[gi].model->params().size() + 1) continue;
    for (std::size_t leave = 0; leave < pts.size(); ++leave) {
      std::vector<Point> rest;
      for (std::size_t j = 0; j < pts.size(); ++j)
        if (j != leave) rest.push_back(pts[j]);
      try {
        const FitResult f = fit(*chosen[gi].model, rest, o);
        const double e = pts[leave].value - chosen[gi].model->value(f.params, pts[leave]);
        sum += e * e, ++n;
      } catch (const std::invalid_argument&) {
      }
    }
  }
  s.loo_job_ = n > 0 ? std::sqrt(sum / n) : kNaN;
  // Leave one group out: predict its jobs from the other groups' curves.
  sum = 0, n = 0;
  if (groups.size() > 1)
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      std::vector<SurrogateCurve> others;
      for (std::size_t j = 0; j < groups.size(); ++j)
        if (j != gi) others.push_back(s.curves_[j]);
      const Surrogate without(axes, others, kNaN, kNaN);
      for (const Point& p : groups[gi].points) {
        const double e = p.value - without.predict(p.slip, groups[gi].at).value;
        sum += e * e, ++n;
      }
    }
  s.loo_group_ = n > 0 ? std::sqrt(sum / n) : kNaN;
  return s;
}

SurrogatePrediction Surrogate::predict(double slip, const std::vector<double>& at) const {
  if (at.size() != axes_.size()) throw std::invalid_argument("predict: wrong number of axis values");
  const std::size_t na = axes_.size(), nc = curves_.size();
  // Axes in units of their spread over the groups; an axis the groups share is left out.
  std::vector<double> lo(na, std::numeric_limits<double>::infinity()), hi(na, -std::numeric_limits<double>::infinity());
  for (const SurrogateCurve& c : curves_)
    for (std::size_t a = 0; a < na; ++a) lo[a] = std::min(lo[a], c.at[a]), hi[a] = std::max(hi[a], c.at[a]);
  SurrogatePrediction out;
  std::vector<std::size_t> live;
  for (std::size_t a = 0; a < na; ++a) {
    if (hi[a] > lo[a]) {
      live.push_back(a);
      if (at[a] < lo[a] || at[a] > hi[a]) out.extrapolation = true, out.note += axes_[a] + " outside the study's range; ";
    } else if (at[a] != lo[a]) {
      out.extrapolation = true;
      out.note += axes_[a] + " = " + std::to_string(at[a]) + " but every group has " + std::to_string(lo[a]) + "; ";
    }
  }
  const auto coord = [&](const std::vector<double>& x) {
    Eigen::VectorXd v(static_cast<Eigen::Index>(live.size()));
    for (std::size_t k = 0; k < live.size(); ++k) v(static_cast<Eigen::Index>(k)) = (x[live[k]] - lo[live[k]]) / (hi[live[k]] - lo[live[k]]);
    return v;
  };
  // The groups' span: a basis of the directions their swept values vary in (keys swept
  // together give one direction). The query is measured in it; what lies off it is noted.
  const Eigen::Index nl = static_cast<Eigen::Index>(live.size());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(nl);
  for (const SurrogateCurve& c : curves_) mean += coord(c.at) / static_cast<double>(nc);
  Eigen::MatrixXd basis(nl, 0);
  if (nc > 1 && nl > 0) {
    Eigen::MatrixXd X(static_cast<Eigen::Index>(nc), nl);
    for (std::size_t c = 0; c < nc; ++c) X.row(static_cast<Eigen::Index>(c)) = (coord(curves_[c].at) - mean).transpose();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinV);
    svd.setThreshold(1e-9);
    basis = svd.matrixV().leftCols(svd.rank());
  }
  const int d = static_cast<int>(basis.cols());
  // Every group's position in the span, once.
  std::vector<Eigen::VectorXd> pos;
  for (const SurrogateCurve& c : curves_) pos.push_back(basis.transpose() * (coord(c.at) - mean));
  const Eigen::VectorXd q = basis.transpose() * (coord(at) - mean);
  if (nl > 0 && ((coord(at) - mean) - basis * q).norm() > 1e-3)  // 0.1 % of the spread
    out.extrapolation = true, out.note += "off the groups' span (their keys were swept together); ";
  // Candidates: the nearest groups; try every set of d + 1 of them for one whose barycentric
  // weights at q are all non-negative (q inside it), nearest first.
  std::vector<std::size_t> order(nc);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return (pos[a] - q).norm() < (pos[b] - q).norm();
  });
  const std::size_t pool = std::min<std::size_t>(nc, 16), m = static_cast<std::size_t>(d) + 1;
  std::vector<std::size_t> best;
  Eigen::VectorXd best_w;
  double best_cost = std::numeric_limits<double>::infinity();
  bool inside = false;
  std::vector<bool> pick(pool, false);
  std::fill(pick.begin(), pick.begin() + static_cast<std::ptrdiff_t>(std::min(m, pool)), true);
  do {
    std::vector<std::size_t> set;
    for (std::size_t k = 0; k < pool; ++k)
      if (pick[k]) set.push_back(order[k]);
    if (set.size() != m) continue;
    Eigen::MatrixXd A(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
    for (std::size_t r = 0; r < m; ++r) {
      A(0, static_cast<Eigen::Index>(r)) = 1;
      if (d > 0) A.block(1, static_cast<Eigen::Index>(r), d, 1) = pos[set[r]] - q;
    }
    // Barycentric weights: sum to 1, reproduce q.
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m));
    rhs(0) = 1;
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
    if (lu.rank() < static_cast<Eigen::Index>(m)) continue;  // a degenerate set
    const Eigen::VectorXd w = lu.solve(rhs);
    const bool ok = w.minCoeff() >= -1e-9;
    double cost = 0;
    for (std::size_t r : set) cost += (pos[r] - q).norm();
    if ((ok && !inside) || (ok == inside && cost < best_cost)) best = set, best_w = w, best_cost = cost, inside = ok;
  } while (std::prev_permutation(pick.begin(), pick.end()));
  if (best.empty()) best = {order.front()}, best_w = Eigen::VectorXd::Ones(1);
  if (!inside) out.extrapolation = true, out.note += "outside the groups it is blended from; ";
  double var = 0;
  bool se_known = true;
  std::string from;
  for (std::size_t r = 0; r < best.size(); ++r) {
    const double w = best_w(static_cast<Eigen::Index>(r));
    if (std::fabs(w) < 1e-12) continue;  // a curve that does not contribute
    const SurrogateCurve& c = curves_[best[r]];
    const auto [v, se] = evaluate(c, slip);
    out.value += w * v;
    if (std::isfinite(se)) var += w * w * se * se;
    else se_known = false, out.note += "[" + c.key + "] has no standard error (its fit had no covariance); ";
    if (slip < c.slip_min - 1e-12 || slip > c.slip_max + 1e-12) {
      out.extrapolation = true;
      out.note += "slip outside the jobs' slips of [" + c.key + "]; ";
    }
    char b[64];
    std::snprintf(b, sizeof b, "%.3g x ", w);
    from += (from.empty() ? "" : " + ") + std::string(b) + "[" + c.key + "]";
  }
  out.se = se_known ? std::sqrt(var) : kNaN;
  out.note += "from " + from;
  return out;
}

}  // namespace fitting
