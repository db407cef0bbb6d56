// `regolith fit`, `compare` and `terramech`: traction curves fitted to a study's results,
// two groups of a study side by side (and through the granular scaling law), and the
// classical terramechanics models evaluated forward.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "db/store.hpp"
#include "fitting/fit.hpp"
#include "fitting/terramech.hpp"
#include "fitting/surrogate.hpp"
#include "runner/analysis.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/files.hpp"
#include "runner/json.hpp"
#include "runner/study.hpp"
#include "runner/text.hpp"

namespace runner {
namespace {

constexpr double kPi = std::numbers::pi;
using fitting::Quantity;

}  // namespace

void run_fit(const FitCommand& o) {
  db::Store store = db::Store::open(o.db, false);
  const Loaded l = load(store, o.study);
  if (l.done.empty()) throw std::invalid_argument("study '" + o.study + "' has no finished jobs to fit (regolith run first)");
  std::vector<std::string> by;
  if (!o.by.empty()) {
    by = split_fields(o.by, ',');
    for (const std::string& b : by)
      if (!find_param(b)) throw std::invalid_argument("--by: '" + b + "' is not a study key (regolith study keys lists them)");
  } else {
    // The study's own sweep keys, less slip and seed.
    const auto info = store.study(o.study);
    for (const std::string& k : parse_study(info->spec, o.study, kNoJobLimit).swept)
      if (k != "slip" && k != "seed") by.push_back(k);
  }
  std::vector<Quantity> qs;
  if (o.quantities == "all") qs = kQuantities;
  else
    for (const std::string& q : split_fields(o.quantities, ',')) qs.push_back(fitting::quantity(q));
  std::set<std::string> models;
  for (const std::string& m : split_fields(o.models == "all" ? "poly,saturating,bekker,wong-reece" : o.models, ',')) {
    if (m != "poly" && m != "saturating" && m != "bekker" && m != "wong-reece")
      throw std::invalid_argument("--model: '" + m + "' must be poly, saturating, bekker, wong-reece or all");
    models.insert(m);
  }
  if (o.radius != "rim" && o.radius != "lug-tip") throw std::invalid_argument("--radius must be rim or lug-tip");
  const fitting::Soil held = fitting::builtin_soil(o.soil);
  if (o.loss != "none" && o.loss != "huber" && o.loss != "cauchy")
    throw std::invalid_argument("--loss = '" + o.loss + "' must be none, huber or cauchy");
  int fixed_degree = 0;
  if (o.degree != "aicc" && o.degree != "cv") {
    fixed_degree = static_cast<int>(parse_number(o.degree, "--degree"));
    if (fixed_degree < 1 || fixed_degree > 5 || std::to_string(fixed_degree) != o.degree)
      throw std::invalid_argument("--degree = '" + o.degree + "' must be aicc, cv or a whole number within 1-5");
  }
  fitting::FitOptions fo;
  fo.loss = o.loss;

  std::map<std::string, std::vector<const Job*>> groups;
  for (const Job& j : l.done) groups[group_key(j, by)].push_back(&j);
  std::vector<db::FitRow> rows;
  Json json;
  json.begin_array();
  if (o.format == "table") {
    if (!l.skipped.empty()) {
      std::printf("left out (not done):\n");
      for (const std::string& s : l.skipped) std::printf("  %s\n", s.c_str());
    }
    std::printf("%-36s %-12s %-10s %6s %10s %10s  %s\n", "group", "quantity", "model", "R2", "RMSE", "AICc", "parameters +- standard error");
  }
  std::string skipped_json;
  {
    Json s;
    s.begin_array();
    for (const std::string& k : l.skipped) s.value(std::string_view(k));
    s.end_array();
    skipped_json = s.str();
  }
  for (const auto& [key, jobs] : groups) {
    const Job& first = *jobs.front();
    const WheelInputs in = inputs_from_params(first.r.params);
    fitting::Wheel wheel{0.5 * in.test.wheel.diameter + (o.radius == "lug-tip" && in.test.wheel.lugs > 0 ? in.test.wheel.lug_height : 0),
                         in.test.wheel.width};
    for (Quantity q : qs) {
      std::vector<fitting::Point> pts;
      for (const Job* j : jobs) pts.push_back(point(*j, q));
      std::vector<std::unique_ptr<fitting::Model>> ms;
      std::vector<std::string> failures;
      try {
        if (models.count("poly"))
          ms.push_back(fitting::polynomial(fixed_degree == 0 ? fitting::choose_degree(pts, o.degree == "cv", fo) : fixed_degree));
      } catch (const std::exception& e) {
        failures.push_back(std::string("poly: ") + e.what());
      }
      if (models.count("saturating") && q != Quantity::sinkage) ms.push_back(fitting::saturating());
      if (models.count("bekker") && (q == Quantity::drawbar_pull || q == Quantity::dp_over_w))
        ms.push_back(fitting::bekker(wheel, q == Quantity::dp_over_w, o.cohesion >= 0 ? o.cohesion : held.c, pts));
      if (models.count("wong-reece")) ms.push_back(fitting::wong_reece_model(wheel, q, held, 0.5 * in.test.wheel.diameter));
      for (const auto& m : ms) {
        fitting::FitResult f;
        try {
          fitting::FitOptions mo = fo;
          if (m->name() == "wong-reece") mo.max_iterations = 100;  // each evaluation solves the load balance
          f = fitting::fit(*m, pts, mo);
        } catch (const std::exception& e) {
          failures.push_back(m->name() + ": " + e.what());
          continue;
        }
        double loo = std::nan("");
        if (m->name() != "wong-reece" && pts.size() > m->params().size() + 1) {
          try {
            loo = fitting::loo_rmse(*m, pts, fo);
          } catch (const std::exception&) {
          }
        }
        db::FitRow row;
        row.group_key = key, row.quantity = fitting::to_string(q), row.model = f.model, row.equation = f.equation;
        row.points = f.points, row.rmse = f.rmse, row.r2 = f.r2, row.aicc = f.aicc, row.chi2 = f.chi2, row.loo_rmse = loo;
        row.converged = f.converged, row.message = f.message, row.skipped = skipped_json;
        Json pj;
        pj.begin_object();
        std::string text;
        for (std::size_t k = 0; k < f.params.size(); ++k) {
          pj.key(f.info[k].name).begin_array().value(f.params[k]).value(f.se[k]).value(std::string_view(f.info[k].unit)).end_array();
          text += f.info[k].name + " " + fmt(f.params[k]) + " +- " + fmt(f.se[k]) + (f.info[k].unit.empty() ? "" : " " + f.info[k].unit) +
                  (k + 1 < f.params.size() ? ", " : "");
        }
        pj.end_object();
        row.params = pj.str();
        Json cj;
        if (f.covariance_ok) {
          cj.begin_array();
          for (int a = 0; a < f.covariance.rows(); ++a) {
            cj.begin_array();
            for (int b = 0; b < f.covariance.cols(); ++b) cj.value(f.covariance(a, b));
            cj.end_array();
          }
          cj.end_array();
        } else {
          cj.value(std::nan(""));
        }
        row.covariance = cj.str();
        Json rj;
        rj.begin_array();
        for (std::size_t k = 0; k < pts.size(); ++k) rj.begin_array().value(pts[k].slip).value(f.residuals[k]).end_array();
        rj.end_array();
        row.residuals = rj.str();
        rows.push_back(row);
        if (o.format == "json") {
          json.begin_object().field("group", key).field("quantity", row.quantity).field("model", row.model).field("equation", row.equation);
          json.key("params").begin_object();
          for (std::size_t k = 0; k < f.params.size(); ++k)
            json.key(f.info[k].name).begin_object().field("value", f.params[k]).field("se", f.se[k]).field("unit", f.info[k].unit).end_object();
          json.end_object().field("points", f.points).field("rmse", f.rmse).field("r2", f.r2).field("aicc", f.aicc).field("loo_rmse", loo);
          json.field("converged", f.converged).field("covariance_ok", f.covariance_ok).field("message", f.message).end_object();
        } else if (o.format == "table") {
          std::printf("%-36.36s %-12s %-10s %6.3f %10.4g %10.4g  %s%s%s\n", key.c_str(), row.quantity.c_str(), row.model.c_str(), f.r2,
                      f.rmse, f.aicc, text.c_str(), f.converged ? "" : "  [Ceres did not converge: ", f.converged ? "" : (f.message + "]").c_str());
        }
      }
      for (const std::string& e : failures) {
        if (o.format == "table") std::printf("%-36.36s %-12s not fitted: %s\n", key.c_str(), fitting::to_string(q), e.c_str());
        else json.begin_object().field("group", key).field("quantity", fitting::to_string(q)).field("not_fitted", e).end_object();
      }
    }
  }
  for (const std::string& k : l.skipped) json.begin_object().field("skipped_job", k).end_object();
  json.end_array();
  store.put_fits(o.study, rows);
  if (o.format == "json") std::printf("%s\n", json.str().c_str());
  else if (o.format == "table") std::printf("%zu fits stored in %s (table fits)\n", rows.size(), o.db.c_str());
}

namespace {

// Jobs whose parameters match every "key=value" of a selector.
std::vector<const Job*> select(const Loaded& l, const std::string& selector, const std::string& option) {
  std::vector<std::pair<std::string, std::string>> want;
  for (const std::string& kv : split_fields(selector, ',')) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw std::invalid_argument(option + ": '" + kv + "' must be key=value");
    const std::string k = kv.substr(0, eq);
    if (!find_param(k)) throw std::invalid_argument(option + ": '" + k + "' is not a study key");
    want.emplace_back(k, kv.substr(eq + 1));
  }
  std::vector<const Job*> out;
  for (const Job& j : l.done) {
    bool ok = true;
    for (const auto& [k, v] : want) {
      const std::string& have = j.p.at(k);
      char* end = nullptr;
      const double a = std::strtod(v.c_str(), &end);
      const bool numeric = end && *end == 0 && !v.empty();
      ok = ok && (have == v || have == "\"" + v + "\"" || (numeric && std::strtod(have.c_str(), nullptr) == a));
    }
    if (ok) out.push_back(&j);
  }
  if (out.empty()) throw std::invalid_argument(option + " " + selector + " matches no finished job of the study");
  return out;
}

struct CompareCommand {
  std::string db = "regolith.db", study, a, b, scaling = "none", format = "table";
  double sigma = 2.0;
};

void run_compare(const CompareCommand& o) {
  db::Store store = db::Store::open(o.db, false);
  const Loaded l = load(store, o.study);
  const auto ja = select(l, o.a, "--a"), jb = select(l, o.b, "--b");
  if (o.scaling != "none" && o.scaling != "gsl") throw std::invalid_argument("--scaling must be none or gsl");
  const WheelInputs ia = inputs_from_params(ja.front()->r.params), ib = inputs_from_params(jb.front()->r.params);
  const double ga = ia.gravity, gb = ib.gravity, ratio = gb / ga;
  const double wa = ia.rpm * ia.speed_scale, wb = ib.rpm * ib.speed_scale;
  Json json;
  json.begin_object().field("a", o.a).field("b", o.b).field("sigma", o.sigma).key("rows").begin_array();
  if (o.format == "table") {
    std::printf("a: %s (%zu jobs)   b: %s (%zu jobs)   differs: |b - a| > %.3g x combined standard error\n", o.a.c_str(), ja.size(),
                o.b.c_str(), jb.size(), o.sigma);
    if (o.scaling == "gsl")
      std::printf("granular scaling law a -> b: forces and torques x g_b/g_a = %.4g, sinkage and DP/W, T/(W r) x 1, with omega x "
                  "sqrt(g_b/g_a) = %.4g (the jobs ran at omega_b/omega_a = %.4g%s)\n",
                  ratio, std::sqrt(ratio), wb / wa, std::fabs(wb / wa - std::sqrt(ratio)) > 1e-3 ? ": the law's speed condition is not met" : "");
    std::printf("%-12s %5s %22s %22s %11s %7s%s\n", "quantity", "slip", "a", "b", "b - a", "z", o.scaling == "gsl" ? "   GSL(a) -> b: predicted, z" : "");
  }
  for (Quantity q : kQuantities) {
    const auto pa = per_slip(ja, q), pb = per_slip(jb, q);
    const bool force = q == Quantity::drawbar_pull || q == Quantity::torque;
    for (const auto& [slip, vb] : pb) {
      const auto it = pa.find(slip);
      if (it == pa.end()) continue;
      const auto va = it->second;
      const double d = vb.first - va.first, comb = std::hypot(va.second, vb.second), z = comb > 0 ? d / comb : 0;
      const double pred = va.first * (force ? ratio : 1.0), pse = va.second * (force ? ratio : 1.0);
      const double zg = std::hypot(pse, vb.second) > 0 ? (vb.first - pred) / std::hypot(pse, vb.second) : 0;
      if (o.format == "json") {
        json.begin_object().field("quantity", fitting::to_string(q)).field("slip", slip).field("a", va.first).field("a_se", va.second);
        json.field("b", vb.first).field("b_se", vb.second).field("difference", d).field("z", z).field("differs", std::fabs(z) > o.sigma);
        if (o.scaling == "gsl") json.field("gsl_predicted_b", pred).field("gsl_z", zg);
        json.end_object();
      } else {
        char a[64], b[64], g[80] = "";
        std::snprintf(a, sizeof a, "%.4g +- %.2g", va.first, va.second);
        std::snprintf(b, sizeof b, "%.4g +- %.2g", vb.first, vb.second);
        if (o.scaling == "gsl") std::snprintf(g, sizeof g, "   %.4g, %+.1f%s", pred, zg, std::fabs(zg) > o.sigma ? " departs" : "");
        std::printf("%-12s %5.2f %22s %22s %11.4g %+7.1f%s%s\n", fitting::to_string(q), slip, a, b, d, z,
                    std::fabs(z) > o.sigma ? " differs" : "        ", g);
      }
    }
  }
  json.end_array().end_object();
  if (o.format == "json") std::printf("%s\n", json.str().c_str());
}

struct TerramechCommand {
  std::string model = "wong-reece", soil = "carrier-lunar", slips = "0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9", format = "table";
  double diameter = 0.22, width = 0.16, load_kg = 11.8, gravity = 1.63;
  double kc = -1, kphi = -1, n = -1, c = -1, phi_deg = -1, K = -1;
};

void run_terramech(const TerramechCommand& o) {
  fitting::Soil s = fitting::builtin_soil(o.soil);
  if (o.kc >= 0) s.kc = o.kc;
  if (o.kphi >= 0) s.kphi = o.kphi;
  if (o.n >= 0) s.n = o.n;
  if (o.c >= 0) s.c = o.c;
  if (o.phi_deg >= 0) s.phi = o.phi_deg * kPi / 180;
  if (o.K >= 0) s.K = o.K;
  if (!(o.diameter > 0) || !(o.width > 0) || !(o.load_kg > 0) || !(o.gravity > 0))
    throw std::invalid_argument("--wheel-diameter, --wheel-width, --load-kg and --gravity must be > 0");
  if (!(s.n > 0 && s.n < 3)) throw std::invalid_argument("--n = " + fmt(s.n) + " must be within (0, 3)");
  if (!(s.K > 0)) throw std::invalid_argument("--K must be > 0");
  if (o.model != "bekker" && o.model != "wong-reece") throw std::invalid_argument("--model must be bekker or wong-reece");
  const fitting::Wheel w{0.5 * o.diameter, o.width};
  const double W = o.load_kg * o.gravity;
  Json json;
  json.begin_object().field("model", o.model).field("load_N", W).key("soil").begin_object();
  json.field("kc", s.kc).field("kphi", s.kphi).field("n", s.n).field("c_Pa", s.c).field("phi_deg", s.phi * 180 / kPi).field("K_m", s.K);
  json.end_object().key("rows").begin_array();
  if (o.format == "table")
    std::printf("%s, load %.4g N; soil kc %.4g, kphi %.4g, n %.3g, c %.4g Pa, phi %.2f deg, K %.4g m\n%6s %12s %12s %10s %12s %10s\n",
                o.model.c_str(), W, s.kc, s.kphi, s.n, s.c, s.phi * 180 / kPi, s.K, "slip", "sinkage_m", "DP_N", "DP/W", "T_Nm", "T/(W r)");
  for (const std::string& t : split_fields(o.slips, ',')) {
    const double i = parse_number(t, "--slip");
    if (!(i >= -1 && i <= 1)) throw std::invalid_argument("--slip " + t + " must be within -1 to 1");
    double z, dp, torque;
    if (o.model == "bekker") {
      z = fitting::bekker_static_sinkage(s, w, W);
      const double h = fitting::bekker_thrust(s, w, W, z, i);
      dp = h - fitting::bekker_compaction(s, w, z);
      torque = h * w.radius;
    } else {
      const fitting::WheelForces f = fitting::wong_reece(s, w, W, i);
      z = f.sinkage, dp = f.drawbar_pull, torque = f.torque;
    }
    if (o.format == "json")
      json.begin_object().field("slip", i).field("sinkage_m", z).field("drawbar_pull_N", dp).field("dp_over_w", dp / W).field("torque_Nm", torque).field("t_over_wr", torque / (W * w.radius)).end_object();
    else
      std::printf("%6.2f %12.5g %12.5g %10.4f %12.5g %10.4f\n", i, z, dp, dp / W, torque, torque / (W * w.radius));
  }
  json.end_array().end_object();
  if (o.format == "json") std::printf("%s\n", json.str().c_str());
}

}  // namespace

void run_surrogate_build(const SurrogateCommand& o) {
  db::Store store = db::Store::open(o.db, false);
  const Loaded l = load(store, o.study);
  if (l.done.empty()) throw std::invalid_argument("study '" + o.study + "' has no finished jobs (regolith run first)");
  const std::vector<std::string> axes = surrogate_axes(store, o.study);
  std::vector<Quantity> qs;
  if (o.quantities == "all") qs = kQuantities;
  else
    for (const std::string& q : split_fields(o.quantities, ',')) qs.push_back(fitting::quantity(q));
  std::map<std::string, std::vector<std::string>> left;
  const std::vector<db::SurrogateRow> rows = build_surrogates(l, axes, qs, &left);
  if (o.format == "table") std::printf("%-12s %6s %14s %14s  %s\n", "quantity", "groups", "LOO job", "LOO group", "curves");
  Json json;
  json.begin_array();
  for (const db::SurrogateRow& row : rows) {
    std::string models;
    for (const db::SurrogateCurveRow& c : row.curves) models += (models.empty() ? "" : "; ") + c.group_key + ": " + c.model;
    const std::size_t n_left = left[row.quantity].size();
    if (o.format == "json") {
      json.begin_object().field("quantity", row.quantity).field("unit", unit_of(fitting::quantity(row.quantity)));
      json.field("groups", static_cast<int>(row.curves.size())).field("loo_job_rmse", row.loo_job_rmse).field("loo_group_rmse", row.loo_group_rmse).end_object();
    } else if (o.format == "table") {
      std::printf("%-12s %6zu %14.4g %14.4g  %s%s\n", row.quantity.c_str(), row.curves.size(), row.loo_job_rmse, row.loo_group_rmse,
                  models.c_str(), n_left == 0 ? "" : ("  (left out, no usable standard error: " + std::to_string(n_left) + " jobs)").c_str());
    }
  }
  json.end_array();
  store.put_surrogates(o.study, rows);
  if (o.format == "json") std::printf("%s\n", json.str().c_str());
  else if (o.format == "table") std::printf("errors in the quantity's unit (N, N m, m, or - for DP/W and T/(W r)); stored in table surrogates\n");
}

namespace {

void run_surrogate_query(const SurrogateCommand& o) {
  if (!(o.slip >= -1 && o.slip <= 1)) throw std::invalid_argument("--slip must be given, within -1 to 1");
  db::Store store = db::Store::open(o.db, false);
  const auto rows = store.surrogates(o.study);
  if (rows.empty()) throw std::invalid_argument("study '" + o.study + "' has no surrogate (regolith surrogate build " + o.study + ")");
  // Axis values: given, else the study key's default (the gravities default to gravity).
  std::map<std::string, double> given;
  if (o.gravity >= 0) given["gravity"] = o.gravity;
  if (o.load_gravity >= 0) given["load_gravity"] = o.load_gravity;
  if (o.charge_scale >= 0) given["charge_scale"] = o.charge_scale;
  for (const std::string& kv : split_fields(o.at, ',')) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || !find_param(kv.substr(0, eq))) throw std::invalid_argument("--at: '" + kv + "' must be key=value of a study key");
    given[kv.substr(0, eq)] = parse_number(kv.substr(eq + 1), "--at " + kv.substr(0, eq));
  }
  WheelInputs defaults;
  apply_fidelity(defaults);
  Json json;
  json.begin_object().field("study", o.study).field("slip", o.slip).key("at").begin_object();
  std::vector<std::string> axes = split_fields(rows.front().axes, ',');
  for (const auto& [k, v] : given)
    if (std::find(axes.begin(), axes.end(), k) == axes.end())
      throw std::invalid_argument(k + " is not swept in study '" + o.study + "', so the surrogate cannot vary it (its axes: " +
                                  rows.front().axes + ")");
  std::vector<double> at;
  for (const std::string& a : axes) {
    double v;
    if (given.count(a)) v = given[a];
    else if ((a == "load_gravity" || a == "bed_gravity") && given.count("gravity")) v = given["gravity"];
    else {
      const ParamValue d = find_param(a)->get(defaults);
      v = std::holds_alternative<double>(d) ? std::get<double>(d) : static_cast<double>(std::get<long long>(d));
    }
    at.push_back(v);
    json.field(a, v);
  }
  json.end_object().key("quantities").begin_object();
  if (o.format == "table") {
    std::printf("slip %.3g at", o.slip);
    for (std::size_t k = 0; k < axes.size(); ++k) std::printf(" %s=%.4g", axes[k].c_str(), at[k]);
    std::printf("\n");
  }
  for (const db::SurrogateRow& r : rows) {
    const fitting::Surrogate s = surrogate_of(r);
    const fitting::SurrogatePrediction p = s.predict(o.slip, at);
    const Quantity q = fitting::quantity(r.quantity);
    if (o.format == "json") {
      json.key(r.quantity).begin_object().field("value", p.value).field("se", p.se).field("unit", unit_of(q));
      json.field("cv_job_rmse", r.loo_job_rmse).field("cv_group_rmse", r.loo_group_rmse).field("extrapolation", p.extrapolation).field("note", p.note).end_object();
    } else {
      std::printf("  %-12s %11.5g +- %-9.3g %-4s (CV error %.3g within groups, %.3g across)%s%s\n", r.quantity.c_str(), p.value, p.se,
                  unit_of(q), r.loo_job_rmse, r.loo_group_rmse, p.extrapolation ? "  EXTRAPOLATION: " : "", p.extrapolation ? p.note.c_str() : "");
    }
  }
  json.end_object().end_object();
  if (o.format == "json") std::printf("%s\n", json.str().c_str());
}

void run_surrogate_export(const SurrogateCommand& o) {
  if (o.out.empty()) throw std::invalid_argument("--out FILE is required");
  if (o.format != "csv" && o.format != "json") throw std::invalid_argument("--format must be csv or json");
  db::Store store = db::Store::open(o.db, false);
  const auto rows = store.surrogates(o.study);
  if (rows.empty()) throw std::invalid_argument("study '" + o.study + "' has no surrogate (regolith surrogate build " + o.study + ")");
  if (o.format == "csv") {
    write_file_atomic(o.out, surrogate_csv(o.study, rows));
    std::printf("wrote %s\n", o.out.c_str());
    return;
  }
  Json json;
  json.begin_object().field("study", o.study).field("engine_version", "regolith 0.1.0").key("quantities").begin_array();
  const std::vector<std::string> axes = split_fields(rows.front().axes, ',');
  for (const db::SurrogateRow& r : rows) {
    const fitting::Surrogate s = surrogate_of(r);
    json.begin_object().field("quantity", r.quantity).field("unit", unit_of(fitting::quantity(r.quantity)));
    json.field("cv_job_rmse", r.loo_job_rmse).field("cv_group_rmse", r.loo_group_rmse).key("rows").begin_array();
    for (const SurrogateGridPoint& g : surrogate_grid(s)) {
      json.begin_object().field("group", g.curve->key);
      for (std::size_t a = 0; a < axes.size(); ++a) json.field(axes[a], g.curve->at[a]);
      json.field("slip", g.slip).field("value", g.p.value).field("se", g.p.se).field("extrapolation", g.p.extrapolation).end_object();
    }
    json.end_array().end_object();
  }
  json.end_array().end_object();
  write_file_atomic(o.out, json.str() + "\n");
  std::printf("wrote %s\n", o.out.c_str());
}

}  // namespace

void add_fit_commands(CLI::App& app) {
  auto f = std::make_shared<FitCommand>();
  CLI::App* fit = app.add_subcommand(
      "fit",
      "Fit traction curves to a study's finished jobs, per group of swept values (default: every swept key but\n"
      "slip and seed), for each quantity and model, weighting each job by its standard error. Models:\n"
      "  poly        y = sum a_k i^k, degree by AICc (or --degree cv / a number)\n"
      "  saturating  y = a (1 - exp(-i/i0)) - b\n"
      "  bekker      DP = (A c + W tan phi)(1 - K/(i L)(1 - exp(-i L/K))) - R_c, L and A from each job's sinkage\n"
      "              (c held at the --soil's value unless the group holds several loads)\n"
      "  wong-reece  the rigid-wheel stress integrals with theta1 from the load; fits kphi (log10), phi, K,\n"
      "              holding n, kc, c, c1, c2 at the --soil's values\n"
      "Prints parameters +- standard error (covariance scaled by the reduced chi^2), R^2, RMSE, AICc, and whether\n"
      "Ceres converged; stores every fit in the fits table.");
  fit->add_option("study", f->study, "study name")->required();
  fit->add_option("--db", f->db, "the store")->capture_default_str();
  fit->add_option("--model", f->models, "poly, saturating, bekker, wong-reece, a comma list, or all")->capture_default_str();
  fit->add_option("--by", f->by, "group by these keys, comma separated (default: every swept key but slip and seed)");
  fit->add_option("--quantity", f->quantities, "drawbar_pull, dp_over_w, torque, t_over_wr, sinkage, a comma list, or all")
      ->capture_default_str();
  fit->add_option("--degree", f->degree, "polynomial degree: aicc, cv (leave-one-out) or 1-5")->capture_default_str();
  fit->add_option("--soil", f->soil, "soil whose values the terramechanics fits hold: carrier-lunar or li2010")->capture_default_str();
  fit->add_option("--cohesion", f->cohesion, "cohesion held by the Bekker fit, Pa (default: the soil's)");
  fit->add_option("--radius", f->radius, "wheel radius of the terramechanics models: rim or lug-tip")->capture_default_str();
  fit->add_option("--loss", f->loss, "none, huber or cauchy (robust against outliers, scale 2 standard errors)")->capture_default_str();
  fit->add_option("--format", f->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  fit->callback([f] { run_fit(*f); });

  auto c = std::make_shared<CompareCommand>();
  CLI::App* cmp = app.add_subcommand(
      "compare",
      "Two groups of a study side by side, per slip and quantity: means +- standard errors, the difference, and\n"
      "whether it exceeds --sigma times the combined standard error. --scaling gsl also maps a onto b with the\n"
      "granular scaling law (Slonaker et al., Phys. Rev. E 95 (2017) 052901: the same wheel and soil at gravity g'\n"
      "behave alike when omega scales with sqrt(g'/g); forces then scale with g'/g) and says how far b departs\n"
      "from that prediction. Example: regolith compare earth_vs_moon --a gravity=9.81,load_gravity=9.81 --b gravity=1.63");
  cmp->add_option("study", c->study, "study name")->required();
  cmp->add_option("--a", c->a, "the first group: key=value[,key=value...]")->required();
  cmp->add_option("--b", c->b, "the second group")->required();
  cmp->add_option("--db", c->db, "the store")->capture_default_str();
  cmp->add_option("--sigma", c->sigma, "a difference counts when above this many combined standard errors")->capture_default_str();
  cmp->add_option("--scaling", c->scaling, "none or gsl")->capture_default_str();
  cmp->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmp->callback([c] { run_compare(*c); });

  CLI::App* sg = app.add_subcommand(
      "surrogate",
      "Surrogate tables instead of DEM runs: per quantity, a curve in slip per group (the better of the polynomial\n"
      "and the saturating curve by AICc), blended linearly across the study's other swept values. Its accuracy is\n"
      "measured by leave-one-job-out and leave-one-group-out cross-validation and stored with it.");
  sg->require_subcommand(1);
  auto sb = std::make_shared<SurrogateCommand>();
  CLI::App* b = sg->add_subcommand("build", "Fit and cross-validate the surrogate of a study; stores it in table surrogates");
  b->add_option("study", sb->study, "study name")->required();
  b->add_option("--db", sb->db, "the store")->capture_default_str();
  b->add_option("--quantity", sb->quantities, "a comma list of quantities, or all")->capture_default_str();
  b->add_option("--format", sb->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  b->callback([sb] { run_surrogate_build(*sb); });
  auto sq = std::make_shared<SurrogateCommand>();
  CLI::App* qy = sg->add_subcommand(
      "query",
      "Value +- standard error of every quantity at a slip and swept values; says when the point is an\n"
      "extrapolation. Unset values take the study key's default (load and bed gravity follow --gravity).\n"
      "Example: regolith surrogate query earth_vs_moon --slip 0.35 --gravity 3.71");
  qy->add_option("study", sq->study, "study name")->required();
  qy->add_option("--db", sq->db, "the store")->capture_default_str();
  qy->add_option("--slip", sq->slip, "slip, -1 to 1")->required();
  qy->add_option("--gravity", sq->gravity, "m/s^2");
  qy->add_option("--load-gravity", sq->load_gravity, "m/s^2");
  qy->add_option("--charge-scale", sq->charge_scale, "-");
  qy->add_option("--at", sq->at, "other swept keys, key=value[,key=value]");
  qy->add_option("--format", sq->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  qy->callback([sq] { run_surrogate_query(*sq); });
  auto se = std::make_shared<SurrogateCommand>();
  se->format = "csv";
  CLI::App* ex = sg->add_subcommand("export", "Write the surrogate as a table a vehicle model can load: every group on a slip grid");
  ex->add_option("study", se->study, "study name")->required();
  ex->add_option("--db", se->db, "the store")->capture_default_str();
  ex->add_option("--format", se->format, "csv or json")->check(CLI::IsMember({"csv", "json"}))->capture_default_str();
  ex->add_option("--out", se->out, "the file to write")->required();
  ex->callback([se] { run_surrogate_export(*se); });

  auto t = std::make_shared<TerramechCommand>();
  CLI::App* tm = app.add_subcommand(
      "terramech",
      "The classical rigid-wheel models evaluated forward: sinkage, DP, DP/W, T and T/(W r) per slip.\n"
      "  bekker      Bekker static sinkage, Bekker-Janosi thrust H less compaction resistance R_c, T = H r\n"
      "  wong-reece  normal and shear stress over the contact arc, theta1 solved from the load\n"
      "Soils: carrier-lunar (kc 1.4 kN/m^(n+1), kphi 820 kN/m^(n+2), n 1, c 0.17 kPa, phi 35 deg, K 1.8 cm), li2010\n"
      "(PAPER.md: c 0.28 kPa, phi 39.95 deg, the same moduli); --kc ... --K override single values.");
  tm->add_option("--model", t->model, "bekker or wong-reece")->capture_default_str();
  tm->add_option("--soil", t->soil, "carrier-lunar or li2010")->capture_default_str();
  tm->add_option("--wheel-diameter", t->diameter, "m")->capture_default_str();
  tm->add_option("--wheel-width", t->width, "m")->capture_default_str();
  tm->add_option("--load-kg", t->load_kg, "wheel load W, kg")->capture_default_str();
  tm->add_option("--gravity", t->gravity, "m/s^2")->capture_default_str();
  tm->add_option("--kc", t->kc, "cohesive modulus, N/m^(n+1)");
  tm->add_option("--kphi", t->kphi, "frictional modulus, N/m^(n+2)");
  tm->add_option("--n", t->n, "sinkage exponent");
  tm->add_option("--c", t->c, "cohesion, Pa");
  tm->add_option("--phi", t->phi_deg, "internal friction angle, degrees");
  tm->add_option("--K", t->K, "shear deformation modulus, m");
  tm->add_option("--slip", t->slips, "slips, comma separated")->capture_default_str();
  tm->add_option("--format", t->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  tm->callback([t] { run_terramech(*t); });
}

}  // namespace runner
