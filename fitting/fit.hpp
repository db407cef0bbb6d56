// Traction-curve models fitted with Ceres: a polynomial in slip, the saturating traction
// curve, Bekker-Janosi thrust less compaction resistance, and the Wong-Reece rigid wheel.
// Every fit weights each point by its standard error, keeps parameters inside physical
// bounds, reports each parameter's standard error from ceres::Covariance, and says whether
// Ceres converged.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "fitting/terramech.hpp"

namespace fitting {

// One job's steady-state figure: slip, value, standard error, and (for the terramechanics
// models) the job's load and measured sinkage.
struct Point {
  double slip = 0;
  double value = 0;
  double se = 0;
  double load = 0;     // W g, N
  double sinkage = 0;  // m
  std::string label;   // names the job in messages
};

// What a curve describes; the terramechanics models predict the dimensional forces.
enum class Quantity { drawbar_pull, dp_over_w, torque, t_over_wr, sinkage };
const char* to_string(Quantity q);
Quantity quantity(const std::string& name);  // throws std::invalid_argument listing the names

struct ParamInfo {
  std::string name, unit;
  double lo, hi, start;
};

class Model {
 public:
  virtual ~Model() = default;
  virtual std::string name() const = 0;
  virtual std::string equation() const = 0;
  virtual std::vector<ParamInfo> params() const = 0;
  // The model's value at a point (slip, and load/sinkage where the model uses them).
  virtual double value(const std::vector<double>& p, const Point& x) const = 0;
  // Starting values from the data (defaults: ParamInfo::start).
  virtual std::vector<double> start(const std::vector<Point>& data) const;
};

// y = sum_k a_k i^k, k = 0..degree.
std::unique_ptr<Model> polynomial(int degree);
// y = a (1 - exp(-i / i0)) - b.
std::unique_ptr<Model> saturating();
// DP = (A c + W tan phi) [1 - K/(i L) (1 - exp(-i L/K))] - R_c, with L the contact arc of
// the job's measured sinkage and A = b L; fitted phi, K, R_c, and c when the data hold more
// than one load (at one load c and phi are not separable: c is held at `cohesion`, Pa).
std::unique_ptr<Model> bekker(const Wheel& wheel, bool per_load, double cohesion, const std::vector<Point>& data);
// Wong-Reece: DP (or T, or sinkage) of the wheel under the job's load at its slip, with
// theta1 solved from the load; fitted kphi, phi, K (n, kc, c, c1, c2 held at `fixed`).
// T/(W r) is normalised by norm_radius (the rim radius, as the jobs report it; 0 = the wheel's).
std::unique_ptr<Model> wong_reece_model(const Wheel& wheel, Quantity q, const Soil& fixed, double norm_radius = 0);

struct FitOptions {
  std::string loss = "none";  // none, huber or cauchy
  double loss_scale = 2.0;    // in standard errors
  int max_iterations = 500;
};

struct FitResult {
  std::string model, equation;
  std::vector<ParamInfo> info;
  std::vector<double> params, se;
  Eigen::MatrixXd covariance;
  bool converged = false;
  bool covariance_ok = false;
  std::string message;           // Ceres's termination message
  int points = 0;
  double chi2 = 0, rmse = 0, r2 = 0, aicc = 0;
  std::vector<double> residuals;  // data - model, in the data's units
  // Value and standard error of the fitted curve at x (delta method through the covariance).
  std::pair<double, double> predict(const Model& m, const Point& x) const;
};

// Throws std::invalid_argument for unusable data: fewer points than parameters, a single
// slip, a value or standard error that is not finite (naming the point).
FitResult fit(const Model& m, const std::vector<Point>& data, const FitOptions& o = {});

// The polynomial degree (1..5, and below the number of points less one) with the lowest
// AICc, or with the lowest leave-one-out error when by_cv.
int choose_degree(const std::vector<Point>& data, bool by_cv, const FitOptions& o = {});
// Leave-one-out prediction error (root mean square) of a model over the data.
double loo_rmse(const Model& m, const std::vector<Point>& data, const FitOptions& o = {});

}  // namespace fitting
