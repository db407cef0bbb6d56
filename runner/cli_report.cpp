// `regolith report` and `regolith demo`: a study's results as CSV files, gnuplot plots,
// particle pictures, VTK snapshots and one index page; and the main job, which queues,
// runs, fits and reports the Earth-vs-Moon study in one command.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "db/store.hpp"
#include "dem/electrostatics.hpp"
#include "dem/scenes/wheel.hpp"
#include "reports/csv.hpp"
#include "reports/gnuplot.hpp"
#include "reports/html.hpp"
#include "reports/output_dir.hpp"
#include "reports/picture.hpp"
#include "reports/vtp.hpp"
#include "runner/analysis.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/study.hpp"
#include "runner/text.hpp"
#include "runner/wheel_job.hpp"

namespace runner {
namespace {

using fitting::Quantity;
constexpr double kPi = std::numbers::pi;

// The unit of a results column, from the naming convention of the schema (load_N,
// torque_Nm_mean, rim_speed_m_s, ...); "-" for ratios, "" for text.
std::string column_unit(std::string name) {
  for (const char* s : {"_mean", "_sd", "_se"})
    if (name.size() > std::strlen(s) && name.ends_with(s)) name.resize(name.size() - std::strlen(s));
  if (name == "bed_seconds" || name == "wall_seconds") return "s";
  if (name == "element_steps_per_s") return "1/s";
  const std::pair<const char*, const char*> units[] = {{"_Nm", "N m"}, {"_N", "N"}, {"_m_s2", "m/s^2"}, {"_m_s", "m/s"},
                                                       {"_m", "m"},    {"_s", "s"}, {"_rad", "rad"}, {"_J", "J"}};
  for (const auto& [suffix, unit] : units)
    if (name.ends_with(suffix)) return unit;
  if (name == "elements" || name.ends_with("_steps") || name == "window_samples") return "count";
  if (name == "bed_key" || name == "engine_version") return "";
  return "-";
}

// The q-quantile of the values (0 when there are none).
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::string with_unit(const std::string& name, const std::string& unit) { return unit.empty() ? name : name + " [" + unit + "]"; }

std::string unquote(const std::string& s) { return s.size() >= 2 && s.front() == '"' && s.back() == '"' ? s.substr(1, s.size() - 2) : s; }

std::string num(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string pm(double v, double se) { return num(v) + " ± " + num(se, "%.2g"); }

// A snapshot decoded from its blobs.
struct Snap {
  std::size_t index = 0;  // its number among the job's stored snapshots
  double t = 0, wx = 0, wy = 0, wa = 0;
  std::vector<float> x, y, r, vx, vy, cx, cy, cfx, cfy;
  std::vector<std::int32_t> body, ca, cb;
};

template <class T>
std::vector<std::vector<T>> columns(const std::vector<std::uint8_t>& blob, std::size_t ncols, std::size_t rows, const std::string& what) {
  std::vector<std::vector<T>> out(ncols);
  if (blob.empty()) return out;
  if (blob.size() != rows * ncols * sizeof(T)) throw std::runtime_error("damaged snapshot: " + what + " holds " + std::to_string(blob.size()) + " bytes");
  for (auto& c : out) c.resize(rows);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < ncols; ++c) std::memcpy(&out[c][r], blob.data() + (r * ncols + c) * sizeof(T), sizeof(T));
  return out;
}

// A stored snapshot decoded and checked: every per-element array as long as the element
// count, every per-contact array as long as the contact count, contact pairs naming elements
// that exist. Throws std::runtime_error saying what is damaged; drops only what is optional
// (bodies, pairs) when that alone is missing or out of range.
Snap decode(const db::SnapshotRow& s) {
  if (s.elements < 0 || s.contacts < 0) throw std::runtime_error("negative element or contact count");
  Snap o;
  o.t = s.t, o.wx = s.wheel_x, o.wy = s.wheel_y, o.wa = s.wheel_angle;
  const auto ne = static_cast<std::size_t>(s.elements), nc = static_cast<std::size_t>(s.contacts);
  auto e = columns<float>(s.element_data, 5, ne, "element_data");
  if (e[0].size() != ne) throw std::runtime_error("no element data");
  o.x = e[0], o.y = e[1], o.r = e[2], o.vx = e[3], o.vy = e[4];
  auto c = columns<float>(s.contact_data, 4, nc, "contact_data");
  if (c[0].size() == nc) o.cx = c[0], o.cy = c[1], o.cfx = c[2], o.cfy = c[3];
  auto b = columns<std::int32_t>(s.element_body, 1, ne, "element_body");
  if (b[0].size() == ne) o.body = b[0];
  auto p = columns<std::int32_t>(s.contact_pairs, 2, nc, "contact_pairs");
  if (p[0].size() == nc && o.cx.size() == nc) {
    bool ok = true;
    for (std::size_t k = 0; k < nc && ok; ++k)
      ok = p[0][k] >= 0 && static_cast<std::size_t>(p[0][k]) < ne && (p[1][k] < 0 || static_cast<std::size_t>(p[1][k]) < ne);
    if (ok) o.ca = p[0], o.cb = p[1];
  }
  return o;
}

struct Group {
  std::string key;
  std::vector<const Job*> jobs;  // by slip
  int colour = 0;
};

class Report {
 public:
  Report(const ReportOptions& o, db::Store& store, reports::OutputDir& out) : o_(o), store_(store), out_(out), page_("") {}

  std::string write() {
    const auto info = store_.study(o_.study);
    if (!info) throw std::invalid_argument("no study named '" + o_.study + "' in " + o_.db + " (regolith study list shows them)");
    info_ = *info;
    l_ = load(store_, o_.study);
    keys_ = group_keys(store_, o_.study);
    for (const Job& j : l_.done) {
      const std::string k = group_key(j, keys_);
      auto it = std::find_if(groups_.begin(), groups_.end(), [&](const Group& g) { return g.key == k; });
      if (it == groups_.end()) groups_.push_back({k, {}, static_cast<int>(groups_.size())}), it = groups_.end() - 1;
      it->jobs.push_back(&j);
    }
    for (Group& g : groups_) std::stable_sort(g.jobs.begin(), g.jobs.end(), [](const Job* a, const Job* b) { return a->slip < b->slip; });
    surrogates();
    gnuplot_ = reports::find_gnuplot();
    page_ = reports::Page("regolith report: " + info_.name);

    intro();
    jobs_csv();
    curves_csv();
    out_.write("surrogate.csv", surrogate_csv(o_.study, surrogates_));
    fits_csv();
    series_csv();
    traction_plots();
    series_plots();
    charge_plot();
    pictures();
    comparison();
    fit_table();
    files_section();
    out_.write("index.html", page_.str());
    return out_.target() + "/index.html";
  }

  const std::vector<std::string>& warnings() const { return warnings_; }
  bool rendered() const { return gnuplot_.has_value(); }

 private:
  // The stored surrogate, else one built for this report (not stored).
  void surrogates() {
    surrogates_ = store_.surrogates(o_.study);
    if (!surrogates_.empty() || l_.done.empty()) return;
    try {
      surrogates_ = build_surrogates(l_, surrogate_axes(store_, o_.study), kQuantities);
      surrogate_note_ = "The fitted curves were made for this report (the study has no stored surrogate: regolith surrogate build " +
                        o_.study + " stores one).";
    } catch (const std::exception& e) {
      warnings_.push_back(std::string("no fitted curves: ") + e.what());
    }
  }

  const db::SurrogateCurveRow* curve(Quantity q, const std::string& group) const {
    for (const db::SurrogateRow& r : surrogates_)
      if (r.quantity == fitting::to_string(q))
        for (const db::SurrogateCurveRow& c : r.curves)
          if (c.group_key == group) return &c;
    return nullptr;
  }

  // The fitted curve of a group on a slip grid: slip, value, its standard error, and the 95 %
  // prediction band of one more job (the curve's error and the jobs' scatter about it).
  std::vector<std::array<double, 5>> curve_grid(Quantity q, const Group& g) const {
    std::vector<std::array<double, 5>> rows;
    const db::SurrogateCurveRow* c = curve(q, g.key);
    if (!c) return rows;
    const fitting::SurrogateCurve sc = surrogate_curve_of(*c);
    double ss = 0;
    int n = 0;
    for (const Job* j : g.jobs) {
      const fitting::Point p = point(*j, q);
      if (!std::isfinite(p.value)) continue;
      const double d = p.value - fitting::evaluate(sc, p.slip).first;
      ss += d * d, ++n;
    }
    const int dof = n - static_cast<int>(sc.params.size());
    const double scatter2 = dof > 0 ? ss / dof : 0;
    for (int k = 0; k <= 40; ++k) {
      const double slip = sc.slip_min + (sc.slip_max - sc.slip_min) * k / 40.0;
      const auto [v, se] = fitting::evaluate(sc, slip);
      const double half = 1.96 * std::sqrt((std::isfinite(se) ? se * se : 0) + scatter2);
      rows.push_back({slip, v, se, v - half, v + half});
    }
    return rows;
  }

  // The speed knobs' checks: jobs whose flow was not quasi-static or whose contacts were too soft.
  void checks() {
    int fast = 0, soft = 0, measured = 0;
    double i_max = 0, ov_max = 0;
    for (const Job& j : l_.done) {
      const double in = number(j, "inertial_number"), ov = number(j, "overlap_mean_ratio");
      if (!std::isfinite(in)) continue;  // a store older than schema 6
      ++measured;
      i_max = std::max(i_max, in), ov_max = std::max(ov_max, ov);
      fast += in >= dem::scenes::kQuasiStaticInertial;
      soft += ov >= dem::scenes::kOverlapLimit;
    }
    if (measured == 0) return;
    const std::string text =
        "Checks of the speed knobs: " + std::to_string(fast) + " of " + std::to_string(measured) +
        " jobs ran above the quasi-static inertial number " + fmt(dem::scenes::kQuasiStaticInertial) + " (largest " + fmt(i_max) +
        ": their forces carry inertia the real wheel would not see; a slower wheel or a lower density_scale brings it down), " +
        std::to_string(soft) + " with a mean contact overlap above " + fmt(dem::scenes::kOverlapLimit) + " of the radius (largest " +
        fmt(ov_max) + "; stiffer contacts bring it down). Both are in jobs.csv per job.";
    if (fast + soft > 0) page_.raw("<p class=\"warn\">" + reports::html_escape(text) + "</p>\n");
    else page_.paragraph(text);
  }

  void intro() {
    page_.paragraph(info_.description.empty() ? "(no description)" : info_.description);
    std::map<std::string, int> status;
    for (const auto& c : store_.counts(o_.study)) status[c.status] = c.jobs;
    std::string line = "Fidelity " + info_.fidelity + "; " + std::to_string(l_.done.size() + l_.not_done.size()) + " jobs: ";
    bool first = true;
    for (const auto& [s, n] : status) line += (first ? "" : ", ") + std::to_string(n) + " " + s, first = false;
    line += ". Groups (the swept values other than slip and seed): " + std::to_string(groups_.size()) + ".";
    page_.paragraph(line);
    if (!l_.not_done.empty()) {
      page_.raw("<p class=\"warn\">Jobs not in the figures (not done):</p>\n");
      std::vector<std::vector<std::string>> rows;
      for (const Job& j : l_.not_done) rows.push_back({std::to_string(j.r.job), j.r.label, j.r.status, j.r.error});
      page_.table({"job", "label", "status", "reason"}, rows, 9);
    }
    checks();
    // The parameters: those every job shares, then the swept ones.
    std::vector<const Job*> all;
    for (const Job& j : l_.done) all.push_back(&j);
    for (const Job& j : l_.not_done) all.push_back(&j);
    if (all.empty()) return;
    std::vector<std::vector<std::string>> fixed;
    std::vector<std::string> swept;
    for (const auto& [k, v] : all.front()->p) {
      bool same = true;
      for (const Job* j : all) same = same && j->p.at(k) == v;
      const ParamDef* d = find_param(k);
      if (same) fixed.push_back({k, unquote(v), d ? d->unit : "", d ? d->help : ""});
      else swept.push_back(k);
    }
    page_.heading("Parameters");
    std::string sw = "Swept: ";
    for (std::size_t k = 0; k < swept.size(); ++k) sw += (k ? ", " : "") + swept[k];
    page_.paragraph(swept.empty() ? "Nothing is swept." : sw + " (every job's values are in jobs.csv).");
    page_.table({"key", "value", "unit", "meaning"}, fixed, 1);
  }

  void jobs_csv() {
    const auto docs = db::result_column_docs();
    std::vector<std::string> header{"job_id", "label", "status", "error"};
    std::vector<std::string> params;
    const Job* any = !l_.done.empty() ? &l_.done.front() : !l_.not_done.empty() ? &l_.not_done.front() : nullptr;
    if (any)
      for (const auto& [k, v] : any->p) {
        params.push_back(k);
        const ParamDef* d = find_param(k);
        header.push_back(with_unit(k, d && !d->unit.empty() ? d->unit : (d && (d->kind == ParamDef::Kind::number) ? "-" : "")));
      }
    std::vector<std::string> results;
    for (const auto& [name, doc] : docs) {
      if (column_unit(name).empty()) continue;  // text columns stay in the store
      results.push_back(name);
      header.push_back(with_unit(name, column_unit(name)));
    }
    reports::Csv csv(header);
    csv.comment("regolith report of study '" + o_.study + "': one row per job, its parameters and its results (empty when not done)");
    csv.comment("units in brackets; '-' = dimensionless; forces and torques are of the whole wheel");
    std::vector<const Job*> all;
    for (const Job& j : l_.done) all.push_back(&j);
    for (const Job& j : l_.not_done) all.push_back(&j);
    std::sort(all.begin(), all.end(), [](const Job* a, const Job* b) { return a->r.job < b->r.job; });
    for (const Job* j : all) {
      csv.begin_row().cell(static_cast<long long>(j->r.job)).cell(j->r.label).cell(j->r.status).cell(j->r.error);
      for (const std::string& k : params) csv.cell(unquote(j->p.count(k) ? j->p.at(k) : ""));
      for (const std::string& k : results) csv.cell(number(*j, k));
    }
    out_.write("jobs.csv", csv.str());
  }

  void curves_csv() {
    reports::Csv csv({"quantity", "unit", "group", "model", "slip [-]", "value", "se", "band_lo", "band_hi"});
    csv.comment("fitted curve of each group and quantity on a slip grid within the group's slips; se = standard error of the curve;");
    csv.comment("band_lo, band_hi = 95 % prediction band of one more job (the curve's error and the jobs' scatter about it)");
    for (Quantity q : kQuantities)
      for (const Group& g : groups_) {
        const db::SurrogateCurveRow* c = curve(q, g.key);
        for (const auto& r : curve_grid(q, g))
          csv.begin_row().cell(fitting::to_string(q)).cell(unit_of(q)).cell(g.key).cell(c->model).cell(r[0]).cell(r[1]).cell(r[2]).cell(r[3]).cell(r[4]);
      }
    out_.write("curves.csv", csv.str());
  }

  void fits_csv() {
    reports::Csv csv({"group", "quantity", "model", "parameter", "value", "se", "unit", "points", "r2", "rmse", "aicc", "loo_rmse", "converged", "equation"});
    csv.comment("stored fits of study '" + o_.study + "' (regolith fit): one row per parameter, value +- standard error, and the fit's metrics");
    const auto fits = store_.fits(o_.study);
    if (fits.empty()) csv.comment("no fits stored: regolith fit " + o_.study + " makes them");
    for (const db::FitParameter& p : store_.fit_parameters(o_.study)) {
      const auto f = std::find_if(fits.begin(), fits.end(), [&](const db::FitRow& r) {
        return r.group_key == p.group_key && r.quantity == p.quantity && r.model == p.model;
      });
      if (f == fits.end()) continue;  // refitted between the two reads
      csv.begin_row().cell(p.group_key).cell(p.quantity).cell(p.model).cell(p.name).cell(p.value).cell(p.se).cell(p.unit);
      csv.cell(f->points).cell(f->r2).cell(f->rmse).cell(f->aicc).cell(f->loo_rmse).cell(f->converged ? 1 : 0).cell(f->equation);
    }
    out_.write("fits.csv", csv.str());
  }

  static std::string series_name(const Job& j) { return "series/job-" + std::to_string(j.r.job) + ".csv"; }

  void series_csv() {
    for (const Job& j : l_.done) {
      reports::Csv csv({"t [s]", "x [m]", "drawbar_pull [N]", "vertical [N]", "torque [N m]", "torque_paper [N m]", "sinkage [m]",
                        "lug_sinkage [m]", "slip [-]"});
      csv.comment("job " + std::to_string(j.r.job) + " (" + j.r.label + ") of study '" + o_.study + "': the drive, downsampled; whole-wheel forces");
      for (const db::SeriesRow& s : store_.series(j.r.job)) {
        csv.begin_row();
        for (double v : {s.t, s.x, s.drawbar_pull, s.vertical, s.torque, s.torque_paper, s.sinkage, s.lug_sinkage, s.slip}) csv.cell(v);
      }
      out_.write(series_name(j), csv.str());
    }
  }

  // Writes the plot's data and script, renders it when gnuplot is there, and puts it on the page.
  void plot(const reports::Plot& p, const reports::DataFile& data, const std::string& caption) {
    out_.write("plots/" + p.stem + ".dat", data.str());
    out_.write("plots/" + p.stem + ".gp", reports::gnuplot_script(p));
    if (gnuplot_) {
      try {
        reports::render(*gnuplot_, out_.path("plots"), p.stem);
        out_.add("plots/" + p.stem + ".png");
        out_.add("plots/" + p.stem + ".svg");
      } catch (const std::exception& e) {
        warnings_.push_back(e.what());
      }
    }
    if (out_.has("plots/" + p.stem + ".png")) page_.figure("plots/" + p.stem + ".png", "plots/" + p.stem + ".svg", caption);
    else page_.raw("<p class=\"warn\">" + reports::html_escape(caption) + ": not rendered (" +
                   (gnuplot_ ? "gnuplot failed: see the warnings at the end" : "gnuplot is missing") + "); data and script: <a href=\"plots/" +
                   p.stem + ".gp\">" + p.stem + ".gp</a></p>\n");
  }

  // A panel of one quantity against slip: every group's jobs with error bars, and its curve
  // with the prediction band.
  reports::Panel slip_panel(reports::DataFile& data, Quantity q, double scale, const std::string& ylabel) const {
    reports::Panel pn;
    pn.xlabel = "slip i";
    pn.ylabel = ylabel;
    pn.zero_line = q != Quantity::sinkage;
    for (const Group& g : groups_) {
      std::vector<std::vector<double>> pts, band;
      for (const Job* j : g.jobs) {
        const fitting::Point p = point(*j, q);
        pts.push_back({p.slip, p.value * scale, p.se * scale});
      }
      for (const auto& r : curve_grid(q, g)) band.push_back({r[0], r[1] * scale, r[3] * scale, r[4] * scale});
      if (!band.empty()) {
        const int b = data.block(g.key + ": fitted curve and 95 % prediction band (slip, value, lo, hi)", band);
        pn.layers.push_back({reports::Layer::Style::band, b, "1:3:4", "", g.colour, 1});
        pn.layers.push_back({reports::Layer::Style::line, b, "1:2", "", g.colour, 1});
      }
      const int i = data.block(g.key + ": jobs (slip, mean, standard error)", pts);
      pn.layers.push_back({reports::Layer::Style::error_points, i, "1:2:3", g.key, g.colour, 1});
    }
    return pn;
  }

  void traction_plots() {
    page_.heading("Traction against slip");
    page_.paragraph("Points: each job's mean over its averaging window, with the standard error from block averaging. Lines: the fitted curve "
                    "of each group (the surrogate's model), shaded: its 95 % prediction band. " + surrogate_note_);
    if (groups_.empty()) {
      page_.paragraph("No job is done yet: nothing to plot.");
      return;
    }
    struct One {
      const char* stem;
      Quantity q;
      double scale;
      const char* title, *ylabel, *caption;
    };
    const One ones[] = {
        {"drawbar_pull", Quantity::drawbar_pull, 1, "Drawbar pull against slip", "drawbar pull DP, N",
         "Drawbar pull of the whole wheel against slip, every group (Li et al. 2010, Figs. 10 and 15)"},
        {"torque", Quantity::torque, 1, "Drive torque against slip", "drive torque T, N m", "Drive torque against slip"},
        {"sinkage", Quantity::sinkage, 1000, "Rim sinkage against slip", "sinkage z, mm", "Rim sinkage during the drive against slip"},
    };
    for (const One& x : ones) {
      reports::DataFile data;
      reports::Plot p;
      p.stem = x.stem, p.width = o_.width, p.height = o_.width * 5 / 8;
      p.panels.push_back(slip_panel(data, x.q, x.scale, x.ylabel));
      p.panels.back().title = std::string(x.title) + " (" + o_.study + ")";
      plot(p, data, x.caption);
      if (std::string(x.stem) == "torque") {  // the fair comparison comes next to the dimensional ones
        reports::DataFile nd;
        reports::Plot n;
        n.stem = "normalised", n.width = o_.width, n.height = o_.width * 9 / 8;
        n.title = "Normalised by the wheel load (" + o_.study + ")";
        n.panels.push_back(slip_panel(nd, Quantity::dp_over_w, 1, "DP / W"));
        n.panels.back().title = "drawbar pull over load";
        n.panels.push_back(slip_panel(nd, Quantity::t_over_wr, 1, "T / (W r)"));
        n.panels.back().title = "torque over load times rim radius";
        plot(n, nd, "DP/W and T/(W r) against slip: the fair comparison across gravities and loads");
      }
    }
  }

  // The job of a group shown in the time series and the pictures: the slip nearest 0.3.
  static const Job* shown(const Group& g) {
    const Job* best = nullptr;
    for (const Job* j : g.jobs)
      if (!best || std::fabs(j->slip - 0.3) < std::fabs(best->slip - 0.3)) best = j;
    return best;
  }

  void series_plots() {
    if (groups_.empty()) return;
    page_.heading("During the drive");
    // Dynamic sinkage: one panel per group, one line per job.
    reports::DataFile data;
    reports::Plot p;
    p.stem = "dynamic_sinkage", p.width = o_.width;
    p.height = std::min(3, static_cast<int>(groups_.size())) * o_.width * 3 / 8 + 60;
    p.title = "Sinkage during the drive (" + o_.study + ")";
    std::map<std::int64_t, std::vector<db::SeriesRow>> series;
    for (std::size_t gi = 0; gi < groups_.size() && gi < 3; ++gi) {
      const Group& g = groups_[gi];
      reports::Panel pn;
      pn.title = g.key;
      pn.xlabel = "time since the drive started, s";
      pn.ylabel = "sinkage z, mm";
      for (std::size_t k = 0; k < g.jobs.size(); ++k) {
        const Job* j = g.jobs[k];
        series[j->r.job] = store_.series(j->r.job);
        std::vector<std::vector<double>> rows;
        for (const auto& s : series[j->r.job]) rows.push_back({s.t, s.sinkage * 1000});
        const int b = data.block(j->r.label, rows);
        pn.layers.push_back({reports::Layer::Style::line, b, "1:2", "slip " + num(j->slip, "%.2g"), static_cast<int>(k), 1});
      }
      p.panels.push_back(pn);
    }
    plot(p, data, groups_.size() > 3 ? "Dynamic sinkage against time at each slip (the first three groups; Li et al. 2010, Fig. 14)"
                                     : "Dynamic sinkage against time at each slip (Li et al. 2010, Fig. 14)");

    for (const Group& g : groups_) {
      const Job* j = shown(g);
      if (!series.count(j->r.job)) series[j->r.job] = store_.series(j->r.job);
      const auto& s = series[j->r.job];
      if (s.empty()) continue;
      const double window = inputs_from_params(j->r.params).test.window;
      const double t_end = s.back().t;
      reports::DataFile d;
      std::vector<std::vector<double>> rows;
      for (const auto& r : s) rows.push_back({r.t, r.drawbar_pull, r.vertical, r.torque});
      const int b = d.block(j->r.label + ": t, DP, vertical force, torque", rows);
      reports::Plot q;
      q.stem = "series_job" + std::to_string(j->r.job), q.width = o_.width, q.height = o_.width * 3 / 4;
      q.title = "Job " + std::to_string(j->r.job) + ": " + j->r.label;
      reports::Panel forces;
      forces.title = "whole-wheel forces";
      forces.xlabel = "time since the drive started, s";
      forces.ylabel = "force, N";
      forces.shade_x.push_back({t_end * (1 - window), t_end});
      forces.shade_label = "averaging window";
      forces.zero_line = true;
      forces.layers.push_back({reports::Layer::Style::line, b, "1:2", "drawbar pull", 0, 1});
      forces.layers.push_back({reports::Layer::Style::line, b, "1:3", "vertical force", 1, 1});
      reports::Panel torque = forces;
      torque.title = "drive torque";
      torque.ylabel = "torque, N m";
      torque.layers = {{reports::Layer::Style::line, b, "1:4", "drive torque", 2, 1}};
      q.panels = {forces, torque};
      plot(q, d, "Forces and torque of job " + std::to_string(j->r.job) + " (" + j->r.label + ") during the drive; shaded: the averaging window");
    }
  }

  // Electrostatic over gravitational force on one grain (PAPER.md Eqs. 11-12) against its
  // radius, at each group's gravity and charging; the bed's grain radii shaded.
  void charge_plot() {
    if (groups_.empty()) return;
    page_.heading("Electrostatics against gravity");
    reports::DataFile data;
    reports::Panel pn;
    pn.title = "Photoelectric force over weight of one grain (Li et al. 2010, Eqs. 11, 12)";
    pn.xlabel = "grain radius, µm";
    pn.ylabel = "F_E / F_g";
    pn.logx = pn.logy = true;
    std::vector<std::vector<std::string>> rows;
    double rmin = 1e9, rmax = 0;
    std::set<std::string> seen;
    for (const Group& g : groups_) {
      const Job* j = g.jobs.front();
      const WheelInputs in = inputs_from_params(j->r.params);
      WheelSetup setup;
      try {
        setup = resolve(in);
      } catch (const std::exception&) {
        continue;
      }
      dem::ChargeSpec c = setup.bed.charge;
      const bool charged = c.enabled();
      if (!charged) c.scale = 1;  // what charging would do there
      const std::string label = (charged ? "" : "if charged: ") + std::string("g = ") + num(in.gravity) + " m/s^2, charge scale " + num(c.scale);
      if (!seen.insert(label).second) continue;
      std::vector<std::vector<double>> line;
      for (int k = 0; k <= 60; ++k) {
        const double r = std::pow(10.0, -7 + 5.0 * k / 60);
        line.push_back({r * 1e6, dem::electrostatic_force(c, r) / dem::spherical_weight(r, setup.bed.grain.density, in.gravity)});
      }
      const int b = data.block(label, line);
      pn.layers.push_back({reports::Layer::Style::line, b, "1:2", label, g.colour, charged ? 1 : 2});
      // The bed's radii, from the first snapshot of the group's shown job.
      const std::vector<Snap>& snaps = snapshots_of(*shown(g));
      if (!snaps.empty()) {
        const Snap& s = snaps.front();
        const WheelInputs shown_in = inputs_from_params(shown(g)->r.params);
        const int wheel_body = s.body.empty() ? -1 : *std::max_element(s.body.begin(), s.body.end());
        for (std::size_t e = 0; e < s.r.size(); ++e)
          if (shown_in.geometry != "clump" || s.body.empty() || s.body[e] != wheel_body)  // grains only
            rmin = std::min<double>(rmin, s.r[e]), rmax = std::max<double>(rmax, s.r[e]);
      }
      const double rd = 0.5e-3;  // the paper's example grain
      rows.push_back({g.key, label, num(number(*j, "charge_ratio_max")), num(number(*j, "charge_ratio_mean")),
                      num(dem::electrostatic_force(c, rd) / dem::spherical_weight(rd, setup.bed.grain.density, in.gravity)),
                      num(dem::electrostatic_force(c, 1e-6) / dem::spherical_weight(1e-6, setup.bed.grain.density, in.gravity))});
    }
    if (rmax > 0) {
      pn.shade_x.push_back({rmin * 1e6, rmax * 1e6});
      pn.shade_label = "grain radii of the bed";
    }
    std::vector<std::vector<double>> one{{0.1, 1}, {1e4, 1}};
    const int b = data.block("F_E = F_g", one);
    pn.layers.push_back({reports::Layer::Style::line, b, "1:2", "F_E = F_g", 7, 3});
    reports::Plot p;
    p.stem = "charge_ratio", p.width = o_.width, p.height = o_.width * 5 / 8;
    p.panels.push_back(pn);
    plot(p, data, "Electrostatic-to-gravity force ratio of one grain against its radius, for the study's settings");
    page_.table({"group", "setting", "measured max F_E/F_g", "measured mean", "at R = 0.5 mm", "at R = 1 µm"}, rows, 2);
    page_.paragraph("Measured: over the bed's grains during the job (0 without charging). The ratio falls as 1/R²: it reaches lunar "
                    "gravity only for grains of about a micrometre, far below the bed's grains.");
  }

  // The wheel's outline at a snapshot: the rim and each lug as polygons (exact geometry; a
  // clump wheel's disks are drawn from the snapshot itself).
  static std::vector<std::vector<std::array<double, 2>>> wheel_outline(const WheelInputs& in, const Snap& s) {
    std::vector<std::vector<std::array<double, 2>>> out;
    const auto& w = in.test.wheel;
    const double r = 0.5 * w.diameter;
    std::vector<std::array<double, 2>> rim;
    for (int k = 0; k < 180; ++k) rim.push_back({s.wx + r * std::cos(2 * kPi * k / 180), s.wy + r * std::sin(2 * kPi * k / 180)});
    out.push_back(rim);
    for (int k = 0; k < w.lugs; ++k) {
      const double a = 2 * kPi * k / w.lugs + s.wa, ux = std::cos(a), uy = std::sin(a), h = 0.5 * w.lug_thickness;
      const double r1 = r - h, r2 = r + w.lug_height;
      out.push_back({{s.wx + r1 * ux - h * uy, s.wy + r1 * uy + h * ux},
                     {s.wx + r2 * ux - h * uy, s.wy + r2 * uy + h * ux},
                     {s.wx + r2 * ux + h * uy, s.wy + r2 * uy - h * ux},
                     {s.wx + r1 * ux + h * uy, s.wy + r1 * uy - h * ux}});
    }
    return out;
  }

  void picture(const reports::Picture& p, const std::string& stem, const std::string& caption) {
    try {
      reports::render(p, o_.width, out_.path("pictures/" + stem + ".png"), out_.path("pictures/" + stem + ".svg"));
      out_.add("pictures/" + stem + ".png");
      out_.add("pictures/" + stem + ".svg");
      page_.figure("pictures/" + stem + ".png", "pictures/" + stem + ".svg", caption);
    } catch (const std::exception& e) {
      warnings_.push_back(e.what());
    }
  }

  // A job's snapshots, decoded; a damaged one is left out with a warning naming it.
  // Read once per job (the charge section and the pictures both use them).
  const std::vector<Snap>& snapshots_of(const Job& j) {
    const auto cached = snaps_.find(j.r.job);
    if (cached != snaps_.end()) return cached->second;
    std::vector<Snap>& out = snaps_[j.r.job];
    const auto rows = store_.snapshots(j.r.job);
    for (std::size_t k = 0; k < rows.size(); ++k) {
      try {
        out.push_back(decode(rows[k]));
        out.back().index = k;
      } catch (const std::exception& e) {
        warnings_.push_back("job " + std::to_string(j.r.job) + ", snapshot " + std::to_string(k) + " is damaged (" + e.what() + "): left out");
      }
    }
    return out;
  }

  void pictures() {
    bool heading = false;
    for (const Group& g : groups_) {
      const Job* j = shown(g);
      const std::vector<Snap>& snaps = snapshots_of(*j);
      if (snaps.empty()) continue;
      if (!heading) {
        page_.heading("The soil under the wheel");
        page_.paragraph("One job per group (the slip nearest 0.3), at the end of its drive. Grains as disks to scale; the wheel in grey.");
        heading = true;
      }
      const Snap& first = snaps.front();
      const Snap& last = snaps.back();
      const WheelInputs in = inputs_from_params(j->r.params);
      const double r_out = in.test.wheel.outer_radius();
      const bool clump = in.geometry == "clump";
      const int wheel_body = first.body.empty() ? -1 : *std::max_element(first.body.begin(), first.body.end());
      const auto is_wheel = [&](const Snap& s, std::size_t e) { return clump && !s.body.empty() && s.body[e] == wheel_body; };
      reports::Picture base;
      // The soil under and around the wheel: a wheel radius and a bit on either side of its
      // path, from the bed's bottom to a little above its surface (the wheel's top cut off).
      base.x0 = std::min(first.wx, last.wx) - 1.3 * r_out, base.x1 = std::max(first.wx, last.wx) + 1.3 * r_out;
      double gx0 = 1e9, gx1 = -1e9, gy0 = 1e9;
      std::vector<double> tops;
      for (std::size_t e = 0; e < first.x.size(); ++e) {
        if (is_wheel(first, e)) continue;
        gx0 = std::min<double>(gx0, first.x[e] - first.r[e]), gx1 = std::max<double>(gx1, first.x[e] + first.r[e]);
        gy0 = std::min<double>(gy0, first.y[e] - first.r[e]);
        tops.push_back(first.y[e] + first.r[e]);
      }
      base.x0 = std::max(base.x0, gx0), base.x1 = std::min(base.x1, gx1);
      base.y0 = gy0, base.y1 = std::min(std::max(first.wy, last.wy) + 1.05 * r_out, percentile(tops, 0.99) + 0.8 * r_out);
      if (!(base.x1 > base.x0) || !(base.y1 > base.y0)) continue;
      const std::string tag = "job " + std::to_string(j->r.job) + " (" + j->r.label + ")";
      const auto add_wheel = [&](reports::Picture& p, const Snap& s) {
        if (clump) {
          for (std::size_t e = 0; e < s.x.size(); ++e)
            if (is_wheel(s, e)) p.solids.push_back({s.x[e], s.y[e], s.r[e], 0});
        } else {
          p.outlines = wheel_outline(in, s);
        }
      };
      const std::string stem = "job" + std::to_string(j->r.job);

      reports::Picture speed = base;
      speed.title = "Grain speed, " + tag + ", t = " + num(last.t, "%.3g") + " s";
      speed.value_label = "speed, m/s (top colour: fastest 2 %)";
      std::vector<double> speeds;
      for (std::size_t e = 0; e < last.x.size(); ++e) {
        if (is_wheel(last, e)) continue;
        const double v = std::hypot(last.vx[e], last.vy[e]);
        speed.disks.push_back({last.x[e], last.y[e], last.r[e], v});
        speeds.push_back(v);
      }
      speed.vmax = std::max(1e-12, percentile(speeds, 0.98));  // a few fast grains do not wash out the rest
      add_wheel(speed, last);
      picture(speed, stem + "_speed", "Grain speed under the wheel, " + tag + " (Li et al. 2010, Figs. 8, 9)");

      if (first.x.size() == last.x.size() && snaps.size() > 1) {
        reports::Picture disp = base;
        disp.title = "Grain displacement since the drive started, " + tag;
        disp.value_label = "displacement, mm (top colour: largest 2 %)";
        std::vector<double> ds;
        for (std::size_t e = 0; e < last.x.size(); ++e) {
          if (is_wheel(last, e)) continue;
          const double d = 1000 * std::hypot(last.x[e] - first.x[e], last.y[e] - first.y[e]);
          disp.disks.push_back({last.x[e], last.y[e], last.r[e], d});
          ds.push_back(d);
        }
        disp.vmax = std::max(1e-9, percentile(ds, 0.98));
        add_wheel(disp, last);
        picture(disp, stem + "_displacement", "Grain displacement over the drive, " + tag + " (Li et al. 2010, Fig. 13)");

        // Trajectories of the grains that moved most, through every snapshot.
        std::vector<std::pair<double, std::size_t>> moved;
        for (std::size_t e = 0; e < last.x.size(); ++e)
          if (!is_wheel(last, e)) moved.push_back({std::hypot(last.x[e] - first.x[e], last.y[e] - first.y[e]), e});
        std::sort(moved.begin(), moved.end(), std::greater<>());
        moved.resize(std::min<std::size_t>(moved.size(), 300));
        reports::Picture paths = base;
        paths.title = "Grain trajectories, " + tag;
        paths.value_label = "displacement, mm";
        for (std::size_t e = 0; e < first.x.size(); ++e)
          if (!is_wheel(first, e)) paths.disks.push_back({first.x[e], first.y[e], first.r[e], std::nan("")});
        paths.vmax = moved.empty() ? 1 : 1000 * moved.front().first;
        paths.vmin = moved.empty() ? 0 : 1000 * moved.back().first;
        for (const auto& [d, e] : moved) {
          reports::Path path;
          for (const Snap& s : snaps)
            if (s.x.size() == first.x.size()) path.points.push_back({s.x[e], s.y[e]});
          path.value = 1000 * d;
          paths.paths.push_back(path);
        }
        add_wheel(paths, last);
        paths.note = "The " + std::to_string(moved.size()) + " grains that moved most; grains at the start of the drive in grey; each line joins a grain's " + std::to_string(snaps.size()) +
                     " stored positions, its dot the last.";
        picture(paths, stem + "_trajectories", "Grain trajectories under the wheel, " + tag + " (Li et al. 2010, Fig. 13)");
      }

      reports::Picture net = base;
      net.title = "Contact-force network, " + tag;
      net.force_label = "contact force, N/m";
      for (std::size_t e = 0; e < last.x.size(); ++e)
        if (!is_wheel(last, e)) net.disks.push_back({last.x[e], last.y[e], last.r[e], std::nan("")});
      for (std::size_t c = 0; c < last.cx.size(); ++c) {
        const double f = std::hypot(last.cfx[c], last.cfy[c]);
        if (!last.ca.empty()) {
          const auto a = static_cast<std::size_t>(last.ca[c]);
          if (last.cb[c] >= 0) {
            const auto b = static_cast<std::size_t>(last.cb[c]);
            net.forces.push_back({last.x[a], last.y[a], last.x[b], last.y[b], f});
          } else {
            net.forces.push_back({last.x[a], last.y[a], last.cx[c], last.cy[c], f});
          }
        } else {  // a store older than schema 4: a short line along the force through the contact point
          const double l = 0.002 / std::max(f, 1e-30);
          net.forces.push_back({last.cx[c] - last.cfx[c] * l, last.cy[c] - last.cfy[c] * l, last.cx[c] + last.cfx[c] * l, last.cy[c] + last.cfy[c] * l, f});
        }
      }
      add_wheel(net, last);
      net.note = "Each line joins the centres of two touching grains (or a grain and its contact with the wheel or a wall); its width and colour grow with the force.";
      picture(net, stem + "_forces", "Contact-force network under the wheel, " + tag + " (Li et al. 2010, Figs. 11, 12)");

      // Every snapshot of the job for ParaView.
      for (const Snap& s : snaps) {
        reports::VtpPoints pts{s.x, s.y, s.r, s.vx, s.vy, std::vector<int>(s.body.begin(), s.body.end())};
        out_.write("snapshots/" + stem + "_" + std::to_string(s.index) + "_grains.vtp", reports::vtp_points(pts));
        reports::VtpLines lines;
        for (std::size_t c = 0; c < s.cx.size(); ++c) {
          const auto a = s.ca.empty() ? std::size_t{0} : static_cast<std::size_t>(s.ca[c]);
          const bool pair = !s.ca.empty() && s.cb[c] >= 0;
          const float x1 = s.ca.empty() ? s.cx[c] : s.x[a], y1 = s.ca.empty() ? s.cy[c] : s.y[a];
          const float x2 = pair ? s.x[static_cast<std::size_t>(s.cb[c])] : s.cx[c], y2 = pair ? s.y[static_cast<std::size_t>(s.cb[c])] : s.cy[c];
          lines.ends.push_back({x1, y1, x2, y2});
          lines.force.push_back({s.cfx[c], s.cfy[c]});
        }
        out_.write("snapshots/" + stem + "_" + std::to_string(s.index) + "_forces.vtp", reports::vtp_lines(lines));
      }
    }
  }

  // The first group against each other one, per slip: DP/W and T/(W r) with the difference
  // in combined standard errors.
  void comparison() {
    if (groups_.size() < 2) return;
    page_.heading(groups_.size() == 2 ? "Comparison of the two settings" : "Comparison with the first setting");
    page_.paragraph("Reference: " + groups_.front().key + ". z = difference over the combined standard error; |z| > 2 marks a difference "
                    "the jobs resolve.");
    std::vector<std::vector<std::string>> rows;
    for (std::size_t gi = 1; gi < groups_.size(); ++gi)
      for (Quantity q : {Quantity::dp_over_w, Quantity::t_over_wr, Quantity::sinkage}) {
        const auto a = per_slip(groups_.front().jobs, q), b = per_slip(groups_[gi].jobs, q);
        const double scale = q == Quantity::sinkage ? 1000 : 1;
        for (const auto& [slip, vb] : b) {
          if (!a.count(slip)) continue;
          const auto va = a.at(slip);
          const double d = vb.first - va.first, se = std::hypot(va.second, vb.second), z = se > 0 ? d / se : std::nan("");
          rows.push_back({groups_[gi].key, q == Quantity::sinkage ? "sinkage, mm" : fitting::to_string(q), num(slip, "%.2g"),
                          pm(va.first * scale, va.second * scale), pm(vb.first * scale, vb.second * scale), num(d * scale), num(z, "%+.1f"),
                          std::isfinite(z) && std::fabs(z) > 2 ? "yes" : "no"});
        }
      }
    page_.table({"setting", "quantity", "slip", groups_.front().key, "setting's value", "difference", "z", "differs"}, rows, 2);
  }

  void fit_table() {
    page_.heading("Fits");
    const auto fits = store_.fits(o_.study);
    if (fits.empty()) {
      page_.paragraph("No fits stored (regolith fit " + o_.study + " makes them).");
    } else {
      std::vector<std::vector<std::string>> rows;
      const auto all = store_.fit_parameters(o_.study);
      for (const db::FitRow& f : fits) {
        std::string params;
        for (const db::FitParameter& p : all)
          if (p.group_key == f.group_key && p.quantity == f.quantity && p.model == f.model)
            params += (params.empty() ? "" : ", ") + p.name + " = " + pm(p.value, p.se) + (p.unit.empty() ? "" : " " + p.unit);
        rows.push_back({f.group_key, f.quantity, f.model, num(f.r2, "%.3f"), num(f.rmse), num(f.loo_rmse), f.converged ? "yes" : "NO", params});
      }
      page_.table({"group", "quantity", "model", "R²", "RMSE", "LOO RMSE", "converged", "parameters ± standard error"}, rows, 3);
    }
    if (!surrogates_.empty()) {
      std::vector<std::vector<std::string>> rows;
      for (const db::SurrogateRow& s : surrogates_)
        rows.push_back({s.quantity, unit_of(fitting::quantity(s.quantity)), std::to_string(s.curves.size()), num(s.loo_job_rmse), num(s.loo_group_rmse)});
      page_.heading("Surrogate accuracy", 3);
      page_.table({"quantity", "unit", "groups", "CV error, leaving out one job", "leaving out one group"}, rows, 2);
    }
  }

  void files_section() {
    page_.heading("Files");
    std::vector<std::pair<std::string, std::string>> l{
        {"jobs.csv", "jobs.csv: every job, its parameters and results"},
        {"curves.csv", "curves.csv: fitted curves on a slip grid with bands"},
        {"fits.csv", "fits.csv: fitted parameters ± standard errors and metrics"},
        {"surrogate.csv", "surrogate.csv: the surrogate table on a slip grid"}};
    for (const std::string& f : out_.files())
      if (f.starts_with("series/")) l.push_back({f, f + ": time series of the drive"});
    for (const std::string& f : out_.files())
      if (f.starts_with("snapshots/")) l.push_back({f, f + " (VTK PolyData for ParaView)"});
    for (const std::string& f : out_.files())
      if (f.ends_with(".gp")) l.push_back({f, f + " (gnuplot script: restyle, then gnuplot " + f.substr(6) + " in plots/)"});
    page_.links(l);
    if (!warnings_.empty()) {
      page_.heading("Warnings", 3);
      for (const std::string& w : warnings_) page_.raw("<p class=\"warn\">" + reports::html_escape(w) + "</p>\n");
    }
    page_.paragraph("Written by regolith 0.1.0 from the store " + o_.db + ".");
  }

  const ReportOptions& o_;
  db::Store& store_;
  reports::OutputDir& out_;
  reports::Page page_;
  db::StudyInfo info_;
  Loaded l_;
  std::vector<std::string> keys_;
  std::vector<Group> groups_;
  std::vector<db::SurrogateRow> surrogates_;
  std::string surrogate_note_;
  std::optional<std::string> gnuplot_;
  std::vector<std::string> warnings_;
  std::map<std::int64_t, std::vector<Snap>> snaps_;  // decoded snapshots by job
};

}  // namespace

std::string write_report(const ReportOptions& o) {
  if (o.out.empty()) throw std::invalid_argument("--out DIR is required");
  if (o.width < 400 || o.width > 8000) throw std::invalid_argument("--width = " + std::to_string(o.width) + " must be within 400-8000 pixels");
  db::Store store = db::Store::open(o.db, false);
  if (!store.study(o.study)) throw std::invalid_argument("no study named '" + o.study + "' in " + o.db + " (regolith study list shows them)");
  reports::OutputDir out(o.out);
  Report r(o, store, out);
  const std::string index = r.write();
  out.commit();
  if (!o.quiet) {
    for (const std::string& w : r.warnings()) std::fprintf(stderr, "regolith report: %s\n", w.c_str());
    std::printf("wrote %zu files to %s\n", out.files().size(), o.out.c_str());
  }
  if (!r.rendered())
    std::fprintf(stderr,
                 "regolith report: gnuplot not found, so the plots are data and scripts only (plots/*.dat, *.gp). Install the Debian "
                 "package gnuplot-nox (scripts/setup does) and run the report again, or run gnuplot NAME.gp in %s/plots.\n",
                 o.out.c_str());
  return index;
}

namespace {

struct DemoOptions {
  std::string study = "studies/earth_vs_moon.toml", out = "out/earth_vs_moon";
  int threads = 0;
};

// Per group and slip: DP/W, T/(W r) and sinkage, mean ± standard error.
void print_summary(db::Store& store, const std::string& study) {
  const Loaded l = load(store, study);
  const std::vector<std::string> keys = group_keys(store, study);
  std::map<std::string, std::vector<const Job*>> groups;
  std::vector<std::string> order;
  for (const Job& j : l.done) {
    const std::string k = group_key(j, keys);
    if (!groups.count(k)) order.push_back(k);
    groups[k].push_back(&j);
  }
  std::printf("\n%-48s %5s %18s %18s %16s\n", "group", "slip", "DP/W", "T/(W r)", "sinkage, mm");
  for (const std::string& k : order) {
    const auto dp = per_slip(groups[k], Quantity::dp_over_w), t = per_slip(groups[k], Quantity::t_over_wr), z = per_slip(groups[k], Quantity::sinkage);
    for (const auto& [slip, v] : dp)
      std::printf("%-48.48s %5.2f %18s %18s %16s\n", k.c_str(), slip, pm(v.first, v.second).c_str(), pm(t.at(slip).first, t.at(slip).second).c_str(),
                  pm(1000 * z.at(slip).first, 1000 * z.at(slip).second).c_str());
  }
  for (const std::string& s : l.skipped) std::printf("not done: %s\n", s.c_str());
}

void run_demo(const DemoOptions& o) {
  namespace fs = std::filesystem;
  if (!fs::exists(o.study))
    throw std::invalid_argument("--study " + o.study + ": no such file (run from the repository root, or name the study file)");
  const Study s = load_study(o.study);
  const std::string db_path = (fs::path(o.out) / "regolith.db").string();
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw std::invalid_argument("--out " + o.out + ": " + ec.message());
  const auto t0 = std::chrono::steady_clock::now();
  {
    const db::AddReport r = add_study_to(s, db_path);
    std::printf("regolith demo: study '%s' (%s fidelity): %zu jobs, %d new, %d already in %s\n", s.name.c_str(), s.fidelity.c_str(),
                s.jobs.size(), r.added, r.reused, db_path.c_str());
    if (r.spec_changed)
      std::printf("regolith demo: %s held another version of study '%s'; its jobs stay in the study (regolith study remove %s --db %s,\n"
                  "  then run the demo again, to start afresh)\n", db_path.c_str(), s.name.c_str(), s.name.c_str(), db_path.c_str());
  }
  std::fflush(stdout);
  RunOptions ro;
  ro.db = db_path, ro.study = s.name, ro.threads = o.threads, ro.log_s = 15;
  run_jobs(ro);
  if (g_exit_code == 130) {
    std::printf("regolith demo: stopped; running jobs were checkpointed. Run it again to go on where it stopped.\n");
    return;
  }
  g_exit_code = 0;  // failed attempts are in the report; the rest still gets fitted and shown
  FitCommand fc;
  fc.db = db_path, fc.study = s.name, fc.format = "none", fc.models = "poly,saturating,bekker";
  try {
    run_fit(fc);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regolith demo: fit: %s\n", e.what());
  }
  SurrogateCommand sc;
  sc.db = db_path, sc.study = s.name, sc.format = "none";
  try {
    run_surrogate_build(sc);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regolith demo: surrogate: %s\n", e.what());
  }
  ReportOptions rep;
  rep.db = db_path, rep.study = s.name, rep.out = o.out;
  const std::string index = write_report(rep);
  db::Store store = db::Store::open(db_path, false);
  print_summary(store, s.name);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\nregolith demo: done in %.0f s. Open %s\n", wall, index.c_str());
}

}  // namespace

void add_report_commands(CLI::App& app) {
  auto r = std::make_shared<ReportOptions>();
  CLI::App* rep = app.add_subcommand(
      "report",
      "Write a study's report into a folder: jobs.csv, curves.csv, fits.csv, surrogate.csv, series/JOB.csv; plots/ (gnuplot\n"
      "PNG and SVG, each with its .dat and .gp so it can be restyled and rendered again); pictures/ (grains, force\n"
      "network and trajectories under the wheel, PNG and SVG); snapshots/ (VTK .vtp for ParaView); and index.html,\n"
      "one page with every table and figure. The folder is written all or nothing: an earlier report there stays\n"
      "whole until the new one is complete. Example: regolith report earth_vs_moon --out out/earth_vs_moon");
  rep->add_option("study", r->study, "study name")->required();
  rep->add_option("--out", r->out, "the folder to write (made when missing)")->required();
  rep->add_option("--db", r->db, "the store")->capture_default_str();
  rep->add_option("--width", r->width, "width of the plots and pictures, pixels")->capture_default_str();
  rep->callback([r] {
    const std::string index = write_report(*r);
    std::printf("open %s\n", index.c_str());
  });

  auto d = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo",
      "The main job: queue the study (default: Earth against Moon at draft fidelity) into OUT/regolith.db, or reuse\n"
      "the jobs already there; run it on all cores with progress; fit the traction curves; build the surrogate; write\n"
      "the report to OUT; print the summary table and the path of OUT/index.html. Ctrl-C checkpoints; running it again\n"
      "goes on where it stopped and reuses every finished job.");
  demo->add_option("--study", d->study, "the study file")->capture_default_str();
  demo->add_option("--out", d->out, "the folder of the store and the report")->capture_default_str();
  demo->add_option("--threads", d->threads, "threads in all (0 = all cores)")->capture_default_str();
  demo->callback([d] { run_demo(*d); });
}

}  // namespace runner
