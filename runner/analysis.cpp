// A study's finished jobs as the fits, the surrogate and the report read them.
#include "runner/analysis.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "runner/study.hpp"
#include "runner/text.hpp"

namespace runner {

using fitting::Quantity;

const std::vector<Quantity> kQuantities{Quantity::drawbar_pull, Quantity::dp_over_w, Quantity::torque, Quantity::t_over_wr,
                                        Quantity::sinkage};

Loaded load(db::Store& store, const std::string& study) {
  Loaded l;
  for (db::StudyResult& r : store.study_results(study)) {
    Job j;
    const WheelInputs in = inputs_from_params(r.params);
    j.p = param_texts(in);
    j.slip = in.test.slip;
    j.rim = 0.5 * in.test.wheel.diameter;
    if (r.status != "done") {
      l.skipped.push_back(r.label + " (" + r.status + (r.error.empty() ? "" : ": " + r.error) + ")");
      j.r = std::move(r);
      l.not_done.push_back(std::move(j));
      continue;
    }
    j.r = std::move(r);
    l.done.push_back(std::move(j));
  }
  return l;
}

double number(const Job& j, const std::string& column) {
  const auto it = j.r.numbers.find(column);
  return it == j.r.numbers.end() ? std::nan("") : it->second;
}

fitting::Point point(const Job& j, Quantity q) {
  fitting::Point x;
  x.slip = j.slip;
  x.load = number(j, "load_N");
  x.sinkage = number(j, "sinkage_m_mean");
  x.label = j.r.label;
  switch (q) {
    case Quantity::drawbar_pull: x.value = number(j, "drawbar_pull_N_mean"), x.se = number(j, "drawbar_pull_N_se"); break;
    case Quantity::dp_over_w: x.value = number(j, "dp_over_w"), x.se = number(j, "drawbar_pull_N_se") / x.load; break;
    case Quantity::torque: x.value = number(j, "torque_Nm_mean"), x.se = number(j, "torque_Nm_se"); break;
    case Quantity::t_over_wr: x.value = number(j, "t_over_wr"), x.se = number(j, "torque_Nm_se") / (x.load * j.rim); break;
    case Quantity::sinkage: x.value = number(j, "sinkage_m_mean"), x.se = number(j, "sinkage_m_se"); break;
  }
  return x;
}

std::string group_key(const Job& j, const std::vector<std::string>& by) {
  std::string k;
  for (const std::string& b : by) k += (k.empty() ? "" : " ") + b + "=" + j.p.at(b);
  return k.empty() ? "all" : k;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::map<double, std::pair<double, double>> per_slip(const std::vector<const Job*>& jobs, Quantity q) {
  std::map<double, std::vector<fitting::Point>> by;
  for (const Job* j : jobs) by[j->slip].push_back(point(*j, q));
  std::map<double, std::pair<double, double>> out;
  for (const auto& [slip, pts] : by) {
    double m = 0, v = 0;
    for (const auto& p : pts) m += p.value / pts.size(), v += p.se * p.se;
    out[slip] = {m, std::sqrt(v) / pts.size()};
  }
  return out;
}

std::string join_numbers(const std::vector<double>& v) {
  std::string s;
  for (std::size_t k = 0; k < v.size(); ++k) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v[k]);
    s += (k ? "," : "") + std::string(b);
  }
  return s;
}

std::vector<double> split_numbers(const std::string& s) {
  std::vector<double> v;
  for (const std::string& t : split_fields(s, ',')) v.push_back(std::stod(t));
  return v;
}

const char* unit_of(Quantity q) {
  switch (q) {
    case Quantity::drawbar_pull: return "N";
    case Quantity::torque: return "N m";
    case Quantity::sinkage: return "m";
    default: return "-";
  }
}

std::vector<std::string> group_keys(db::Store& store, const std::string& study) {
  std::vector<std::string> keys;
  for (const std::string& k : parse_study(store.study(study)->spec, study, kNoJobLimit).swept)
    if (k != "slip" && k != "seed") keys.push_back(k);
  return keys;
}

std::vector<std::string> surrogate_axes(db::Store& store, const std::string& study) {
  std::vector<std::string> axes;
  for (const std::string& k : group_keys(store, study)) {
    const ParamDef* d = find_param(k);
    if (d->kind != ParamDef::Kind::number && d->kind != ParamDef::Kind::integer)
      throw std::invalid_argument("surrogate: the study sweeps '" + k + "', which is not a number and cannot be interpolated");
    axes.push_back(k);
  }
  return axes;
}

fitting::SurrogateCurve surrogate_curve_of(const db::SurrogateCurveRow& c) {
  fitting::SurrogateCurve x;
  x.key = c.group_key, x.model = c.model, x.at = split_numbers(c.at), x.params = split_numbers(c.params);
  x.covariance = split_numbers(c.covariance), x.slip_min = c.slip_min, x.slip_max = c.slip_max, x.points = c.points;
  return x;
}

fitting::Surrogate surrogate_of(const db::SurrogateRow& r) {
  std::vector<fitting::SurrogateCurve> curves;
  for (const db::SurrogateCurveRow& c : r.curves) curves.push_back(surrogate_curve_of(c));
  return fitting::Surrogate(split_fields(r.axes, ','), curves, r.loo_job_rmse, r.loo_group_rmse);
}

std::vector<db::SurrogateRow> build_surrogates(const Loaded& l, const std::vector<std::string>& axes, const std::vector<Quantity>& qs,
                                               std::map<std::string, std::vector<std::string>>* left) {
  std::vector<db::SurrogateRow> rows;
  for (Quantity q : qs) {
    std::map<std::string, fitting::SurrogateGroup> groups;
    for (const Job& j : l.done) {
      const fitting::Point p = point(j, q);
      if (!std::isfinite(p.value) || !(p.se > 0)) {
        if (left) (*left)[fitting::to_string(q)].push_back(j.r.label);
        continue;
      }
      const std::string key = group_key(j, axes);
      fitting::SurrogateGroup& g = groups[key];
      g.key = key;
      g.at.clear();
      for (const std::string& a : axes) g.at.push_back(std::stod(j.p.at(a)));
      g.points.push_back(p);
    }
    std::vector<fitting::SurrogateGroup> list;
    for (auto& [k, g] : groups) list.push_back(g);
    const fitting::Surrogate s = fitting::Surrogate::build(axes, list, q != Quantity::sinkage);
    db::SurrogateRow row;
    row.quantity = fitting::to_string(q);
    for (std::size_t k = 0; k < axes.size(); ++k) row.axes += (k ? "," : "") + axes[k];
    row.loo_job_rmse = s.loo_job_rmse(), row.loo_group_rmse = s.loo_group_rmse();
    for (const fitting::SurrogateCurve& c : s.curves())
      row.curves.push_back({c.key, join_numbers(c.at), c.model, join_numbers(c.params), join_numbers(c.covariance), c.slip_min, c.slip_max,
                            c.points});
    rows.push_back(row);
  }
  return rows;
}

std::vector<SurrogateGridPoint> surrogate_grid(const fitting::Surrogate& s) {
  std::vector<SurrogateGridPoint> out;
  for (const fitting::SurrogateCurve& c : s.curves())
    for (int k = 0; k <= 20; ++k) out.push_back({&c, 0.05 * k, s.predict(0.05 * k, c.at)});
  return out;
}

std::string surrogate_csv(const std::string& study, const std::vector<db::SurrogateRow>& rows) {
  std::string csv = "# regolith surrogate of study '" + study + "', regolith 0.1.0; value = curve of the group at the slip, se its standard error\n";
  if (rows.empty()) return csv + "# no surrogate (regolith surrogate build " + study + ")\nquantity,unit,group,slip,value,se,extrapolation\n";
  for (const db::SurrogateRow& r : rows) {
    const auto either = [](double v) { return std::isfinite(v) ? fmt(v) : std::string("not available"); };
    csv += "# " + r.quantity + ": cross-validated error (" + unit_of(fitting::quantity(r.quantity)) + ") " + either(r.loo_job_rmse) +
           " leaving out one job, " + either(r.loo_group_rmse) + " leaving out one group\n";
  }
  const std::vector<std::string> axes = split_fields(rows.front().axes, ',');
  csv += "quantity,unit,group";
  for (const std::string& a : axes) csv += "," + a;
  csv += ",slip,value,se,extrapolation\n";
  for (const db::SurrogateRow& r : rows) {
    const fitting::Surrogate s = surrogate_of(r);
    const char* unit = unit_of(fitting::quantity(r.quantity));
    for (const SurrogateGridPoint& g : surrogate_grid(s)) {
      char b[256];
      csv += r.quantity + "," + unit + ",\"" + g.curve->key + "\"";
      for (double v : g.curve->at) std::snprintf(b, sizeof b, ",%.10g", v), csv += b;
      std::snprintf(b, sizeof b, ",%.3f,%.10g,%.6g,%d\n", g.slip, g.p.value, g.p.se, g.p.extrapolation ? 1 : 0);
      csv += b;
    }
  }
  return csv;
}

}  // namespace runner
