#include "runner/converge.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "reports/csv.hpp"
#include "runner/json.hpp"
#include "runner/text.hpp"

namespace runner {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double as_number(const ParamValue& v) {
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<long long>(&v)) return static_cast<double>(*i);
  return kNaN;
}

// The resolved value of a key in a level's first job.
double resolved(const Level& l, const std::string& key) {
  if (l.study.jobs.empty()) return kNaN;
  const ParamDef* d = find_param(key);
  return d ? as_number(d->get(inputs_from_params(l.study.jobs.front().params))) : kNaN;
}

}  // namespace

std::optional<Refinement> refinement(const std::string& key, double v) {
  if (!(v > 0)) return std::nullopt;
  if (key == "size_scale" || key == "speed_scale") return Refinement{v, 1};
  if (key == "stiffness_scale") return Refinement{1 / v, 1};
  if (key == "density_scale") return Refinement{std::sqrt(v), 1};
  if (key == "dt_safety") return Refinement{v, 0};
  if (key == "travel") return Refinement{1 / v, 0};
  return std::nullopt;
}

double t95(int dof) {
  static const double t[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                             2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086};
  if (dof < 1) return 1.960;
  if (dof <= 20) return t[dof - 1];
  return dof <= 30 ? 2.042 : dof <= 60 ? 2.000 : 1.960;
}

std::vector<Level> converge_ladder(const std::string& text, const std::string& source, const LadderSpec& spec,
                                   std::vector<std::string>* notes) {
  toml::table base;
  try {
    base = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw StudyError(source + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  if (base.contains("sweep"))
    throw StudyError(source + ": [sweep]: converge runs one scene over its ladder; leave the sweep out (the slips come from "
                     "--slips, the beds from --replicates)");
  if (spec.presets.empty() && spec.vary.empty()) throw StudyError("converge: no levels (give --levels, --vary or both)");
  if (spec.slips.empty()) throw StudyError("converge: --slips is empty");
  if (spec.replicates < 1) throw StudyError("converge: --replicates = " + std::to_string(spec.replicates) + " must be >= 1");
  const std::string name = base["study"]["name"].value_or(std::string("converge"));
  for (const ParamDef& d : param_defs())
    if (d.preset && notes && spec.presets.size() >= 2 && base[d.section][d.key])
      notes->push_back(source + " sets " + d.section + "." + d.key + ": every level runs at that value, so the presets differ only in "
                       "their other knobs");

  const auto make = [&](const std::string& preset, const ParamDef* knob, double value, const std::string& level_name) {
    toml::table t = base;
    if (!t.contains("study")) t.insert("study", toml::table{});
    toml::table& st = *t["study"].as_table();
    st.insert_or_assign("name", name + "-converge");
    st.insert_or_assign("fidelity", preset);
    if (knob) {
      if (!t.contains(knob->section)) t.insert(knob->section, toml::table{});
      toml::table& sec = *t[knob->section].as_table();
      if (knob->kind == ParamDef::Kind::integer) sec.insert_or_assign(knob->key, static_cast<std::int64_t>(std::llround(value)));
      else sec.insert_or_assign(knob->key, value);
    }
    toml::table sweep;
    toml::array slips;
    for (double s : spec.slips) slips.push_back(s);
    sweep.insert("slip", slips);
    if (spec.replicates > 1) sweep.insert("replicates", spec.replicates);
    t.insert_or_assign("sweep", sweep);
    std::ostringstream os;
    os << t;
    Level l;
    l.name = level_name;
    l.preset = preset;
    l.knob = knob ? knob->key : "";
    l.value = value;
    l.study = parse_study(os.str(), source + " (level " + level_name + ")");
    return l;
  };

  std::vector<Level> levels;
  std::set<std::string> names;
  for (const std::string& p : spec.presets) {
    if (!names.insert(p).second) throw StudyError("converge: --levels names " + p + " twice");
    levels.push_back(make(p, nullptr, kNaN, p));
    if (const auto r = refinement("size_scale", resolved(levels.back(), "size_scale"))) levels.back().h = r->h, levels.back().target = r->target;
  }
  for (const std::string& v : spec.vary) {
    const std::size_t eq = v.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == v.size())
      throw StudyError("converge: --vary '" + v + "' must be key=v1,v2,... (for example stiffness_scale=0.4,0.8)");
    const std::string key = v.substr(0, eq);
    const ParamDef* d = find_param(key);
    if (!d) throw StudyError("converge: --vary: unknown key '" + key + "' (regolith study keys lists them)");
    if (d->kind != ParamDef::Kind::number && d->kind != ParamDef::Kind::integer)
      throw StudyError("converge: --vary " + key + ": only number keys can be varied");
    if (key == "slip" || key == "seed") throw StudyError("converge: --vary " + key + ": slips and seeds are --slips and --replicates");
    for (const std::string& item : split_fields(v.substr(eq + 1), ',')) {
      const double x = parse_number(item, "--vary " + key);
      const std::string level_name = spec.around + " " + key + "=" + item;
      if (!names.insert(level_name).second) throw StudyError("converge: --vary gives " + level_name + " twice");
      levels.push_back(make(spec.around, d, x, level_name));
      if (const auto r = refinement(key, x)) levels.back().h = r->h, levels.back().target = r->target;
    }
  }
  return levels;
}

Extrapolation richardson(std::vector<double> h, std::vector<double> f, double target, std::vector<double> se) {
  Extrapolation e;
  if (se.size() != h.size()) se.assign(h.size(), 0.0);
  std::vector<std::size_t> order(h.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return h[a] < h[b]; });
  if (order.size() < 3) {
    e.why = "fewer than three levels";
    return e;
  }
  // The three nearest the target, coarsest first: h1 > h2 > h3 > target.
  const std::size_t i1 = order[2], i2 = order[1], i3 = order[0];
  const double h1 = h[i1] - target, h2 = h[i2] - target, h3 = h[i3] - target;
  if (h3 == 0) {
    e.why = "a level sits at the target: its value is the answer";
    return e;
  }
  if (!(h3 > 0) || !(h2 > h3) || !(h1 > h2)) {
    e.why = "the levels need three distinct positions on one side of the target";
    return e;
  }
  const double f1 = f[i1], f2 = f[i2], f3 = f[i3];
  if (!std::isfinite(f1) || !std::isfinite(f2) || !std::isfinite(f3)) {
    e.why = "a level has no value";
    return e;
  }
  const double d1 = f1 - f2, d2 = f2 - f3;
  const double noise = std::sqrt(se[i2] * se[i2] + se[i3] * se[i3]);
  if (std::isfinite(noise) && std::fabs(d2) <= 2 * noise) {
    e.why = "the finest step is within twice its standard error";
    return e;
  }
  if (d2 == 0 || d1 / d2 <= 0) {
    e.why = "not monotone: the finest step changes direction";
    return e;
  }
  const double ratio = d1 / d2;
  const auto g = [&](double p) { return (std::pow(h1, p) - std::pow(h2, p)) / (std::pow(h2, p) - std::pow(h3, p)); };
  constexpr double kMinOrder = 0.3, kMaxOrder = 20;
  double lo = kMinOrder, hi = kMaxOrder;
  if (ratio <= g(lo)) {
    e.why = "order below 0.3: no clear convergence";
    return e;
  }
  if (ratio >= g(hi)) {
    e.why = "order above 20";
    return e;
  }
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) < ratio ? lo : hi) = mid;
  }
  e.order = 0.5 * (lo + hi);
  // f = f_t + C (h - target)^p: f_t at the target.
  const double c = d2 / (std::pow(h2, e.order) - std::pow(h3, e.order));
  e.value = f3 - c * std::pow(h3, e.order);
  return e;
}

std::vector<fitting::Quantity> converge_quantities(const std::string& list) {
  std::vector<fitting::Quantity> qs;
  for (const std::string& n : split_fields(list, ',')) {
    fitting::Quantity q;
    if (n == "dp") q = fitting::Quantity::dp_over_w;
    else if (n == "torque") q = fitting::Quantity::t_over_wr;
    else {
      try {
        q = fitting::quantity(n);
      } catch (const std::invalid_argument&) {
        throw std::invalid_argument("--quantities: unknown quantity '" + n +
                                    "' (dp = DP/W, torque = T/(W r), sinkage, drawbar_pull, dp_over_w, t_over_wr)");
      }
    }
    if (std::find(qs.begin(), qs.end(), q) == qs.end()) qs.push_back(q);
  }
  if (qs.empty()) throw std::invalid_argument("--quantities is empty");
  return qs;
}

ConvergeTable converge_table(std::vector<Level> levels, const Loaded& loaded, const std::vector<fitting::Quantity>& qs,
                             const std::vector<double>& slips, int reference) {
  ConvergeTable t;
  t.levels = std::move(levels);
  t.quantities = qs;
  t.slips = slips;
  t.reference = reference;
  std::map<std::string, const Job*> by_identity;
  for (const Job& j : loaded.done) by_identity[j.r.identity] = &j;
  const std::size_t nl = t.levels.size(), ns = slips.size(), nq = qs.size();
  t.cost.resize(nl);
  t.cells.assign(nl, std::vector<std::vector<Cell>>(ns, std::vector<Cell>(nq)));
  // Each finished bed's value by its seed: [level][slip][quantity] seed -> value.
  std::vector<std::vector<std::vector<std::map<std::string, double>>>> by_seed(
      nl, std::vector<std::vector<std::map<std::string, double>>>(ns, std::vector<std::map<std::string, double>>(nq)));
  for (std::size_t l = 0; l < nl; ++l) {
    LevelCost& c = t.cost[l];
    std::vector<std::vector<const Job*>> per_slip(ns);
    for (const StudyJob& sj : t.levels[l].study.jobs) {
      ++c.total;
      const auto it = by_identity.find(sj.identity);
      if (it == by_identity.end()) continue;
      const Job& j = *it->second;
      ++c.done;
      c.wall_s += number(j, "wall_seconds");  // from the claim: building or waiting for its bed included
      double steps = 0;
      for (const char* k : {"resettle_steps", "lower_steps", "sink_steps", "drive_steps"}) steps += number(j, k);
      c.element_steps += number(j, "elements") * steps;
      c.memory_mb = std::max(c.memory_mb, number(j, "memory_bytes") / 1e6);
      for (std::size_t s = 0; s < ns; ++s)
        if (std::fabs(j.slip - slips[s]) < 1e-12) per_slip[s].push_back(&j);
    }
    if (c.done > 0) c.wall_s /= c.done, c.element_steps /= c.done;
    for (std::size_t s = 0; s < ns; ++s)
      for (std::size_t q = 0; q < nq; ++q) {
        Cell& cell = t.cells[l][s][q];
        std::vector<fitting::Point> pts;
        for (const Job* j : per_slip[s]) {
          pts.push_back(point(*j, qs[q]));
          by_seed[l][s][q][j->p.at("seed")] = pts.back().value;
        }
        cell.n = static_cast<int>(pts.size());
        if (pts.empty()) {
          cell.mean = cell.scatter = cell.se = kNaN;
          continue;
        }
        double sum = 0;
        for (const auto& p : pts) sum += p.value;
        cell.mean = sum / cell.n;
        if (cell.n >= 2) {
          double ss = 0;
          for (const auto& p : pts) ss += (p.value - cell.mean) * (p.value - cell.mean);
          cell.scatter = std::sqrt(ss / (cell.n - 1));
          cell.se = cell.scatter / std::sqrt(static_cast<double>(cell.n));
        } else {
          cell.scatter = kNaN;
          cell.se = pts[0].se;  // one bed: the block-averaging error of its window only
        }
      }
  }
  // Deviations from the reference, relative to its largest |value| over the slips (a drawbar
  // pull near zero at low slip would make a per-slip ratio meaningless). Two levels that ran
  // the same seeds are compared bed by bed: their beds (or bed draws) are shared, so the
  // difference's scatter is what counts, with n - 1 degrees of freedom.
  t.error.assign(nl, 0.0);
  for (std::size_t q = 0; q < nq; ++q) {
    double scale = 0;
    for (std::size_t s = 0; s < ns; ++s) scale = std::max(scale, std::fabs(t.cells[reference][s][q].mean));
    for (std::size_t l = 0; l < nl; ++l)
      for (std::size_t s = 0; s < ns; ++s) {
        Cell& c = t.cells[l][s][q];
        const Cell& r = t.cells[reference][s][q];
        c.deviation = c.mean - r.mean;
        c.relative = scale > 0 ? c.deviation / scale : kNaN;
        if (static_cast<int>(l) == reference) {
          c.se_deviation = c.z = c.z95 = 0;
          continue;
        }
        const auto& mine = by_seed[l][s][q];
        const auto& ref = by_seed[reference][s][q];
        bool same_seeds = mine.size() >= 2 && mine.size() == ref.size();
        for (const auto& [seed, v] : mine) same_seeds = same_seeds && ref.count(seed);
        int dof = 0;
        if (same_seeds) {
          std::vector<double> d;
          for (const auto& [seed, v] : mine) d.push_back(v - ref.at(seed));
          double m = 0, ss = 0;
          for (double x : d) m += x;
          m /= static_cast<double>(d.size());
          for (double x : d) ss += (x - m) * (x - m);
          c.paired = true;
          c.se_deviation = std::sqrt(ss / static_cast<double>(d.size() - 1) / static_cast<double>(d.size()));
          dof = static_cast<int>(d.size()) - 1;
        } else {
          c.se_deviation = std::sqrt(c.se * c.se + r.se * r.se);
          dof = c.n >= 2 && r.n >= 2 ? std::min(c.n, r.n) - 1 : 0;  // one bed: the windows' errors, normal
        }
        c.z = c.se_deviation > 0 ? c.deviation / c.se_deviation : kNaN;
        c.z95 = t95(dof);
      }
  }
  for (std::size_t l = 0; l < nl; ++l) {
    double ss = 0;
    for (std::size_t s = 0; s < ns; ++s)
      for (std::size_t q = 0; q < nq; ++q) ss += t.cells[l][s][q].relative * t.cells[l][s][q].relative;
    t.error[l] = std::sqrt(ss / static_cast<double>(ns * nq));  // NaN when a cell is missing
  }
  // Refinement paths: the presets (along their size scale, a heuristic path, since every preset
  // knob moves with it), and each varied key with the level it was varied around.
  std::map<std::string, std::vector<int>> paths;
  for (std::size_t l = 0; l < nl; ++l) {
    const Level& L = t.levels[l];
    if (!(L.h > 0)) continue;
    paths[L.knob.empty() ? "presets" : L.knob].push_back(static_cast<int>(l));
  }
  for (auto& [name, members] : paths) {
    std::map<int, Refinement> at;
    for (int m : members) at[m] = {t.levels[m].h, t.levels[m].target};
    if (name != "presets") {
      // The level varied around, at its own value of the key.
      for (std::size_t l = 0; l < nl; ++l) {
        const Level& L = t.levels[l];
        if (!L.knob.empty() || L.preset != t.levels[members.front()].preset) continue;
        if (const auto r = refinement(name, resolved(L, name))) {
          bool dup = false;
          for (int m : members) dup |= at[m].h == r->h;
          if (!dup) members.push_back(static_cast<int>(l)), at[static_cast<int>(l)] = *r;
        }
      }
    }
    if (members.size() < 3) continue;
    std::sort(members.begin(), members.end(), [&](int a, int b) { return at[a].h > at[b].h; });
    ConvergeTable::Path p;
    p.name = name;
    p.target = at[members.front()].target;
    p.levels = members;
    p.estimate.assign(ns, std::vector<Extrapolation>(nq));
    for (std::size_t s = 0; s < ns; ++s)
      for (std::size_t q = 0; q < nq; ++q) {
        std::vector<double> h, f, se;
        for (int m : members) h.push_back(at[m].h), f.push_back(t.cells[m][s][q].mean), se.push_back(t.cells[m][s][q].se);
        p.estimate[s][q] = richardson(h, f, p.target, se);
      }
    t.paths.push_back(std::move(p));
  }
  return t;
}

namespace {
const char* short_name(fitting::Quantity q) {
  switch (q) {
    case fitting::Quantity::dp_over_w: return "DP/W";
    case fitting::Quantity::t_over_wr: return "T/(W r)";
    case fitting::Quantity::sinkage: return "sinkage m";
    case fitting::Quantity::drawbar_pull: return "DP N";
    case fitting::Quantity::torque: return "T N m";
  }
  return "?";
}
}  // namespace

std::string converge_csv(const ConvergeTable& t) {
  reports::Csv csv({"level", "preset", "knob", "value", "h", "jobs_done", "jobs", "wall_s_per_job", "element_steps_per_job",
                    "memory_MB", "error_rms_relative", "slip", "quantity", "mean", "scatter_sd", "se", "reference_mean",
                    "deviation", "relative_deviation", "se_deviation", "paired", "z", "z95", "order", "note"});
  csv.comment("regolith converge: each level's cost and its deviation from the reference level '" + t.levels[t.reference].name + "'");
  csv.comment("mean over the replicates (beds); scatter_sd their sample standard deviation; se the mean's standard error");
  csv.comment("(with one bed, the block-averaging error of its window only: the bed-to-bed scatter is not in it)");
  csv.comment("relative_deviation: deviation / the reference's largest |mean| over the slips; se_deviation: from the per-seed");
  csv.comment("differences when paired = 1 (both levels ran the same seeds), else the two se combined; z = deviation / se_deviation,");
  csv.comment("a bias at 95 % when |z| > z95 (Student's t for the degrees of freedom)");
  csv.comment("rows 'extrapolated (PATH)': Richardson's f = f_t + C (h - target)^p through the path's three levels nearest its target,");
  csv.comment("at the target (h holds it); the presets' path moves every preset knob at once, so its estimate is a heuristic");
  for (std::size_t l = 0; l < t.levels.size(); ++l) {
    const Level& L = t.levels[l];
    const LevelCost& c = t.cost[l];
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Cell& x = t.cells[l][s][q];
        csv.begin_row().cell(L.name).cell(L.preset).cell(L.knob).cell(L.knob.empty() ? kNaN : L.value).cell(L.h > 0 ? L.h : kNaN);
        csv.cell(c.done).cell(c.total).cell(c.done ? c.wall_s : kNaN).cell(c.done ? c.element_steps : kNaN);
        csv.cell(c.done && c.memory_mb > 0 ? c.memory_mb : kNaN).cell(t.error[l]);
        csv.cell(t.slips[s]).cell(std::string(fitting::to_string(t.quantities[q]))).cell(x.mean).cell(x.scatter).cell(x.se);
        csv.cell(t.cells[t.reference][s][q].mean).cell(x.deviation).cell(x.relative).cell(x.se_deviation).cell(x.paired ? 1 : 0);
        csv.cell(x.z).cell(x.z95).cell(kNaN);
        std::string note = static_cast<int>(l) == t.reference ? "reference" : "";
        if (x.n == 1) note += std::string(note.empty() ? "" : "; ") + "one bed: window error only";
        csv.cell(note);
      }
  }
  for (const auto& p : t.paths)
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Extrapolation& e = p.estimate[s][q];
        csv.begin_row().cell("extrapolated (" + p.name + ")").cell("").cell(p.name == "presets" ? "size_scale" : p.name).cell(kNaN).cell(p.target);
        for (int k = 0; k < 6; ++k) csv.cell(kNaN);
        csv.cell(t.slips[s]).cell(std::string(fitting::to_string(t.quantities[q]))).cell(e.ok() ? e.value : kNaN).cell(kNaN).cell(kNaN);
        csv.cell(t.cells[t.reference][s][q].mean);
        for (int k = 0; k < 6; ++k) csv.cell(kNaN);
        csv.cell(e.ok() ? e.order : kNaN).cell(e.why);
      }
  return csv.str();
}

std::string converge_text(const ConvergeTable& t) {
  std::string s;
  char line[400];
  const auto num = [](double v, const char* f) {
    if (!std::isfinite(v)) return std::string("-");
    char b[40];
    std::snprintf(b, sizeof b, f, v);
    return std::string(b);
  };
  std::size_t w = 5;
  for (const Level& l : t.levels) w = std::max(w, l.name.size());
  std::snprintf(line, sizeof line, "%-*s  %7s  %10s  %16s  %9s  %s\n", static_cast<int>(w), "level", "jobs", "wall s/job",
                "element-steps/job", "memory MB", "error vs reference (RMS of relative deviations)");
  s += line;
  for (std::size_t l = 0; l < t.levels.size(); ++l) {
    const LevelCost& c = t.cost[l];
    const std::string jobs = std::to_string(c.done) + "/" + std::to_string(c.total);
    std::snprintf(line, sizeof line, "%-*s  %7s  %10s  %16s  %9s  %s\n", static_cast<int>(w), t.levels[l].name.c_str(), jobs.c_str(),
                  num(c.done ? c.wall_s : NAN, "%.1f").c_str(), num(c.done ? c.element_steps : NAN, "%.3g").c_str(),
                  num(c.memory_mb > 0 ? c.memory_mb : NAN, "%.1f").c_str(),
                  static_cast<int>(l) == t.reference ? "reference" : num(t.error[l], "%.3g").c_str());
    s += line;
  }
  for (std::size_t q = 0; q < t.quantities.size(); ++q) {
    s += "\n";
    std::snprintf(line, sizeof line, "%-*s  %5s  %11s  %10s  %10s  %11s  %10s  %6s  %5s\n", static_cast<int>(w), short_name(t.quantities[q]),
                  "slip", "mean", "scatter", "se", "deviation", "its se", "z", "z95");
    s += line;
    for (std::size_t sl = 0; sl < t.slips.size(); ++sl)
      for (std::size_t l = 0; l < t.levels.size(); ++l) {
        const Cell& c = t.cells[l][sl][q];
        const bool ref = static_cast<int>(l) == t.reference;
        const bool bias = !ref && std::isfinite(c.z) && std::fabs(c.z) > c.z95;
        std::snprintf(line, sizeof line, "%-*s  %5.2f  %11s  %10s  %10s  %11s  %10s  %6s  %5s%s%s\n", static_cast<int>(w),
                      t.levels[l].name.c_str(), t.slips[sl], num(c.mean, "%.5g").c_str(), num(c.scatter, "%.3g").c_str(),
                      num(c.se, "%.3g").c_str(), ref ? "reference" : num(c.deviation, "%+.4g").c_str(),
                      ref ? "" : num(c.se_deviation, "%.3g").c_str(), ref ? "" : num(c.z, "%+.1f").c_str(),
                      ref ? "" : num(c.z95, "%.1f").c_str(), bias ? "  bias" : "", c.n == 1 ? "  (one bed: window error only)" : "");
        s += line;
      }
  }
  s += "\n(its se: from the per-bed differences where both levels ran the same seeds; a deviation is a bias at 95 % when\n"
       " |z| > z95, Student's t for its degrees of freedom)\n";
  for (const auto& p : t.paths) {
    s += "\nRichardson along " +
         std::string(p.name == "presets" ? "the presets (h = size_scale to 1; a heuristic: every preset knob moves with it)"
                                         : p.name + " (to h = " + num(p.target, "%g") + ")") +
         ", levels";
    for (int m : p.levels) s += " " + t.levels[m].name + (m == p.levels.back() ? "" : ",");
    s += ":\n";
    for (std::size_t sl = 0; sl < t.slips.size(); ++sl)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Extrapolation& e = p.estimate[sl][q];
        if (e.ok()) std::snprintf(line, sizeof line, "  %-10s slip %.2f: %.5g (order %.2f)\n", short_name(t.quantities[q]), t.slips[sl], e.value, e.order);
        else std::snprintf(line, sizeof line, "  %-10s slip %.2f: no estimate (%s)\n", short_name(t.quantities[q]), t.slips[sl], e.why.c_str());
        s += line;
      }
  }
  return s;
}

std::string converge_json(const ConvergeTable& t) {
  Json j;
  j.begin_object().field("reference", t.levels[t.reference].name).key("levels").begin_array();
  for (std::size_t l = 0; l < t.levels.size(); ++l) {
    const Level& L = t.levels[l];
    const LevelCost& c = t.cost[l];
    j.begin_object().field("name", L.name).field("preset", L.preset).field("knob", L.knob);
    if (!L.knob.empty()) j.field("value", L.value);
    j.field("jobs_done", c.done).field("jobs", c.total).field("wall_s_per_job", c.wall_s).field("element_steps_per_job", c.element_steps);
    j.field("memory_MB", c.memory_mb).field("error", t.error[l]).key("cells").begin_array();
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Cell& x = t.cells[l][s][q];
        j.begin_object().field("slip", t.slips[s]).field("quantity", fitting::to_string(t.quantities[q])).field("n", x.n);
        j.field("mean", x.mean).field("scatter_sd", x.scatter).field("se", x.se).field("deviation", x.deviation);
        j.field("relative_deviation", x.relative).field("se_deviation", x.se_deviation).field("paired", x.paired);
        j.field("z", x.z).field("z95", x.z95).end_object();
      }
    j.end_array().end_object();
  }
  j.end_array().key("extrapolations").begin_array();
  for (const auto& p : t.paths)
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Extrapolation& e = p.estimate[s][q];
        j.begin_object().field("path", p.name).field("target", p.target).field("slip", t.slips[s]);
        j.field("quantity", fitting::to_string(t.quantities[q]));
        if (e.ok()) j.field("value", e.value).field("order", e.order);
        else j.field("why", e.why);
        j.end_object();
      }
  j.end_array().end_object();
  return j.str();
}

}  // namespace runner
