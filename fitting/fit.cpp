#include "fitting/fit.hpp"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>

namespace fitting {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

class Polynomial final : public Model {
 public:
  explicit Polynomial(int degree) : degree_(degree) {
    if (degree < 0 || degree > 8) throw std::invalid_argument("polynomial degree " + std::to_string(degree) + " must be within 0-8");
  }
  std::string name() const override { return "poly" + std::to_string(degree_); }
  std::string equation() const override { return "y = sum_k a_k i^k, k = 0.." + std::to_string(degree_); }
  std::vector<ParamInfo> params() const override {
    std::vector<ParamInfo> p;
    for (int k = 0; k <= degree_; ++k) {
      std::string name = "a";
      name += std::to_string(k);
      p.push_back({name, "", -kInf, kInf, 0});
    }
    return p;
  }
  double value(const std::vector<double>& p, const Point& x) const override {
    double y = 0;
    for (int k = degree_; k >= 0; --k) y = y * x.slip + p[static_cast<std::size_t>(k)];
    return y;
  }
  // The weighted linear least-squares solution: the fit starts where it ends.
  std::vector<double> start(const std::vector<Point>& d) const override {
    const int n = static_cast<int>(d.size()), k = degree_ + 1;
    Eigen::MatrixXd A(n, k);
    Eigen::VectorXd b(n);
    for (int r = 0; r < n; ++r) {
      const Point& x = d[static_cast<std::size_t>(r)];
      for (int c = 0; c < k; ++c) A(r, c) = std::pow(x.slip, c) / x.se;
      b(r) = x.value / x.se;
    }
    const Eigen::VectorXd s = A.colPivHouseholderQr().solve(b);
    return std::vector<double>(s.data(), s.data() + k);
  }

 private:
  int degree_;
};

class Saturating final : public Model {
 public:
  std::string name() const override { return "saturating"; }
  std::string equation() const override { return "y = a (1 - exp(-i / i0)) - b"; }
  std::vector<ParamInfo> params() const override {
    return {{"a", "", -1e9, 1e9, 1}, {"i0", "", 1e-4, 10, 0.15}, {"b", "", -1e9, 1e9, 0}};
  }
  double value(const std::vector<double>& p, const Point& x) const override {
    return p[0] * (1 - std::exp(-x.slip / p[1])) - p[2];
  }
  std::vector<double> start(const std::vector<Point>& d) const override {
    const auto lo = std::min_element(d.begin(), d.end(), [](const Point& a, const Point& b) { return a.slip < b.slip; });
    double ymax = -kInf;
    for (const Point& x : d) ymax = std::max(ymax, x.value);
    return {ymax - lo->value, 0.15, -lo->value};
  }
};

// c and phi enter the thrust only as A c + W tan(phi): at one load they cannot be told apart,
// so cohesion is held at the given value unless the data hold several loads.
class Bekker final : public Model {
 public:
  Bekker(const Wheel& w, bool per_load, double cohesion, bool free_cohesion)
      : w_(w), per_load_(per_load), c_(cohesion), free_c_(free_cohesion) {}
  std::string name() const override { return "bekker"; }
  std::string equation() const override {
    return std::string("DP") + (per_load_ ? "/W" : "") + " = [(A c + W tan phi)(1 - K/(i L)(1 - exp(-i L/K))) - R_c]" +
           (per_load_ ? " / W" : "") + ", L = r acos(1 - z/r), A = b L, z the job's sinkage" +
           (free_c_ ? "" : "; c held at " + num(c_) + " Pa (one load: c and phi not separable)");
  }
  std::vector<ParamInfo> params() const override {
    std::vector<ParamInfo> p{{"phi", "rad", 0, 1.4, 0.6}, {"K", "m", 1e-5, 1.0, 0.02}, {"R_c", "N", -1e6, 1e6, 0}};
    if (free_c_) p.insert(p.begin(), {"c", "Pa", 0, 1e6, c_});
    return p;
  }
  double value(const std::vector<double>& p, const Point& x) const override {
    Soil s;
    const std::size_t o = free_c_ ? 1 : 0;
    s.c = free_c_ ? p[0] : c_, s.phi = p[o], s.K = p[o + 1];
    const double dp = bekker_thrust(s, w_, x.load, x.sinkage, x.slip) - p[o + 2];
    return per_load_ ? dp / x.load : dp;
  }
  std::vector<double> start(const std::vector<Point>& d) const override {
    const auto lo = std::min_element(d.begin(), d.end(), [](const Point& a, const Point& b) { return a.slip < b.slip; });
    const double rc = -(per_load_ ? lo->value * lo->load : lo->value);
    std::vector<double> s{0.6, 0.02, rc};
    if (free_c_) s.insert(s.begin(), c_);
    return s;
  }

 private:
  Wheel w_;
  bool per_load_;
  double c_;
  bool free_c_;
};

class WongReece final : public Model {
 public:
  WongReece(const Wheel& w, Quantity q, const Soil& fixed, double norm_radius)
      : w_(w), q_(q), fixed_(fixed), r_norm_(norm_radius > 0 ? norm_radius : w.radius) {}
  std::string name() const override { return "wong-reece"; }
  std::string equation() const override {
    return "sigma = (kc/b + kphi) r^n (cos t - cos t1)^n ahead of t_m = (c1 + c2 i) t1, mirrored behind; "
           "tau = (c + sigma tan phi)(1 - exp(-j/K)); t1 from the load; y = " +
           std::string(to_string(q_));
  }
  // From one quantity at one load, the shear parameters and the frictional modulus (as its
  // logarithm, which keeps the problem well scaled); n, kc, c, c1 and c2 are held at the
  // given soil's values.
  std::vector<ParamInfo> params() const override {
    return {{"log10_kphi", "log10 N/m^(n+2)", 3, 9, std::log10(fixed_.kphi)},
            {"phi", "rad", 0.05, 1.4, fixed_.phi},
            {"K", "m", 1e-4, 0.5, fixed_.K}};
  }
  double value(const std::vector<double>& p, const Point& x) const override {
    Soil s = fixed_;
    s.kphi = std::pow(10.0, p[0]), s.phi = p[1], s.K = p[2];
    WheelForces f;
    try {
      f = wong_reece(s, w_, x.load, x.slip);
    } catch (const std::domain_error&) {
      return std::numeric_limits<double>::quiet_NaN();  // Ceres steps back from such parameters
    }
    switch (q_) {
      case Quantity::drawbar_pull: return f.drawbar_pull;
      case Quantity::dp_over_w: return f.drawbar_pull / x.load;
      case Quantity::torque: return f.torque;
      case Quantity::t_over_wr: return f.torque / (x.load * r_norm_);
      case Quantity::sinkage: return f.sinkage;
    }
    return 0;
  }

 private:
  Wheel w_;
  Quantity q_;
  Soil fixed_;
  double r_norm_;
};

struct Residual {
  const Model* model;
  Point x;
  int k;
  bool operator()(double const* const* p, double* r) const {
    const std::vector<double> v(p[0], p[0] + k);
    r[0] = (x.value - model->value(v, x)) / x.se;
    return std::isfinite(r[0]);
  }
};

void check(const Model& m, const std::vector<Point>& data) {
  const std::size_t k = m.params().size();
  if (data.size() < k)
    throw std::invalid_argument(m.name() + ": " + std::to_string(data.size()) + " points are fewer than its " + std::to_string(k) +
                                " parameters");
  for (const Point& x : data) {
    const std::string who = x.label.empty() ? "slip " + num(x.slip) : x.label;
    if (!std::isfinite(x.slip) || !std::isfinite(x.value)) throw std::invalid_argument("the point of " + who + " is not a number");
    if (!std::isfinite(x.se) || x.se <= 0)
      throw std::invalid_argument("the point of " + who + " has standard error " + num(x.se) + ": it cannot be weighted");
  }
  bool spread = false;
  for (const Point& x : data) spread = spread || x.slip != data.front().slip;
  if (!spread && k > 1)
    throw std::invalid_argument("all " + std::to_string(data.size()) + " points are at slip " + num(data.front().slip) +
                                ": a curve in slip needs two or more slips");
}

}  // namespace

const char* to_string(Quantity q) {
  switch (q) {
    case Quantity::drawbar_pull: return "drawbar_pull";
    case Quantity::dp_over_w: return "dp_over_w";
    case Quantity::torque: return "torque";
    case Quantity::t_over_wr: return "t_over_wr";
    case Quantity::sinkage: return "sinkage";
  }
  return "?";
}

Quantity quantity(const std::string& name) {
  for (Quantity q : {Quantity::drawbar_pull, Quantity::dp_over_w, Quantity::torque, Quantity::t_over_wr, Quantity::sinkage})
    if (name == to_string(q)) return q;
  throw std::invalid_argument("unknown quantity '" + name + "' (drawbar_pull, dp_over_w, torque, t_over_wr, sinkage)");
}

std::vector<double> Model::start(const std::vector<Point>&) const {
  std::vector<double> s;
  for (const ParamInfo& p : params()) s.push_back(p.start);
  return s;
}

std::unique_ptr<Model> polynomial(int degree) { return std::make_unique<Polynomial>(degree); }
std::unique_ptr<Model> saturating() { return std::make_unique<Saturating>(); }
std::unique_ptr<Model> bekker(const Wheel& wheel, bool per_load, double cohesion, const std::vector<Point>& data) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Point& x : data) lo = std::min(lo, x.load), hi = std::max(hi, x.load);
  return std::make_unique<Bekker>(wheel, per_load, cohesion, hi > 1.01 * lo);
}
std::unique_ptr<Model> wong_reece_model(const Wheel& wheel, Quantity q, const Soil& fixed, double norm_radius) {
  return std::make_unique<WongReece>(wheel, q, fixed, norm_radius);
}

FitResult fit(const Model& m, const std::vector<Point>& data, const FitOptions& o) {
  // Ceres reports through glog; what matters reaches the caller in the result instead.
  static const bool quiet = [] {
    FLAGS_minloglevel = google::GLOG_FATAL;
    FLAGS_logtostderr = true;
    return true;
  }();
  (void)quiet;
  check(m, data);
  if (o.loss != "none" && o.loss != "huber" && o.loss != "cauchy")
    throw std::invalid_argument("loss '" + o.loss + "' must be none, huber or cauchy");
  FitResult r;
  r.model = m.name();
  r.equation = m.equation();
  r.info = m.params();
  const int k = static_cast<int>(r.info.size()), n = static_cast<int>(data.size());
  r.points = n;
  r.params = m.start(data);
  for (int j = 0; j < k; ++j) r.params[j] = std::clamp(r.params[j], r.info[j].lo, r.info[j].hi);

  ceres::Problem problem;
  double* block = r.params.data();
  for (const Point& x : data) {
    auto* cost = new ceres::DynamicNumericDiffCostFunction<Residual, ceres::CENTRAL>(new Residual{&m, x, k});
    cost->AddParameterBlock(k);
    cost->SetNumResiduals(1);
    ceres::LossFunction* loss = nullptr;
    if (o.loss == "huber") loss = new ceres::HuberLoss(o.loss_scale);
    if (o.loss == "cauchy") loss = new ceres::CauchyLoss(o.loss_scale);
    problem.AddResidualBlock(cost, loss, block);
  }
  for (int j = 0; j < k; ++j) {
    if (std::isfinite(r.info[j].lo)) problem.SetParameterLowerBound(block, j, r.info[j].lo);
    if (std::isfinite(r.info[j].hi)) problem.SetParameterUpperBound(block, j, r.info[j].hi);
  }
  ceres::Solver::Options so;
  so.max_num_iterations = o.max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.message = summary.message;

  // Metrics in the data's units, and chi^2 in standard errors.
  double ss_res = 0, ss_tot = 0, mean = 0;
  for (const Point& x : data) mean += x.value / n;
  for (const Point& x : data) {
    const double res = x.value - m.value(r.params, x);
    r.residuals.push_back(res);
    ss_res += res * res;
    ss_tot += (x.value - mean) * (x.value - mean);
    r.chi2 += res * res / (x.se * x.se);
  }
  r.rmse = std::sqrt(ss_res / n);
  r.r2 = ss_tot > 0 ? 1 - ss_res / ss_tot : 1.0;
  r.aicc = n - k - 1 > 0 ? r.chi2 + 2.0 * k + 2.0 * k * (k + 1) / (n - k - 1) : kInf;

  // Standard errors: the covariance of the weighted problem, scaled by the reduced chi^2 so
  // that they reflect the scatter seen as well as the jobs' own errors.
  ceres::Covariance::Options co;
  // A rank-deficient problem has no covariance: it is reported as such, not truncated to
  // an optimistic one.
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = 0;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks{{block, block}};
  r.covariance = Eigen::MatrixXd::Constant(k, k, std::numeric_limits<double>::quiet_NaN());
  r.se.assign(static_cast<std::size_t>(k), std::numeric_limits<double>::quiet_NaN());
  if (cov.Compute(blocks, &problem)) {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(k, k);
    cov.GetCovarianceBlock(block, block, c.data());
    const double scale = n > k ? r.chi2 / (n - k) : 1.0;
    r.covariance = c * scale;
    r.covariance_ok = r.covariance.allFinite();
    for (int j = 0; j < k; ++j) r.se[static_cast<std::size_t>(j)] = std::sqrt(std::max(0.0, r.covariance(j, j)));
  }
  return r;
}

std::pair<double, double> FitResult::predict(const Model& m, const Point& x) const {
  const double y = m.value(params, x);
  if (!covariance_ok) return {y, std::numeric_limits<double>::quiet_NaN()};
  const int k = static_cast<int>(params.size());
  Eigen::VectorXd g(k);
  for (int j = 0; j < k; ++j) {
    std::vector<double> up = params, down = params;
    const double h = 1e-6 * std::max(1.0, std::fabs(params[static_cast<std::size_t>(j)]));
    up[static_cast<std::size_t>(j)] += h, down[static_cast<std::size_t>(j)] -= h;
    g(j) = (m.value(up, x) - m.value(down, x)) / (2 * h);
  }
  return {y, std::sqrt(std::max(0.0, g.dot(covariance * g)))};
}

double loo_rmse(const Model& m, const std::vector<Point>& data, const FitOptions& o) {
  double sum = 0;
  for (std::size_t leave = 0; leave < data.size(); ++leave) {
    std::vector<Point> rest;
    for (std::size_t j = 0; j < data.size(); ++j)
      if (j != leave) rest.push_back(data[j]);
    const FitResult f = fit(m, rest, o);
    const double e = data[leave].value - m.value(f.params, data[leave]);
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(data.size()));
}

int choose_degree(const std::vector<Point>& data, bool by_cv, const FitOptions& o) {
  std::set<double> slips;
  for (const Point& x : data) slips.insert(x.slip);
  const int top = std::min<int>(5, static_cast<int>(slips.size()) - 2 - (by_cv ? 1 : 0));
  if (top < 1)
    throw std::invalid_argument(std::string("choosing a polynomial degree") + (by_cv ? " by leave-one-out" : "") + " needs " +
                                std::to_string(by_cv ? 4 : 3) + " or more distinct slips (" + std::to_string(slips.size()) + " given)");
  int best = 1;
  double best_score = kInf;
  for (int d = 1; d <= top; ++d) {
    const auto m = polynomial(d);
    const double score = by_cv ? loo_rmse(*m, data, o) : fit(*m, data, o).aicc;
    if (score < best_score) best_score = score, best = d;
  }
  return best;
}

}  // namespace fitting
