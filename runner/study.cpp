#include "runner/study.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <toml++/toml.h>
#include <xxhash.h>

#include "dem/scenes/bed.hpp"
#include "dem/world.hpp"
#include "runner/fidelity.hpp"
#include "runner/flat_json.hpp"
#include "runner/json.hpp"

namespace runner {
namespace {

using Kind = ParamDef::Kind;

template <class Ref>
ParamDef number(const char* section, const char* key, const char* unit, double lo, bool lo_open, double hi, bool hi_open,
                const char* help, Ref ref) {
  ParamDef d;
  d.section = section, d.key = key, d.kind = Kind::number, d.unit = unit, d.help = help;
  d.lo = lo, d.lo_open = lo_open, d.hi = hi, d.hi_open = hi_open;
  d.set = [ref](WheelInputs& w, const ParamValue& v) { ref(w) = std::get<double>(v); };
  d.get = [ref](const WheelInputs& w) -> ParamValue { return ref(const_cast<WheelInputs&>(w)); };
  return d;
}

template <class Ref>
ParamDef integer(const char* section, const char* key, double lo, double hi, const char* help, Ref ref) {
  ParamDef d;
  d.section = section, d.key = key, d.kind = Kind::integer, d.help = help, d.lo = lo, d.hi = hi;
  d.set = [ref](WheelInputs& w, const ParamValue& v) {
    ref(w) = static_cast<std::remove_reference_t<decltype(ref(w))>>(std::get<long long>(v));
  };
  d.get = [ref](const WheelInputs& w) -> ParamValue { return static_cast<long long>(ref(const_cast<WheelInputs&>(w))); };
  return d;
}

template <class Ref>
ParamDef text(const char* section, const char* key, std::vector<std::string> choices, const char* help, Ref ref) {
  ParamDef d;
  d.section = section, d.key = key, d.kind = Kind::text, d.help = help, d.choices = std::move(choices);
  d.set = [ref](WheelInputs& w, const ParamValue& v) { ref(w) = std::get<std::string>(v); };
  d.get = [ref](const WheelInputs& w) -> ParamValue { return ref(const_cast<WheelInputs&>(w)); };
  return d;
}

template <class Ref>
ParamDef boolean(const char* section, const char* key, const char* help, Ref ref) {
  ParamDef d;
  d.section = section, d.key = key, d.kind = Kind::boolean, d.help = help;
  d.set = [ref](WheelInputs& w, const ParamValue& v) { ref(w) = std::get<bool>(v); };
  d.get = [ref](const WheelInputs& w) -> ParamValue { return ref(const_cast<WheelInputs&>(w)); };
  return d;
}

template <class Ref>
ParamDef list(const char* section, const char* key, Kind kind, const char* help, Ref ref) {
  ParamDef d;
  d.section = section, d.key = key, d.kind = kind, d.help = help, d.lo = 0, d.hi = 1;
  d.set = [ref](WheelInputs& w, const ParamValue& v) {
    ref(w) = std::get<std::remove_cvref_t<decltype(ref(w))>>(v);
  };
  d.get = [ref](const WheelInputs& w) -> ParamValue { return ref(const_cast<WheelInputs&>(w)); };
  return d;
}

ParamDef preset(ParamDef d) {
  d.preset = true;
  return d;
}

ParamDef neutral_at(ParamDef d, ParamValue v) {
  d.neutral = std::move(v);
  return d;
}

std::vector<ParamDef> make_defs() {
  using W = WheelInputs;
  std::vector<ParamDef> d;
  d.push_back(text("study", "fidelity", {"draft", "standard", "paper"}, "preset of the speed knobs marked 'preset'",
                   [](W& w) -> std::string& { return w.fidelity; }));
  // [terrain]
  d.push_back(text("terrain", "gsd", {}, "grain size distribution: li2010-scaled or \"d_mm:percent,...\"",
                   [](W& w) -> std::string& { return w.bed.gsd; }));
  d.push_back(list("terrain", "shapes", Kind::texts, "built-in shape templates the grains are drawn from (lobe1..lobe4)",
                   [](W& w) -> std::vector<std::string>& { return w.bed.shapes; }));
  d.push_back(list("terrain", "shape_templates", Kind::texts, "user templates \"centre;angle/distance/radius;...\" (replace shapes)",
                   [](W& w) -> std::vector<std::string>& { return w.bed.templates; }));
  d.push_back(text("terrain", "shape_model", {"clump", "disk"}, "clump (templates) or disk (one disk per grain)",
                   [](W& w) -> std::string& { return w.bed.shape_model; }));
  d.push_back(neutral_at(text("terrain", "bed_csv", {},
                              "settle the disks of this CSV (x,y,radius[,body] in m, another code's bed; a path relative to the "
                              "study file) as the bed instead of building one: its bounding box sets the bin, its grains the GSD",
                              [](W& w) -> std::string& { return w.bed.bed_csv; }),
                         std::string()));
  d.push_back(number("terrain", "rolling_friction", "-", 0, false, 1, false, "rolling resistance of the grains (disk model)",
                     [](W& w) -> double& { return w.bed.rolling_friction; }));
  d.push_back(preset(number("terrain", "size_scale", "-", 0, true, 50, false, "multiplies every grain diameter",
                            [](W& w) -> double& { return w.size_scale; })));
  d.push_back(preset(number("terrain", "depth", "m", 0, true, 2, false, "height the packed grains fill before settling",
                            [](W& w) -> double& { return w.depth; })));
  d.push_back(neutral_at(
      preset(number("terrain", "bed_length", "m", 0, false, 100, false,
                    "bin length; 0 = what the test needs (its travel plus the wheel's outer diameter before and after)",
                    [](W& w) -> double& { return w.bed_length; })),
      0.0));
  d.push_back(number("terrain", "grading_surface", "-", 0, true, 10, false, "size multiplier at the surface",
                     [](W& w) -> double& { return w.bed.grading_surface; }));
  d.push_back(number("terrain", "grading_bottom", "-", 0, true, 10, false, "size multiplier at the bottom of the bin",
                     [](W& w) -> double& { return w.bed.grading_bottom; }));
  d.push_back(text("terrain", "mass_model", {"disk", "sphere"}, "disk (rho pi R^2 per metre) or sphere ((4/3) pi R^3 rho)",
                   [](W& w) -> std::string& { return w.bed.mass_model; }));
  d.push_back(number("terrain", "density", "kg/m^3", 100, false, 25000, false, "grain density (Table 2: 2770)",
                     [](W& w) -> double& { return w.bed.density; }));
  d.push_back(number("terrain", "kn", "N/m per m", 0, true, 1e12, false, "normal contact stiffness before stiffness_scale",
                     [](W& w) -> double& { return w.bed.kn; }));
  d.push_back(number("terrain", "ks", "N/m per m", 0, true, 1e12, false, "tangential contact stiffness before stiffness_scale",
                     [](W& w) -> double& { return w.bed.ks; }));
  d.push_back(preset(number("terrain", "stiffness_scale", "-", 0, true, 100, false, "multiplies kn and ks of grains, walls, wheel",
                            [](W& w) -> double& { return w.stiffness_scale; })));
  d.push_back(number("terrain", "friction", "-", 0, false, 5, false, "grain friction coefficient (Table 2: 0.18)",
                     [](W& w) -> double& { return w.bed.friction; }));
  d.push_back(number("terrain", "damping", "-", 0, false, 1, false, "critical-damping ratio (Table 2: 0.7; 1 = critical)",
                     [](W& w) -> double& { return w.bed.damping; }));
  d.push_back(number("terrain", "wall_friction", "-", 0, false, 5, false, "friction of the bin walls",
                     [](W& w) -> double& { return w.bed.wall_friction; }));
  d.push_back(number("terrain", "kinetic_ratio", "-", 0, true, 1, true, "settled below this kinetic / potential-scale energy",
                     [](W& w) -> double& { return w.bed.kinetic_ratio; }));
  d.push_back(number("terrain", "unbalanced_ratio", "-", 0, true, 1, true, "... and this mean unbalanced-force ratio",
                     [](W& w) -> double& { return w.bed.unbalanced_ratio; }));
  d.push_back(integer("terrain", "max_settle_steps", 0, 1e12, "settling budget (0 = twenty fall times)",
                      [](W& w) -> long long& { return w.bed.max_settle_steps; }));
  d.push_back(integer("terrain", "seed", 0, 9007199254740992.0, "seed of the bed (replicates add 1, 2, ...)",
                      [](W& w) -> unsigned long long& { return w.bed.seed; }));
  d.push_back(number("terrain", "bed_gravity", "m/s^2", 0, true, 100, false, "gravity the bed forms at (default: gravity)",
                     [](W& w) -> double& { return w.bed_gravity; }));
  // [wheel]
  d.push_back(number("wheel", "diameter", "m", 0, true, 5, false, "rim diameter without lugs (Table 3: 0.22)",
                     [](W& w) -> double& { return w.test.wheel.diameter; }));
  d.push_back(number("wheel", "width", "m", 0, true, 5, false, "wheel width B (Table 3: 0.16)",
                     [](W& w) -> double& { return w.test.wheel.width; }));
  d.push_back(integer("wheel", "lugs", 0, 360, "number of lugs, 0 = smooth (Table 3: 18)", [](W& w) -> int& { return w.test.wheel.lugs; }));
  d.push_back(number("wheel", "lug_thickness", "m", 0, true, 0.5, false, "lug thickness (Table 3: 0.003)",
                     [](W& w) -> double& { return w.test.wheel.lug_thickness; }));
  d.push_back(number("wheel", "lug_height", "m", 0, true, 0.5, false, "lug height beyond the rim (Table 3: 0.025)",
                     [](W& w) -> double& { return w.test.wheel.lug_height; }));
  d.push_back(number("wheel", "mass", "kg", 0, true, 1e5, false, "wheel load W (Table 3: 11.8)",
                     [](W& w) -> double& { return w.test.wheel.mass; }));
  d.push_back(text("wheel", "geometry", {"exact", "clump"}, "exact (rim circle + rounded lugs) or clump (the paper's disks)",
                   [](W& w) -> std::string& { return w.geometry; }));
  d.push_back(number("wheel", "wheel_friction", "-", 0, false, 5, false, "wheel-soil friction (default: the grain friction)",
                     [](W& w) -> double& { return w.wheel_friction; }));
  d.push_back(number("wheel", "rpm", "rpm", 0, true, 1000, false, "wheel speed before speed_scale (Table 3: 5)",
                     [](W& w) -> double& { return w.rpm; }));
  d.push_back(preset(number("wheel", "speed_scale", "-", 0, true, 1000, false, "multiplies the wheel speed",
                            [](W& w) -> double& { return w.speed_scale; })));
  // [environment]
  d.push_back(number("environment", "gravity", "m/s^2", 0, true, 100, false, "gravity of the soil (Earth 9.81, Moon 1.63)",
                     [](W& w) -> double& { return w.gravity; }));
  d.push_back(number("environment", "load_gravity", "m/s^2", 0, true, 100, false, "gravity of the wheel load (default: gravity)",
                     [](W& w) -> double& { return w.load_gravity; }));
  d.push_back(number("environment", "charge_scale", "-", 0, false, 1e9, false, "photoelectric charge multiplier (Eq. 11), 0 = none",
                     [](W& w) -> double& { return w.charge_scale; }));
  d.push_back(number("environment", "field", "V/m", -1e7, false, 1e7, false, "surface electric field E (Table 4: 9.9)",
                     [](W& w) -> double& { return w.field; }));
  d.push_back(number("environment", "subsolar_angle", "deg", 0, false, 90, false, "angle from the subsolar point (Table 4: 0-6)",
                     [](W& w) -> double& { return w.subsolar_angle; }));
  d.push_back(boolean("environment", "coulomb", "Debye-screened repulsion between the grain charges",
                      [](W& w) -> bool& { return w.coulomb; }));
  d.push_back(number("environment", "debye_length", "m", 0, true, 1e6, false, "screening length of the repulsion",
                     [](W& w) -> double& { return w.debye_length; }));
  d.push_back(number("environment", "coulomb_cutoff", "m", 0, false, 10, false, "cutoff of the repulsion (0 = three grain diameters)",
                     [](W& w) -> double& { return w.coulomb_cutoff; }));
  d.push_back(neutral_at(number("environment", "charge_skip_ratio", "-", 0, false, 1, false,
                                "leave electrostatics out when their estimated largest force is below this fraction of a "
                                "grain's weight (0 = never)",
                                [](W& w) -> double& { return w.charge_skip_ratio; }),
                         0.0));
  // [run]
  d.push_back(number("run", "slip", "-", -1, false, 1, false, "slip i = 1 - v/(omega r); below 0 only with braking = true",
                     [](W& w) -> double& { return w.test.slip; }));
  d.push_back(boolean("run", "braking", "allow slip below 0 (a wheel pushed faster than it turns)", [](W& w) -> bool& { return w.braking; }));
  d.push_back(preset(number("run", "travel", "m", 0, true, 100, false, "rim travel of the drive phase",
                            [](W& w) -> double& { return w.travel; })));
  d.push_back(number("run", "window", "-", 0, true, 1, false, "average over this last fraction of the drive",
                     [](W& w) -> double& { return w.test.window; }));
  d.push_back(number("run", "lower_speed", "m/s", 0, true, 10, false, "speed the wheel is lowered at",
                     [](W& w) -> double& { return w.test.lower_speed; }));
  d.push_back(number("run", "gap", "m", 0, false, 0.5, false, "lug tips above the surface at placement",
                     [](W& w) -> double& { return w.test.gap; }));
  d.push_back(number("run", "dt_safety", "-", 0, true, 1, false,
                     "time step as a fraction of the critical one (above 1 the step would exceed it)",
                     [](W& w) -> double& { return w.bed.dt_safety; }));
  d.push_back(neutral_at(number("run", "density_scale", "-", 1, false, 1e4, false,
                                "grain and wheel inertia x this, gravity / this: weights and elastic forces stay, the step "
                                "grows as its root (quasi-static flow only: see inertial_number)",
                                [](W& w) -> double& { return w.density_scale; }),
                         1.0));
  d.push_back(neutral_at(number("run", "skin", "m", 0, false, 0.05, false,
                                "Verlet skin of the contact search; 0 = chosen at each neighbour rebuild from the fastest speeds, the grain pairs' from the elements', the capsule pairs' from the elements' and the capsules' (0.05-0.4 x the smallest radius)",
                                [](W& w) -> double& { return w.skin; }),
                         0.0));
  d.push_back(neutral_at(number("run", "freeze_radius", "outer wheel radii", 0, false, 100, false,
                                "far-field freezing while driving: settled grains farther than this from the wheel's centre "
                                "are held still and their contacts with each other skipped; 0 = off, else at least 1.5",
                                [](W& w) -> double& { return w.test.freeze_radius; }),
                         0.0));
  d.push_back(integer("run", "series_points", 2, 1e6, "length of the stored time series",
                      [](W& w) -> int& { return w.test.series_points; }));
  d.push_back(list("run", "snapshots", Kind::numbers, "particle snapshots at these fractions of the drive (0-1)",
                   [](W& w) -> std::vector<double>& { return w.test.snapshots; }));
  return d;
}

std::string fmt_number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string show(const ParamValue& v) {
  struct {
    std::string operator()(double x) const { return fmt_number(x); }
    std::string operator()(long long x) const { return std::to_string(x); }
    std::string operator()(bool x) const { return x ? "true" : "false"; }
    std::string operator()(const std::string& x) const { return "\"" + x + "\""; }
    std::string operator()(const std::vector<double>& x) const {
      std::string s = "[";
      for (std::size_t k = 0; k < x.size(); ++k) s += (k ? ", " : "") + fmt_number(x[k]);
      return s + "]";
    }
    std::string operator()(const std::vector<std::string>& x) const {
      std::string s = "[";
      for (std::size_t k = 0; k < x.size(); ++k) s += (k ? ", \"" : "\"") + x[k] + "\"";
      return s + "]";
    }
  } f;
  return std::visit(f, v);
}

std::string range_text(const ParamDef& d) {
  const std::string lo = fmt_number(d.lo), hi = fmt_number(d.hi);
  return lo + (d.lo_open ? " < " : " <= ") + d.key + (d.hi_open ? " < " : " <= ") + hi + (d.unit.empty() || d.unit == "-" ? "" : " " + d.unit);
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const std::string& c : candidates) {
    const std::size_t dd = edit_distance(word, c);
    if (dd < best_d) best_d = dd, best = c;
  }
  return best.empty() ? "" : "; did you mean '" + best + "'?";
}

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node* at, const std::string& what) const {
    std::string where = source_;
    if (at && at->source().begin) where += ":" + std::to_string(at->source().begin.line);
    throw StudyError(where + ": " + what);
  }

  // One value of param d from a TOML node, type- and range-checked.
  ParamValue value(const ParamDef& d, const toml::node& n, const std::string& name) const {
    switch (d.kind) {
      case Kind::number: {
        double v;
        if (auto f = n.as_floating_point()) v = f->get();
        else if (auto i = n.as_integer()) v = static_cast<double>(i->get());
        else fail(&n, name + " must be a number" + unit_hint(d));
        check_range(d, v, &n, name);
        return v;
      }
      case Kind::integer: {
        auto i = n.as_integer();
        if (!i) fail(&n, name + " must be a whole number");
        check_range(d, static_cast<double>(i->get()), &n, name);
        return static_cast<long long>(i->get());
      }
      case Kind::boolean: {
        auto b = n.as_boolean();
        if (!b) fail(&n, name + " must be true or false");
        return b->get();
      }
      case Kind::text: {
        auto s = n.as_string();
        if (!s) fail(&n, name + " must be a string" + choices_hint(d));
        const std::string v = s->get();
        if (!d.choices.empty() && std::find(d.choices.begin(), d.choices.end(), v) == d.choices.end())
          fail(&n, name + " = \"" + v + "\" is not allowed" + choices_hint(d) + did_you_mean(v, d.choices));
        return v;
      }
      case Kind::numbers: {
        auto a = n.as_array();
        if (!a) fail(&n, name + " must be a list of numbers");
        std::vector<double> out;
        for (const toml::node& e : *a) {
          double v;
          if (auto f = e.as_floating_point()) v = f->get();
          else if (auto i = e.as_integer()) v = static_cast<double>(i->get());
          else fail(&e, name + " must be a list of numbers");
          check_range(d, v, &e, name);
          out.push_back(v);
        }
        return out;
      }
      case Kind::texts: {
        auto a = n.as_array();
        if (!a) fail(&n, name + " must be a list of strings");
        std::vector<std::string> out;
        for (const toml::node& e : *a) {
          auto s = e.as_string();
          if (!s) fail(&e, name + " must be a list of strings");
          out.push_back(s->get());
        }
        return out;
      }
    }
    fail(&n, name + ": unknown kind");
  }

 private:
  static std::string unit_hint(const ParamDef& d) { return d.unit.empty() || d.unit == "-" ? "" : " (" + d.unit + ")"; }
  static std::string choices_hint(const ParamDef& d) {
    if (d.choices.empty()) return "";
    std::string s = " (allowed: ";
    for (std::size_t k = 0; k < d.choices.size(); ++k) s += (k ? ", " : "") + d.choices[k];
    return s + ")";
  }
  void check_range(const ParamDef& d, double v, const toml::node* at, const std::string& name) const {
    const bool ok = std::isfinite(v) && (d.lo_open ? v > d.lo : v >= d.lo) && (d.hi_open ? v < d.hi : v <= d.hi);
    if (!ok) fail(at, name + " = " + fmt_number(v) + " is out of range: allowed " + range_text(d));
  }
  std::string source_;
};

// Settings that cannot change what runs take one spelling, so that they do not split one
// job into several identities: braking without a braking slip, Coulomb settings without
// charge, built-in shapes replaced by templates, lug sizes of a smooth wheel, -0.
void normalise(WheelInputs& in) {
  static const WheelInputs defaults;
  if (in.test.slip >= 0) in.braking = false;
  if (in.charge_scale == 0) in.coulomb = false, in.field = defaults.field, in.subsolar_angle = 0, in.charge_skip_ratio = 0;
  if (!in.coulomb) in.debye_length = defaults.debye_length, in.coulomb_cutoff = 0;
  if (!in.bed.templates.empty()) in.bed.shapes.clear();
  if (in.bed.shape_model == "disk") in.bed.shapes.clear(), in.bed.templates.clear();
  if (in.bed.shape_model == "clump") in.bed.rolling_friction = 0;
  if (in.test.wheel.lugs == 0) {
    in.test.wheel.lug_height = defaults.test.wheel.lug_height;
    if (in.geometry == "exact") in.test.wheel.lug_thickness = defaults.test.wheel.lug_thickness;
  }
  for (const ParamDef& d : param_defs())
    if (d.kind == ParamDef::Kind::number)
      if (const ParamValue v = d.get(in); std::get<double>(v) == 0) d.set(in, 0.0);  // -0 -> 0
}

const std::vector<std::string> kSections{"study", "terrain", "wheel", "environment", "run", "sweep"};

}  // namespace

const std::vector<ParamDef>& param_defs() {
  static const std::vector<ParamDef> defs = make_defs();
  return defs;
}

const ParamDef* find_param(const std::string& key) {
  for (const ParamDef& d : param_defs())
    if (d.key == key) return &d;
  return nullptr;
}

std::string study_reference() {
  WheelInputs draft;
  apply_fidelity(draft);
  std::string s =
      "A study file is TOML with these sections. Every key is optional except [study] name; a key left out\n"
      "takes the default shown ('preset' keys take the fidelity preset's value, shown for draft).\n\n"
      "[study]\n  name                 text, required: letters, digits, '_', '-', '.'\n"
      "  description          text\n";
  std::string section = "study";
  for (const ParamDef& d : param_defs()) {
    if (d.section != section) s += "\n[" + d.section + "]\n", section = d.section;
    std::string kind;
    switch (d.kind) {
      case Kind::number: kind = range_text(d); break;
      case Kind::integer: kind = "integer, " + range_text(d); break;
      case Kind::boolean: kind = "true or false"; break;
      case Kind::text: kind = d.choices.empty() ? "text" : "one of " + show(d.choices).substr(1, show(d.choices).size() - 2); break;
      case Kind::numbers: kind = "list of numbers"; break;
      case Kind::texts: kind = "list of strings"; break;
    }
    char line[512];
    std::snprintf(line, sizeof line, "  %-20s %s; %s; default %s%s\n", d.key.c_str(), d.help.c_str(), kind.c_str(),
                  show(d.get(draft)).c_str(), d.preset ? " (preset)" : "");
    s += line;
  }
  s +=
      "\n[sweep]\n"
      "  <key> = [v1, v2, ...]  any single-valued key above: the jobs are the Cartesian product of the lists\n"
      "  zip = [[\"a\", \"b\"]]     lists that vary together (equal lengths) instead of crossing\n"
      "  replicates = N         N beds per setting: seeds seed, seed + 1, ..., seed + N - 1\n";
  return s;
}

std::string canonical_params(const WheelInputs& resolved) {
  std::vector<const ParamDef*> sorted;
  for (const ParamDef& d : param_defs()) sorted.push_back(&d);
  std::sort(sorted.begin(), sorted.end(), [](const ParamDef* a, const ParamDef* b) { return a->key < b->key; });
  std::string out = "{";
  bool first = true;
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    const ParamValue v = sorted[k]->get(resolved);
    if (sorted[k]->neutral && *sorted[k]->neutral == v) continue;
    Json j;
    j.value(std::string_view(sorted[k]->key));
    out += (first ? "" : ",") + j.str() + ":";
    first = false;
    if (const auto* s = std::get_if<std::string>(&v)) {
      Json q;
      q.value(std::string_view(*s));
      out += q.str();
    } else if (const auto* ss = std::get_if<std::vector<std::string>>(&v)) {
      Json q;
      q.begin_array();
      for (const std::string& e : *ss) q.value(std::string_view(e));
      q.end_array();
      out += q.str();
    } else if (const auto* xs = std::get_if<std::vector<double>>(&v)) {
      out += "[";
      for (std::size_t e = 0; e < xs->size(); ++e) out += (e ? "," : "") + fmt_number((*xs)[e]);
      out += "]";
    } else {
      out += show(v);
    }
  }
  return out + "}";
}

std::string job_identity(const std::string& canonical) {
  const std::string text = canonical + "\nphysics_version=" + std::to_string(dem::kPhysicsVersion);
  const XXH128_hash_t h = XXH3_128bits(text.data(), text.size());
  char hex[33];
  std::snprintf(hex, sizeof hex, "%016llx%016llx", static_cast<unsigned long long>(h.high64), static_cast<unsigned long long>(h.low64));
  return hex;
}

WheelInputs inputs_from_params(const std::string& canonical) {
  WheelInputs in;
  for (const ParamDef& d : param_defs())  // a key left out of the identity holds its neutral value
    if (d.neutral) d.set(in, *d.neutral);
  const auto members = read_flat_json(canonical);
  for (const auto& [key, v] : members)  // only other kinds of job name theirs
    if (key == "kind")
      throw std::invalid_argument("the job is a " + v.text + " test, not a wheel test (its study is a calibration's: regolith calibrate reads it)");
  std::set<std::string> seen;
  for (const auto& member : members) {
    const std::string& key = member.first;  // named, not bound: a lambda below captures them
    const FlatValue& v = member.second;
    const ParamDef* d = find_param(key);
    if (!d) throw std::invalid_argument("job parameters are damaged: unknown key '" + key + "'");
    seen.insert(key);
    const auto want = [&](FlatValue::Kind k, const char* what) {
      if (v.kind != k) throw std::invalid_argument("job parameters are damaged: " + key + " must be " + what);
    };
    switch (d->kind) {
      case Kind::number: d->set(in, flat_number(key, v)); break;
      case Kind::integer: d->set(in, flat_integer(key, v)); break;
      case Kind::boolean:
        if (v.kind != FlatValue::Kind::scalar || (v.text != "true" && v.text != "false"))
          throw std::invalid_argument("job parameters are damaged: " + key + " = '" + v.text + "' is not a boolean");
        d->set(in, v.text == "true");
        break;
      case Kind::text: want(FlatValue::Kind::string, "a string"); d->set(in, v.text); break;
      case Kind::numbers: {
        want(FlatValue::Kind::list, "a list of numbers");
        std::vector<double> xs;
        for (const std::string& item : v.items) xs.push_back(flat_number(key, FlatValue{FlatValue::Kind::scalar, item, {}, {}}));
        d->set(in, xs);
        break;
      }
      case Kind::texts:
        want(FlatValue::Kind::list, "a list of strings");
        for (bool q : v.quoted)
          if (!q) throw std::invalid_argument("job parameters are damaged: " + key + " must hold strings");
        d->set(in, v.items);
        break;
    }
  }
  for (const ParamDef& d : param_defs())
    if (!d.neutral && !seen.count(d.key)) throw std::invalid_argument("job parameters are damaged: the key " + d.key + " is missing");
  return in;
}

std::map<std::string, std::string> param_texts(const WheelInputs& in) {
  std::map<std::string, std::string> out;
  for (const ParamDef& d : param_defs()) out[d.key] = show(d.get(in));
  return out;
}

Study parse_study(const std::string& text, const std::string& source, std::size_t max_jobs) {
  if (text.size() > kMaxStudyBytes)
    throw StudyError(source + ": " + std::to_string(text.size()) + " bytes; a study file may hold at most " +
                     std::to_string(kMaxStudyBytes) + " bytes");
  Parser p(source);
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw StudyError(source + ":" + std::to_string(e.source().begin.line) + ": TOML syntax: " + std::string(e.description()));
  }
  Study st;
  st.text = text;
  for (const auto& [k, node] : root) {
    const std::string name(k.str());
    if (std::find(kSections.begin(), kSections.end(), name) == kSections.end()) {
      if (const ParamDef* d = find_param(name))
        p.fail(&node, "'" + name + "' belongs in the [" + d->section + "] section");
      p.fail(&node, "unknown section [" + name + "]" + did_you_mean(name, kSections) +
                        " (sections: study, terrain, wheel, environment, run, sweep)");
    }
    if (!node.is_table()) p.fail(&node, "'" + name + "' must be a section ([" + name + "])");
  }
  const toml::table* study = root["study"].as_table();
  if (!study) throw StudyError(source + ": the [study] section with a name is required");

  WheelInputs base;
  std::set<std::string> set_keys;
  for (const std::string& section : kSections) {
    if (section == "sweep") continue;
    const toml::table* t = root[section].as_table();
    if (!t) continue;
    std::vector<std::string> here;
    for (const ParamDef& d : param_defs())
      if (d.section == section) here.push_back(d.key);
    if (section == "study") here.insert(here.end(), {"name", "description"});
    for (const auto& [k, node] : *t) {
      const std::string key(k.str());
      const std::string full = section + "." + key;
      if (section == "study" && (key == "name" || key == "description")) {
        auto s = node.as_string();
        if (!s) p.fail(&node, full + " must be a string");
        (key == "name" ? st.name : st.description) = s->get();
        continue;
      }
      const ParamDef* d = find_param(key);
      if (!d || d->section != section) {
        if (d) p.fail(&node, "'" + key + "' belongs in the [" + d->section + "] section, not [" + section + "]");
        p.fail(&node, "unknown key '" + key + "' in [" + section + "]" + did_you_mean(key, here));
      }
      d->set(base, p.value(*d, node, full));
      set_keys.insert(key);
    }
  }
  if (st.name.empty()) p.fail(study, "study.name is required");
  for (char c : st.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      p.fail(root["study"]["name"].node(), "study.name = \"" + st.name + "\" may hold only letters, digits, '_', '-' and '.'");
  st.fidelity = base.fidelity;

  // [sweep]: axes of values; a zip group is one axis.
  struct Axis {
    std::vector<const ParamDef*> keys;
    std::vector<std::vector<ParamValue>> values;  // values[key][k]
    std::size_t size() const { return values.front().size(); }
  };
  std::vector<Axis> axes;
  std::map<std::string, std::vector<ParamValue>> swept;
  std::map<std::string, const toml::node*> swept_at;
  long long replicates = 1;
  const toml::array* zip = nullptr;
  if (const toml::table* sw = root["sweep"].as_table()) {
    std::vector<std::string> sweepable{"zip", "replicates"};
    for (const ParamDef& d : param_defs())
      if (d.sweepable()) sweepable.push_back(d.key);
    for (const auto& [k, node] : *sw) {
      const std::string key(k.str());
      if (key == "zip") {
        zip = node.as_array();
        if (!zip) p.fail(&node, "sweep.zip must be a list of lists of swept keys, e.g. zip = [[\"gravity\", \"charge_scale\"]]");
        continue;
      }
      if (key == "replicates") {
        auto i = node.as_integer();
        if (!i || i->get() < 1 || i->get() > 10000) p.fail(&node, "sweep.replicates must be a whole number within 1-10000");
        replicates = i->get();
        continue;
      }
      const ParamDef* d = find_param(key);
      if (!d) p.fail(&node, "unknown key '" + key + "' in [sweep]" + did_you_mean(key, sweepable));
      if (!d->sweepable()) p.fail(&node, "sweep." + key + ": a list-valued key cannot be swept");
      if (set_keys.count(key)) p.fail(&node, key + " is set in [" + d->section + "] and swept in [sweep]: keep one");
      const toml::array* a = node.as_array();
      if (!a || a->empty()) p.fail(&node, "sweep." + key + " must be a non-empty list of values");
      std::vector<ParamValue> vals;
      for (const toml::node& e : *a) vals.push_back(p.value(*d, e, "sweep." + key));
      swept[key] = std::move(vals);
      swept_at[key] = &node;
    }
  }
  if (replicates > 1 && swept.count("seed")) p.fail(swept_at["seed"], "sweep.seed and sweep.replicates both set the seed: keep one");
  std::set<std::string> zipped;
  if (zip) {
    for (const toml::node& g : *zip) {
      const toml::array* group = g.as_array();
      if (!group || group->size() < 2) p.fail(&g, "each sweep.zip group must list two or more swept keys");
      Axis axis;
      for (const toml::node& e : *group) {
        auto s = e.as_string();
        if (!s) p.fail(&e, "sweep.zip groups hold key names (strings)");
        const std::string key = s->get();
        if (!swept.count(key)) p.fail(&e, "sweep.zip names '" + key + "', which is not swept in [sweep]");
        if (!zipped.insert(key).second) p.fail(&e, "sweep.zip names '" + key + "' twice");
        axis.keys.push_back(find_param(key));
        axis.values.push_back(swept[key]);
      }
      for (std::size_t k = 1; k < axis.values.size(); ++k)
        if (axis.values[k].size() != axis.values[0].size())
          p.fail(&g, "sweep.zip: '" + axis.keys[k]->key + "' has " + std::to_string(axis.values[k].size()) + " values but '" +
                         axis.keys[0]->key + "' has " + std::to_string(axis.values[0].size()));
      axes.push_back(std::move(axis));
    }
  }
  for (const auto& [key, vals] : swept)
    if (!zipped.count(key)) axes.push_back(Axis{{find_param(key)}, {vals}});
  // A value (or, in a zip group, a combination) listed twice would queue one job twice.
  for (const Axis& a : axes) {
    std::set<std::string> seen;
    for (std::size_t k = 0; k < a.size(); ++k) {
      std::string combo;
      for (std::size_t q = 0; q < a.keys.size(); ++q) combo += (q ? " " : "") + a.keys[q]->key + "=" + show(a.values[q][k]);
      if (!seen.insert(combo).second) p.fail(swept_at[a.keys[0]->key], "sweep lists " + combo + " twice");
    }
  }
  if (replicates > 1) {
    Axis seeds{{find_param("seed")}, {{}}};
    for (long long r = 0; r < replicates; ++r) seeds.values[0].push_back(static_cast<long long>(base.bed.seed) + r);
    axes.push_back(std::move(seeds));
  }

  for (const Axis& a : axes)
    for (const ParamDef* d : a.keys) st.swept.push_back(d->key);
  // Counted in floating point: the product of a hostile file's axes overflows any integer.
  double count = 1;
  for (const Axis& a : axes) count *= static_cast<double>(a.size());
  if (count > static_cast<double>(max_jobs)) {
    char n[32];
    std::snprintf(n, sizeof n, count < 1e18 ? "%.0f" : "%.3g", count);
    throw StudyError(source + ": the sweep expands to " + n + " jobs, more than the limit of " + std::to_string(max_jobs) +
                     " (study add --max-jobs N raises it)");
  }
  const auto total = static_cast<std::size_t>(count);
  std::set<std::string> identities;
  for (std::size_t n = 0; n < total; ++n) {
    WheelInputs in = base;
    std::string label;
    std::size_t rest = n;
    // The last axis varies fastest.
    std::vector<std::size_t> index(axes.size());
    for (std::size_t a = axes.size(); a-- > 0;) index[a] = rest % axes[a].size(), rest /= axes[a].size();
    for (std::size_t a = 0; a < axes.size(); ++a)
      for (std::size_t k = 0; k < axes[a].keys.size(); ++k) {
        const ParamValue& v = axes[a].values[k][index[a]];
        axes[a].keys[k]->set(in, v);
        label += (label.empty() ? "" : " ") + axes[a].keys[k]->key + "=" + show(v);
      }
    try {
      // A given bed is named by its absolute path: the runners read it there.
      if (!in.bed.bed_csv.empty() && std::filesystem::path(in.bed.bed_csv).is_relative())
        in.bed.bed_csv = std::filesystem::absolute(std::filesystem::path(source).parent_path() / in.bed.bed_csv).lexically_normal().string();
      apply_fidelity(in);
      const WheelSetup setup = resolve(in);
      normalise(in);
      StudyJob job;
      job.params = canonical_params(in);
      job.identity = job_identity(job.params + "\n" + dem::scenes::bed_canonical(setup.bed));
      job.label = label;
      // Elements ~ bed area / grain area, steps ~ (sinkage time + drive time) / dt.
      const double s = in.size_scale, cells = setup.bed.length * setup.bed.depth / (s * s * 1e-6);
      const double drive_time = in.travel / (in.rpm * 2 * M_PI / 60 * in.speed_scale * 0.5 * in.test.wheel.diameter);
      job.cost = cells * (0.3 + drive_time) * std::sqrt(in.stiffness_scale / in.density_scale) / (s * in.bed.dt_safety);
      if (identities.insert(job.identity).second) st.jobs.push_back(std::move(job));
    } catch (const std::invalid_argument& e) {
      throw StudyError(source + ": job " + std::to_string(n + 1) + (label.empty() ? "" : " (" + label + ")") +
                       " cannot run: " + e.what());
    }
  }
  return st;
}

Study load_study(const std::string& path, std::size_t max_jobs) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw StudyError(path + ": is a directory, not a study file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw StudyError(path + ": cannot read the study file");
  // At most one byte past the limit, whatever the file is (a pipe, /dev/zero).
  std::string text(kMaxStudyBytes + 1, '\0');
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(f.gcount()));
  if (text.size() > kMaxStudyBytes)
    throw StudyError(path + ": more than " + std::to_string(kMaxStudyBytes) + " bytes; a study file may hold at most " +
                     std::to_string(kMaxStudyBytes) + " bytes (a study of 100000 jobs takes a few kilobytes)");
  return parse_study(text, path, max_jobs);
}

}  // namespace runner
