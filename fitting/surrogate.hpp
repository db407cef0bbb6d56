// Surrogate tables: one fitted curve in slip per group of a study (the best of the
// polynomial and the saturating curve by AICc), and linear interpolation across the groups'
// other swept values, with its accuracy measured by cross-validation.
#pragma once

#include <string>
#include <vector>

#include "fitting/fit.hpp"

namespace fitting {

struct SurrogateGroup {
  std::string key;            // "gravity=1.63 charge_scale=1"
  std::vector<double> at;     // its value on each axis
  std::vector<Point> points;  // its jobs
};

// A group's curve as stored: the model by name ("poly2", "saturating"), its parameters and
// their covariance (row-major, empty when not available).
struct SurrogateCurve {
  std::string key, model;
  std::vector<double> at, params, covariance;
  double slip_min = 0, slip_max = 1;
  int points = 0;
};

struct SurrogatePrediction {
  double value = 0, se = 0;
  bool extrapolation = false;
  std::string note;  // why it is an extrapolation, or which groups it came from
};

class Surrogate {
 public:
  // Fits every group (throws std::invalid_argument naming a group that cannot be fitted)
  // and cross-validates: leave-one-job-out within groups, leave-one-group-out across them.
  static Surrogate build(const std::vector<std::string>& axes, const std::vector<SurrogateGroup>& groups, bool with_saturating,
                         const FitOptions& o = {});
  // From stored curves (no cross-validation is redone).
  Surrogate(std::vector<std::string> axes, std::vector<SurrogateCurve> curves, double loo_job, double loo_group);

  // The value at slip and the axes' values: the curves of the groups nearest in the axes'
  // spread-normalised units, blended linearly (barycentric weights of a least-squares plane
  // through as many groups as there are independent directions, plus one).
  SurrogatePrediction predict(double slip, const std::vector<double>& at) const;

  const std::vector<std::string>& axes() const { return axes_; }
  const std::vector<SurrogateCurve>& curves() const { return curves_; }
  double loo_job_rmse() const { return loo_job_; }      // NaN when no group had enough jobs
  double loo_group_rmse() const { return loo_group_; }  // NaN with a single group

 private:
  Surrogate() = default;
  std::vector<std::string> axes_;
  std::vector<SurrogateCurve> curves_;
  double loo_job_ = 0, loo_group_ = 0;
};

// A curve's value and standard error at slip (delta method through its covariance).
std::pair<double, double> evaluate(const SurrogateCurve& c, double slip);

// The model a stored curve names. Throws std::invalid_argument for an unknown name.
std::unique_ptr<Model> model_by_name(const std::string& name);

}  // namespace fitting
