// Calibration against a soil's strength (see calibrate.hpp).
#include "runner/calibrate.hpp"

#include <Eigen/Dense>
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "db/store.hpp"
#include "dem/scenes/grains.hpp"
#include "dem/text.hpp"
#include "fitting/mohr_coulomb.hpp"
#include "runner/biaxial_job.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/fidelity.hpp"
#include "runner/text.hpp"

namespace runner {
namespace {

using dem::num;

// A TOML section read key by key: every key must be known, every value in range.
class Section {
 public:
  Section(const toml::table* t, std::string name, std::string source, std::vector<std::string> keys)
      : t_(t), name_(std::move(name)), source_(std::move(source)) {
    if (!t_) return;
    for (const auto& [k, node] : *t_) {
      const std::string key(k.str());
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        std::string all;
        for (const std::string& x : keys) all += (all.empty() ? "" : ", ") + x;
        fail(&node, "unknown key '" + key + "' in [" + name_ + "] (keys: " + all + ")");
      }
    }
  }
  [[noreturn]] void fail(const toml::node* at, const std::string& what) const {
    std::string where = source_;
    if (at && at->source().begin) where += ":" + std::to_string(at->source().begin.line);
    throw std::invalid_argument(where + ": " + what);
  }
  const toml::node* node(const std::string& key) const { return t_ ? t_->get(key) : nullptr; }
  double number(const std::string& key, double fallback, double lo, double hi, const std::string& unit) const {
    const toml::node* n = node(key);
    if (!n) return fallback;
    double v;
    if (auto f = n->as_floating_point()) v = f->get();
    else if (auto i = n->as_integer()) v = static_cast<double>(i->get());
    else fail(n, name_ + "." + key + " must be a number" + (unit.empty() ? "" : " (" + unit + ")"));
    if (!(v >= lo && v <= hi)) fail(n, name_ + "." + key + " = " + num(v) + " must be within [" + num(lo) + ", " + num(hi) + "]" + (unit.empty() ? "" : " " + unit));
    return v;
  }
  std::vector<double> numbers(const std::string& key, std::vector<double> fallback, double lo, double hi, const std::string& unit) const {
    const toml::node* n = node(key);
    if (!n) return fallback;
    const toml::array* a = n->as_array();
    if (!a || a->empty()) fail(n, name_ + "." + key + " must be a non-empty list of numbers" + (unit.empty() ? "" : " (" + unit + ")"));
    std::vector<double> out;
    for (const toml::node& e : *a) {
      double v;
      if (auto f = e.as_floating_point()) v = f->get();
      else if (auto i = e.as_integer()) v = static_cast<double>(i->get());
      else fail(&e, name_ + "." + key + " must hold numbers");
      if (!(v >= lo && v <= hi)) fail(&e, name_ + "." + key + ": " + num(v) + " must be within [" + num(lo) + ", " + num(hi) + "]" + (unit.empty() ? "" : " " + unit));
      if (std::find(out.begin(), out.end(), v) != out.end()) fail(&e, name_ + "." + key + ": " + num(v) + " is listed twice");
      out.push_back(v);
    }
    return out;
  }
  std::string text(const std::string& key, std::string fallback, const std::vector<std::string>& choices = {}) const {
    const toml::node* n = node(key);
    if (!n) return fallback;
    auto s = n->as_string();
    if (!s) fail(n, name_ + "." + key + " must be a string");
    std::string v = s->get();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), v) == choices.end()) {
      std::string all;
      for (const std::string& x : choices) all += (all.empty() ? "" : ", ") + x;
      fail(n, name_ + "." + key + " = '" + v + "' must be one of " + all);
    }
    return v;
  }

 private:
  const toml::table* t_;
  std::string name_, source_;
};

// The least-squares surface: terms in the factors the design varies, and an offset for each
// shape set after the first (a categorical factor: its indicator).
struct Surface {
  std::vector<std::string> names;
  bool mu2 = false, roll = false, ratio = false;
  int shape_sets = 1;
  std::vector<double> row(double mu, double mu_r, double kn_ks, int shape_set) const {
    std::vector<double> r{1.0, mu};
    if (mu2) r.push_back(mu * mu);
    if (roll) r.push_back(mu_r);
    if (ratio) r.push_back(std::log(kn_ks));
    for (int k = 1; k < shape_sets; ++k) r.push_back(shape_set == k ? 1.0 : 0.0);
    return r;
  }
  std::vector<double> row(const CalibrationPoint& p) const { return row(p.friction, p.rolling_friction, p.kn_ks, p.shape_set); }
  std::vector<double> fit(const std::vector<CalibrationPoint>& d, double CalibrationPoint::*y) const {
    const std::size_t k = row(0, 0, 1, 0).size();
    Eigen::MatrixXd a(static_cast<Eigen::Index>(d.size()), static_cast<Eigen::Index>(k));
    Eigen::VectorXd b(static_cast<Eigen::Index>(d.size()));
    for (std::size_t i = 0; i < d.size(); ++i) {
      const std::vector<double> r = row(d[i]);
      for (std::size_t j = 0; j < k; ++j) a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = r[j];
      b(static_cast<Eigen::Index>(i)) = d[i].*y;
    }
    const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
    return {c.data(), c.data() + c.size()};
  }
  static double eval(const std::vector<double>& c, const std::vector<double>& r) {
    double v = 0;
    for (std::size_t j = 0; j < c.size(); ++j) v += c[j] * r[j];
    return v;
  }
};

// A design point as progress and failures name it.
std::string point_label(const CalibrationPoint& p, bool with_shapes) {
  return (with_shapes ? "shapes " + p.shapes + ", " : std::string()) + "mu " + num(p.friction) + ", kn " + num(p.kn) +
         ", kn/ks " + num(p.kn_ks) + (p.rolling_friction > 0 ? ", mu_r " + num(p.rolling_friction) : "");
}

// A test of a design point: the queued job and what names its row in biaxial_tests.
struct Test {
  BiaxialJob job;
  BiaxialSetup setup;
  std::string identity, label;
  double sigma3 = 0;
};

// The design's tests as jobs of the calibration's study: queued (a job the store has already
// is reused), done by this process's job slots and by any `regolith run --study` sharing the
// store, then read back by key.
class Runner {
 public:
  Runner(const CalibrationSpec& spec, db::Store& store, std::string db_path, int threads,
         const std::function<void(const std::string&)>& progress)
      : spec_(spec), store_(store), db_path_(std::move(db_path)), threads_(threads), progress_(progress) {}

  std::vector<Test> tests_of(const CalibrationPoint& p) const {
    std::vector<Test> out;
    for (unsigned long long seed : spec_.seeds)
      for (double s3 : spec_.sigma3) {
        Test t;
        t.job.test = spec_.test;
        t.job.test.sigma3 = s3;
        t.job.bed = spec_.bed;
        t.job.bed.friction = p.friction;
        t.job.bed.kn = p.kn;
        t.job.bed.ks = p.kn / p.kn_ks;
        t.job.bed.rolling_friction = p.rolling_friction;
        if (t.job.bed.shape_model == "clump") t.job.bed.shapes = spec_.shape_sets[static_cast<std::size_t>(p.shape_set)];
        t.job.bed.seed = seed;
        t.job.sample_gravity = kSampleGravity;
        t.setup = resolve(t.job);
        t.identity = job_identity(t.job);
        t.label = point_label(p, spec_.shape_sets.size() > 1) + ", seed " + std::to_string(seed) + ", sigma3 " + num(s3) + " Pa";
        t.sigma3 = s3;
        out.push_back(std::move(t));
      }
    return out;
  }

  // Queues the tests (the ones the store holds already are only noted) and returns how many
  // it holds.
  int queue(const std::vector<Test>& tests) {
    std::vector<db::NewJob> jobs;
    int held = 0;
    for (const Test& t : tests) {
      const auto row = store_.biaxial_test(t.setup.key);
      if (row && row->spec == t.setup.spec) had_.insert(t.setup.key), ++held;
      jobs.push_back({t.identity, canonical_params(t.job), t.label, 1.0});
    }
    store_.add_study(study_name(spec_), spec_.description, spec_.fidelity, spec_.text, jobs);
    return held;
  }

  // Runs the study's pending tests here until none is pending or running anywhere; waits for
  // tests that other runners hold. Throws CalibrationStopped on a signal or an unwritable store.
  void drain() {
    RunOptions o;
    o.db = db_path_;
    o.study = study_name(spec_);
    o.threads = threads_;
    // A test that fails fails again (the same bits): its point is left out, saying why and how
    // to queue it again, without a second try that would cost as much as the first.
    o.max_attempts = 1;
    const int exit_code = g_exit_code;
    const auto stopped = [&](const char* why) {
      return CalibrationStopped(std::string("calibrate: stopped (") + why + "); the finished tests are kept in " + db_path_ +
                                ": run the same command again to go on");
    };
    auto last_said = std::chrono::steady_clock::now() - std::chrono::hours(1);
    while (true) {
      int pending = 0, running = 0;
      for (const db::StatusCount& c : store_.counts(o.study)) {
        if (c.status == "pending") pending += c.jobs;
        if (c.status == "running") running += c.jobs;
      }
      if (pending > 0) {
        const RunSummary s = run_jobs(o);
        g_exit_code = exit_code;  // a failed test leaves its point out; it does not fail the calibration
        if (s.signalled) throw stopped("signal");
        if (s.halted) throw stopped("the store cannot be written");
        continue;
      }
      if (running == 0) return;
      // Other runners hold the rest. A claim requeues the tests of a runner that died (or
      // stopped heartbeating); one taken here goes straight back, and the loop runs it.
      if (auto c = store_.claim(db::this_worker(), o.study, o.stale_s, o.max_attempts)) store_.release(c->id, c->token);
      const auto now = std::chrono::steady_clock::now();
      if (progress_ && now - last_said > std::chrono::minutes(1)) {
        progress_("waiting for " + std::to_string(running) + " test(s) that other runners hold");
        last_said = now;
      }
      for (int k = 0; k < 50 && !stop_requested(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (stop_requested()) throw stopped("signal");
    }
  }

  // The point's envelope and E50 from its tests' rows. Throws std::runtime_error naming the
  // test that has none (its job failed or was cancelled) and why.
  CalibrationPoint measure(CalibrationPoint p, const std::vector<Test>& tests) {
    std::vector<fitting::FailurePoint> peaks;
    double e50 = 0;
    int e50_n = 0;
    for (const Test& t : tests) {
      const auto row = store_.biaxial_test(t.setup.key);
      if (!row || row->spec != t.setup.spec)
        throw std::runtime_error("seed " + std::to_string(t.job.bed.seed) + ", sigma3 " + num(t.sigma3) + " Pa: " + job_trouble(t.identity));
      std::map<std::string, double> v(row->numbers.begin(), row->numbers.end());
      ++p.tests;
      if (had_.count(t.setup.key)) ++p.reused;
      else p.seconds += std::isfinite(v["seconds"]) ? v["seconds"] : 0;
      peaks.push_back({t.sigma3, t.sigma3 + v["peak_deviator_Pa"], "sigma3 = " + num(t.sigma3) + " Pa, seed " + std::to_string(t.job.bed.seed)});
      if (t.sigma3 == reference() && std::isfinite(v["e50_Pa"])) e50 += v["e50_Pa"], ++e50_n;
    }
    const fitting::MohrCoulombFit mc = fitting::fit_mohr_coulomb(peaks);
    p.cohesion = mc.cohesion;
    p.cohesion_se = mc.cohesion_se;
    p.friction_angle = mc.friction_angle;
    p.friction_angle_se = mc.friction_angle_se;
    p.e50 = e50_n > 0 ? e50 / e50_n : std::numeric_limits<double>::quiet_NaN();
    p.pi_e = p.e50 / p.kn;
    p.pi_c = p.cohesion / reference();
    return p;
  }

  double reference() const {
    if (spec_.reference_sigma3 > 0) return spec_.reference_sigma3;
    std::vector<double> s = spec_.sigma3;
    std::sort(s.begin(), s.end());
    return s[s.size() / 2];
  }

 private:
  // Why a test's job left no row.
  std::string job_trouble(const std::string& identity) {
    for (const char* status : {"failed", "cancelled"})
      for (const db::JobInfo& j : store_.jobs(study_name(spec_), status))
        if (j.identity == identity)
          return std::string(status) + (j.error.empty() ? "" : ": " + j.error) + " (regolith job retry " + std::to_string(j.id) +
                 " --db " + db_path_ + " queues it again)";
    return "no result in the store";
  }

  static constexpr double kSampleGravity = 9.81;  // the sample settles in its mould on Earth, as regolith biaxial's default
  const CalibrationSpec& spec_;
  db::Store& store_;
  std::string db_path_;
  int threads_;
  std::function<void(const std::string&)> progress_;
  std::set<std::string> had_;  // tests the store held before this calibration queued them
};

}  // namespace

std::string shape_set_name(const std::vector<std::string>& set) {
  std::string out;
  for (const std::string& n : set) out += (out.empty() ? "" : "+") + n;
  return out;
}

CalibrationSpec parse_calibration(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw std::invalid_argument(source + ":" + std::to_string(e.source().begin.line) + ": TOML syntax: " + std::string(e.description()));
  }
  const std::vector<std::string> sections{"calibration", "targets", "search", "grain"};
  for (const auto& [k, node] : root) {
    const std::string name(k.str());
    if (std::find(sections.begin(), sections.end(), name) == sections.end() || !node.is_table())
      throw std::invalid_argument(source + ": unknown section [" + name + "] (sections: calibration, targets, search, grain)");
  }
  CalibrationSpec s;
  s.source = source;
  const Section cal(root["calibration"].as_table(), "calibration", source,
                    {"name", "description", "fidelity", "sigma3", "reference_sigma3", "seeds", "width", "height", "inertial_number",
                     "max_strain", "platen_kn", "shape_model"});
  if (!root["calibration"].as_table()) throw std::invalid_argument(source + ": the [calibration] section with a name is required");
  s.text = text;
  s.name = cal.text("name", "");
  if (s.name.empty()) cal.fail(root["calibration"].as_table(), "calibration.name is required");
  for (char ch : s.name)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.'))
      cal.fail(cal.node("name"), "calibration.name = \"" + s.name + "\" may hold only letters, digits, '_', '-' and '.' (it names the store's study calibration.NAME)");
  s.description = cal.text("description", "");
  s.fidelity = cal.text("fidelity", "draft", {"draft", "standard", "paper"});
  s.sigma3 = cal.numbers("sigma3", s.sigma3, 1, 1e8, "Pa");
  if (s.sigma3.size() < 2) cal.fail(cal.node("sigma3"), "calibration.sigma3 needs two or more confining pressures for the envelope");
  s.reference_sigma3 = cal.number("reference_sigma3", 0, 0, 1e8, "Pa");
  if (s.reference_sigma3 > 0 && std::find(s.sigma3.begin(), s.sigma3.end(), s.reference_sigma3) == s.sigma3.end())
    cal.fail(cal.node("reference_sigma3"), "calibration.reference_sigma3 = " + num(s.reference_sigma3) + " must be one of sigma3");
  s.seeds.clear();
  for (double v : cal.numbers("seeds", {1}, 1, 1e15, "")) {
    if (v != std::floor(v)) cal.fail(cal.node("seeds"), "calibration.seeds: " + num(v) + " must be a whole number");
    s.seeds.push_back(static_cast<unsigned long long>(v));
  }
  s.test.width = cal.number("width", s.test.width, 1e-3, 1, "m");
  s.test.height = cal.number("height", s.test.height, 1e-3, 2, "m");
  s.test.inertial_number = cal.number("inertial_number", s.test.inertial_number, 1e-6, 0.1, "");
  s.test.max_strain = cal.number("max_strain", s.test.max_strain, 0.01, 0.4, "");
  s.test.platen_kn = cal.number("platen_kn", s.test.platen_kn, 1, 1e13, "N/m per m");
  s.bed.shape_model = cal.text("shape_model", "clump", {"clump", "disk"});
  s.bed.size_scale = fidelity(s.fidelity).size_scale;
  const Section grain(root["grain"].as_table(), "grain", source, {"density", "damping", "size_scale"});
  s.bed.density = grain.number("density", s.bed.density, 1, 1e5, "kg/m^3");
  s.bed.damping = grain.number("damping", s.bed.damping, 0, 0.999, "");
  s.bed.size_scale = grain.number("size_scale", s.bed.size_scale, 0.01, 100, "");
  s.bed.wall_friction = 0;  // the mould: frictionless sides
  const Section tg(root["targets"].as_table(), "targets", source, {"cohesion", "friction_angle", "e50"});
  if (!tg.node("friction_angle")) throw std::invalid_argument(source + ": targets.friction_angle is required (degrees)");
  s.cohesion = tg.number("cohesion", 0, -1e9, 1e9, "Pa");
  s.friction_angle = tg.number("friction_angle", 0, 0.1, 80, "degrees");
  s.e50 = tg.number("e50", 0, 0, 1e12, "Pa");
  const Section se(root["search"].as_table(), "search", source, {"friction", "kn", "kn_ks", "rolling_friction", "shapes"});
  s.friction = se.numbers("friction", s.friction, 0, 10, "");
  if (s.friction.size() < 2) se.fail(se.node("friction"), "search.friction needs two or more values to find the friction that fits");
  s.kn = se.numbers("kn", s.kn, 1, 1e13, "N/m per m");
  s.kn_ks = se.numbers("kn_ks", s.kn_ks, 0.01, 100, "");
  s.rolling_friction = se.numbers("rolling_friction", s.rolling_friction, 0, 10, "");
  if (s.bed.shape_model == "clump" && (s.rolling_friction.size() > 1 || s.rolling_friction[0] > 0))
    se.fail(se.node("rolling_friction"), "search.rolling_friction is for shape_model = \"disk\" (clumps resist rolling by their shape)");
  if (const toml::node* n = se.node("shapes")) {
    if (s.bed.shape_model != "clump")
      se.fail(n, "search.shapes is for shape_model = \"clump\" (disks have no shape to choose)");
    const toml::array* sets = n->as_array();
    const std::string form = "search.shapes must be a list of shape sets, each a list of built-in template names, e.g. [[\"lobe1\", \"lobe2\"], [\"lobe3\", \"lobe4\"]]";
    if (!sets || sets->empty()) se.fail(n, form);
    s.shape_sets.clear();
    for (const toml::node& set : *sets) {
      const toml::array* names = set.as_array();
      if (!names || names->empty()) se.fail(&set, form);
      std::vector<std::string> v;
      for (const toml::node& name : *names) {
        const auto t = name.as_string();
        if (!t) se.fail(&name, form);
        try {
          dem::scenes::builtin_shape(t->get());
        } catch (const std::invalid_argument& e) {
          se.fail(&name, "search.shapes: " + std::string(e.what()));
        }
        if (t->get() == "disk") se.fail(&name, "search.shapes: 'disk' is not a clump (shape_model = \"disk\" runs disks)");
        if (std::find(v.begin(), v.end(), t->get()) != v.end()) se.fail(&name, "search.shapes: '" + t->get() + "' is listed twice in one set");
        v.push_back(t->get());
      }
      for (const auto& other : s.shape_sets)
        if (std::is_permutation(other.begin(), other.end(), v.begin(), v.end()))
          se.fail(&set, "search.shapes: the set " + shape_set_name(v) + " is listed twice");
      s.shape_sets.push_back(std::move(v));
    }
  }
  std::sort(s.friction.begin(), s.friction.end());
  dem::scenes::validate(s.test);
  return s;
}

CalibrationSpec load_calibration(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::invalid_argument(path + ": cannot read the calibration file");
  std::ostringstream o;
  o << f.rdbuf();
  return parse_calibration(o.str(), path);
}

std::string study_name(const CalibrationSpec& spec) { return "calibration." + spec.name; }

CalibrationResult calibrate(const CalibrationSpec& spec, const std::string& db_path, int threads,
                            const std::function<void(const std::string&)>& progress, bool queue_only) {
  db::Store store = db::Store::open(db_path, true);
  if (const auto other = store.study(study_name(spec)); other && other->jobs > 0) {
    const auto results = store.study_results(study_name(spec));
    if (!results.empty() && !is_biaxial_params(results.front().params))
      throw std::invalid_argument("the store " + db_path + " holds a wheel study named " + study_name(spec) +
                                  ": rename the calibration ([calibration] name)");
  }
  Runner runner(spec, store, db_path, threads, progress);
  CalibrationResult out;
  out.study = study_name(spec);
  const bool clumps = spec.bed.shape_model == "clump";
  const int sets = clumps ? static_cast<int>(spec.shape_sets.size()) : 1;
  const auto set_name = [&](int k) { return clumps ? shape_set_name(spec.shape_sets[static_cast<std::size_t>(k)]) : std::string("disk"); };
  std::vector<CalibrationPoint> points;
  for (int set = 0; set < sets; ++set)
    for (double mu : spec.friction)
      for (double kn : spec.kn)
        for (double ratio : spec.kn_ks)
          for (double mu_r : spec.rolling_friction) {
            CalibrationPoint p;
            p.friction = mu, p.kn = kn, p.kn_ks = ratio, p.rolling_friction = mu_r;
            p.shape_set = set, p.shapes = set_name(set);
            points.push_back(p);
          }
  std::vector<std::vector<Test>> tests;
  std::vector<Test> all;
  for (const CalibrationPoint& p : points) {
    tests.push_back(runner.tests_of(p));
    all.insert(all.end(), tests.back().begin(), tests.back().end());
  }
  const int held = runner.queue(all);
  if (queue_only) {
    out.queued = static_cast<int>(all.size()) - held;
    out.tests_reused = held;
    return out;
  }
  runner.drain();
  for (std::size_t k = 0; k < points.size(); ++k) {
    // A point whose test did not run is left out, said, and the surface made of the rest;
    // its finished tests stay in the store.
    try {
      out.design.push_back(runner.measure(points[k], tests[k]));
    } catch (const std::runtime_error& e) {
      out.failed.push_back(point_label(points[k], sets > 1) + ": " + e.what());
      if (progress) progress("left out: " + out.failed.back());
      continue;
    }
    out.tests_run += out.design.back().tests - out.design.back().reused;
    out.tests_reused += out.design.back().reused;
  }
  std::set<double> frictions;
  std::vector<std::set<double>> frictions_of(static_cast<std::size_t>(sets));
  for (const CalibrationPoint& p : out.design) frictions.insert(p.friction), frictions_of[static_cast<std::size_t>(p.shape_set)].insert(p.friction);
  for (int set = 0; set < sets; ++set)
    if (frictions_of[static_cast<std::size_t>(set)].size() < 2)
      throw std::runtime_error("calibrate: fewer than two frictions of the design ran" +
                               (sets > 1 ? " for the shapes " + set_name(set) : std::string()) + " (" +
                               std::to_string(out.failed.size()) + " points left out; the first: " +
                               (out.failed.empty() ? "" : out.failed.front()) + ")");
  Surface sf;
  sf.mu2 = frictions.size() >= 3;
  sf.roll = spec.rolling_friction.size() >= 2;
  sf.ratio = spec.kn_ks.size() >= 2;
  sf.shape_sets = sets;
  out.terms = {"1", "mu"};
  if (sf.mu2) out.terms.push_back("mu^2");
  if (sf.roll) out.terms.push_back("mu_r");
  if (sf.ratio) out.terms.push_back("ln(kn/ks)");
  for (int set = 1; set < sets; ++set) out.terms.push_back("shapes=" + set_name(set));
  out.phi_coef = sf.fit(out.design, &CalibrationPoint::friction_angle);
  out.pi_c_coef = sf.fit(out.design, &CalibrationPoint::pi_c);
  const bool stiff = spec.e50 > 0;
  if (stiff) {
    for (const CalibrationPoint& p : out.design)
      if (!std::isfinite(p.pi_e))
        throw std::runtime_error("calibrate: the test at friction " + num(p.friction) + " has no E50 (its curve starts above half its peak): shear more slowly or drop the e50 target");
    out.pi_e_coef = sf.fit(out.design, &CalibrationPoint::pi_e);
  }
  double ss = 0;
  for (const CalibrationPoint& p : out.design) {
    const double e = Surface::eval(out.phi_coef, sf.row(p)) - p.friction_angle;
    ss += e * e;
  }
  out.phi_rmse = std::sqrt(ss / static_cast<double>(out.design.size()));

  // phi(mu) at the other factors' first values, solved for the target inside the design's
  // range: the first shape set (in the file's order) whose surface reaches it.
  const double mu_r = spec.rolling_friction.front(), ratio = spec.kn_ks.front();
  const double lo = *frictions.begin(), hi = *frictions.rbegin();
  int set = -1;
  std::string ranges;
  for (int k = 0; k < sets && set < 0; ++k) {
    const double flo = Surface::eval(out.phi_coef, sf.row(lo, mu_r, ratio, k)) - spec.friction_angle;
    const double fhi = Surface::eval(out.phi_coef, sf.row(hi, mu_r, ratio, k)) - spec.friction_angle;
    if ((flo > 0 && fhi > 0) || (flo < 0 && fhi < 0)) {
      ranges += (ranges.empty() ? "" : "; ") + (sets > 1 ? "shapes " + set_name(k) + ": " : std::string()) +
                num(flo + spec.friction_angle) + " to " + num(fhi + spec.friction_angle) + " deg";
      continue;
    }
    set = k;
  }
  if (set < 0) {
    double best_mu = lo, best_phi = -1e300;
    std::string best_set;
    for (const CalibrationPoint& p : out.design)
      if (p.friction_angle > best_phi) best_phi = p.friction_angle, best_mu = p.friction, best_set = p.shapes;
    out.unreachable = "friction_angle " + num(spec.friction_angle) + " deg lies outside what the design reaches (" + ranges +
                      " on the surface for friction " + num(lo) + " to " + num(hi) + "; the most measured: " + num(best_phi) +
                      " deg at friction " + num(best_mu) + (sets > 1 ? " with shapes " + best_set : std::string()) +
                      "): widen search.friction, or change what friction does not set (search.shapes: more angular clumps, or disks with rolling resistance)";
    return out;
  }
  const auto phi_at = [&](double mu) { return Surface::eval(out.phi_coef, sf.row(mu, mu_r, ratio, set)); };
  const double flo = phi_at(lo) - spec.friction_angle, fhi = phi_at(hi) - spec.friction_angle;
  // Bisection on the sign change (a target on a design end is found there).
  double a = lo, b = hi;
  const bool rising = fhi >= flo;
  for (int it = 0; it < 100 && flo != 0 && fhi != 0; ++it) {
    const double m = 0.5 * (a + b), fm = phi_at(m) - spec.friction_angle;
    if ((fm < 0) == rising) a = m;
    else b = m;
  }
  const double mu_star = flo == 0 ? lo : fhi == 0 ? hi : 0.5 * (a + b);
  CalibrationPoint prop;
  prop.friction = mu_star;
  prop.kn_ks = ratio;
  prop.rolling_friction = mu_r;
  prop.shape_set = set, prop.shapes = set_name(set);
  const std::vector<double> row = sf.row(prop);
  prop.kn = spec.kn.front();
  if (stiff) {
    const double pi_e = Surface::eval(out.pi_e_coef, row);
    if (!(pi_e > 0)) throw std::runtime_error("calibrate: the surface gives E50 / kn = " + num(pi_e) + " at the proposed friction: widen the design");
    prop.kn = spec.e50 / pi_e;
  }
  out.proposed = prop;
  out.predicted_friction_angle = phi_at(prop.friction);
  out.predicted_cohesion = Surface::eval(out.pi_c_coef, row) * runner.reference();
  out.predicted_e50 = stiff ? Surface::eval(out.pi_e_coef, row) * prop.kn : std::numeric_limits<double>::quiet_NaN();
  const std::vector<Test> verify = runner.tests_of(prop);
  runner.queue(verify);
  runner.drain();
  out.achieved = runner.measure(prop, verify);
  out.tests_run += out.achieved.tests - out.achieved.reused;
  out.tests_reused += out.achieved.reused;
  return out;
}

}  // namespace runner
