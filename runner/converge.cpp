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

std::optional<double> refinement_h(const std::string& key, double v) {
  if (!(v > 0)) return std::nullopt;
  if (key == "size_scale" || key == "dt_safety" || key == "speed_scale") return v;
  if (key == "stiffness_scale" || key == "travel") return 1 / v;
  if (key == "density_scale") return std::sqrt(v);  // density s acts like a wheel sqrt(s) times faster
  return std::nullopt;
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
    if (const auto h = refinement_h("size_scale", resolved(levels.back(), "size_scale"))) levels.back().h = *h;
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
      if (const auto h = refinement_h(key, x)) levels.back().h = *h;
    }
  }
  return levels;
}

Extrapolation richardson(std::vector<double> h, std::vector<double> f) {
  Extrapolation e;
  std::vector<std::size_t> order(h.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return h[a] < h[b]; });
  if (order.size() < 3) {
    e.why = "fewer than three levels";
    return e;
  }
  // The three nearest the limit, coarsest first: h1 > h2 > h3 > 0.
  const double h1 = h[order[2]], h2 = h[order[1]], h3 = h[order[0]];
  const double f1 = f[order[2]], f2 = f[order[1]], f3 = f[order[0]];
  if (!(h3 > 0) || !(h2 > h3) || !(h1 > h2)) {
    e.why = "the levels need three distinct positions above the limit";
    return e;
  }
  if (!std::isfinite(f1) || !std::isfinite(f2) || !std::isfinite(f3)) {
    e.why = "a level has no value";
    return e;
  }
  const double d1 = f1 - f2, d2 = f2 - f3;
  if (d2 == 0 || d1 / d2 <= 0) {
    e.why = "not monotone: the finest step changes direction";
    return e;
  }
  const double ratio = d1 / d2;
  const auto g = [&](double p) { return (std::pow(h1, p) - std::pow(h2, p)) / (std::pow(h2, p) - std::pow(h3, p)); };
  double lo = 1e-6, hi = 20;
  if (ratio <= g(lo)) {
    e.why = "diverging: the finest step is the larger";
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
  std::map<std::string, const Job*> by_params;
  for (const Job& j : loaded.done) by_params[j.r.params] = &j;
  const std::size_t nl = t.levels.size(), ns = slips.size(), nq = qs.size();
  t.cost.resize(nl);
  t.cells.assign(nl, std::vector<std::vector<Cell>>(ns, std::vector<Cell>(nq)));
  for (std::size_t l = 0; l < nl; ++l) {
    LevelCost& c = t.cost[l];
    std::vector<std::vector<const Job*>> per_slip(ns);
    for (const StudyJob& sj : t.levels[l].study.jobs) {
      ++c.total;
      const auto it = by_params.find(sj.params);
      if (it == by_params.end()) continue;
      const Job& j = *it->second;
      ++c.done;
      c.wall_s += number(j, "wall_seconds") + number(j, "bed_seconds");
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
        for (const Job* j : per_slip[s]) pts.push_back(point(*j, qs[q]));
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
          cell.se = pts[0].se;  // one bed: the block-averaging error of its window
        }
      }
  }
  // Deviations from the reference, relative to its largest |value| over the slips (a drawbar
  // pull near zero at low slip would make a per-slip ratio meaningless).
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
        const double noise = std::sqrt(c.se * c.se + r.se * r.se);
        c.z = static_cast<int>(l) == reference ? 0.0 : noise > 0 ? c.deviation / noise : kNaN;
      }
  }
  for (std::size_t l = 0; l < nl; ++l) {
    double ss = 0;
    for (std::size_t s = 0; s < ns; ++s)
      for (std::size_t q = 0; q < nq; ++q) ss += t.cells[l][s][q].relative * t.cells[l][s][q].relative;
    t.error[l] = std::sqrt(ss / static_cast<double>(ns * nq));  // NaN when a cell is missing
  }
  // Refinement paths: the presets (along their size scale), and each varied key with the
  // level it was varied around.
  std::map<std::string, std::vector<int>> paths;
  for (std::size_t l = 0; l < nl; ++l) {
    const Level& L = t.levels[l];
    if (!(L.h > 0)) continue;
    paths[L.knob.empty() ? "presets" : L.knob].push_back(static_cast<int>(l));
  }
  for (auto& [name, members] : paths) {
    if (name != "presets") {
      // The level varied around, at its own value of the key.
      for (std::size_t l = 0; l < nl; ++l) {
        const Level& L = t.levels[l];
        if (!L.knob.empty() || L.preset != t.levels[members.front()].preset) continue;
        if (const auto h = refinement_h(name, resolved(L, name))) {
          bool dup = false;
          for (int m : members) dup |= t.levels[m].h == *h;
          if (!dup) members.push_back(static_cast<int>(l));
        }
      }
    }
    if (members.size() < 3) continue;
    const auto h_of = [&](int l) {
      if (name == "presets") return t.levels[l].h;
      return t.levels[l].knob.empty() ? refinement_h(name, resolved(t.levels[l], name)).value_or(0) : t.levels[l].h;
    };
    std::sort(members.begin(), members.end(), [&](int a, int b) { return h_of(a) > h_of(b); });
    ConvergeTable::Path p;
    p.name = name;
    p.levels = members;
    p.estimate.assign(ns, std::vector<Extrapolation>(nq));
    for (std::size_t s = 0; s < ns; ++s)
      for (std::size_t q = 0; q < nq; ++q) {
        std::vector<double> h, f;
        for (int m : members) h.push_back(h_of(m)), f.push_back(t.cells[m][s][q].mean);
        p.estimate[s][q] = richardson(h, f);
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
                    "deviation", "relative_deviation", "z", "order", "note"});
  csv.comment("regolith converge: each level's cost and its deviation from the reference level '" + t.levels[t.reference].name + "'");
  csv.comment("mean over the replicates (beds); scatter_sd their sample standard deviation; se the mean's standard error");
  csv.comment("relative_deviation: deviation / the reference's largest |mean| over the slips; z: deviation / combined se");
  csv.comment("rows 'extrapolated (PATH)': Richardson's f0 of f = f0 + C h^p through the path's three finest levels");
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
        csv.cell(t.cells[t.reference][s][q].mean).cell(x.deviation).cell(x.relative).cell(x.z).cell(kNaN);
        csv.cell(static_cast<int>(l) == t.reference ? std::string("reference") : std::string());
      }
  }
  for (const auto& p : t.paths)
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Extrapolation& e = p.estimate[s][q];
        csv.begin_row().cell("extrapolated (" + p.name + ")").cell("").cell(p.name == "presets" ? "size_scale" : p.name).cell(kNaN).cell(0.0);
        for (int k = 0; k < 6; ++k) csv.cell(kNaN);
        csv.cell(t.slips[s]).cell(std::string(fitting::to_string(t.quantities[q]))).cell(e.ok() ? e.value : kNaN).cell(kNaN).cell(kNaN);
        csv.cell(t.cells[t.reference][s][q].mean).cell(kNaN).cell(kNaN).cell(kNaN).cell(e.ok() ? e.order : kNaN).cell(e.why);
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
    std::snprintf(line, sizeof line, "%-*s  %5s  %11s  %10s  %10s  %11s  %6s\n", static_cast<int>(w), short_name(t.quantities[q]),
                  "slip", "mean", "scatter", "se", "deviation", "z");
    s += line;
    for (std::size_t sl = 0; sl < t.slips.size(); ++sl)
      for (std::size_t l = 0; l < t.levels.size(); ++l) {
        const Cell& c = t.cells[l][sl][q];
        std::snprintf(line, sizeof line, "%-*s  %5.2f  %11s  %10s  %10s  %11s  %6s\n", static_cast<int>(w), t.levels[l].name.c_str(),
                      t.slips[sl], num(c.mean, "%.5g").c_str(), num(c.scatter, "%.3g").c_str(), num(c.se, "%.3g").c_str(),
                      static_cast<int>(l) == t.reference ? "reference" : num(c.deviation, "%+.4g").c_str(),
                      static_cast<int>(l) == t.reference ? "" : num(c.z, "%+.1f").c_str());
        s += line;
      }
  }
  for (const auto& p : t.paths) {
    s += "\nRichardson along " + std::string(p.name == "presets" ? "the presets (h = size_scale)" : p.name) + ", levels";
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
        j.field("relative_deviation", x.relative).field("z", x.z).end_object();
      }
    j.end_array().end_object();
  }
  j.end_array().key("extrapolations").begin_array();
  for (const auto& p : t.paths)
    for (std::size_t s = 0; s < t.slips.size(); ++s)
      for (std::size_t q = 0; q < t.quantities.size(); ++q) {
        const Extrapolation& e = p.estimate[s][q];
        j.begin_object().field("path", p.name).field("slip", t.slips[s]).field("quantity", fitting::to_string(t.quantities[q]));
        if (e.ok()) j.field("value", e.value).field("order", e.order);
        else j.field("why", e.why);
        j.end_object();
      }
  j.end_array().end_object();
  return j.str();
}

}  // namespace runner
