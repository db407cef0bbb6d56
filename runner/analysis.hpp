// A study's finished jobs as the fits, the surrogate and the report read them: each job's
// parameters as text, its steady-state figures as fitting points, grouped by swept values.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "db/store.hpp"
#include "fitting/fit.hpp"
#include "fitting/surrogate.hpp"

namespace runner {

// The quantities fitted and reported, in the order tables list them.
extern const std::vector<fitting::Quantity> kQuantities;
const char* unit_of(fitting::Quantity q);  // N, N m, m or - (the normalised ones)

struct Job {
  db::StudyResult r;
  std::map<std::string, std::string> p;  // every parameter's value as text (param_texts)
  double slip = 0, rim = 0;              // rim radius, m
};

struct Loaded {
  std::vector<Job> done;
  std::vector<std::string> skipped;  // labels of jobs not done, with their status and error
  std::vector<Job> not_done;         // those jobs themselves
};

Loaded load(db::Store& store, const std::string& study);

// A results column of a job; NaN when the job has none.
double number(const Job& j, const std::string& column);
// The job's figure of q with its standard error (block averaging), slip, load and sinkage.
fitting::Point point(const Job& j, fitting::Quantity q);
// "gravity=1.63 charge_scale=1" from the job's values of the keys; "all" with none.
std::string group_key(const Job& j, const std::vector<std::string>& by);
// Per slip: the replicates' mean and its standard error.
std::map<double, std::pair<double, double>> per_slip(const std::vector<const Job*>& jobs, fitting::Quantity q);

// The study's sweep keys less slip and seed (the groups of fits and surrogates).
std::vector<std::string> group_keys(db::Store& store, const std::string& study);
// The same, refusing keys that are not numbers (a surrogate interpolates across them).
std::vector<std::string> surrogate_axes(db::Store& store, const std::string& study);

// One surrogate per quantity from the finished jobs (nothing stored). left: jobs without a
// usable standard error, per quantity.
std::vector<db::SurrogateRow> build_surrogates(const Loaded& l, const std::vector<std::string>& axes,
                                               const std::vector<fitting::Quantity>& qs,
                                               std::map<std::string, std::vector<std::string>>* left = nullptr);
fitting::Surrogate surrogate_of(const db::SurrogateRow& r);
fitting::SurrogateCurve surrogate_curve_of(const db::SurrogateCurveRow& c);  // a stored curve, its lists parsed

// The surrogate on the export grid: every group's curve at slip 0, 0.05, ..., 1.
struct SurrogateGridPoint {
  const fitting::SurrogateCurve* curve;
  double slip;
  fitting::SurrogatePrediction p;
};
std::vector<SurrogateGridPoint> surrogate_grid(const fitting::Surrogate& s);
// The grid as CSV, with the cross-validated errors in its comment lines.
std::string surrogate_csv(const std::string& study, const std::vector<db::SurrogateRow>& rows);

std::string join_numbers(const std::vector<double>& v);  // 17 significant digits, comma separated
std::vector<double> split_numbers(const std::string& s);
std::string fmt(double v);  // 4 significant digits

}  // namespace runner
