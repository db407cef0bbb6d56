// The wheel scene at the edges of its parameter space, one knob at a time around the small
// scene of studies/tiny.toml, through the store as a user runs it: every cell is either a valid
// result (every stored figure finite, the drive's energy books closed, no guard tripped) or a
// clear refusal or stop naming its cause. Never a NaN or an infinity in the database.
//
// With REGOLITH_STABILITY_TABLE=FILE each cell appends a Markdown row (the README's table).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "reports/csv.hpp"
#include "tests/runner/process.hpp"

namespace {

using test_process::run;
using test_process::TempDir;
namespace fs = std::filesystem;

// The drive's energy books close to this fraction of its work in every valid cell (the
// largest measured, frictionless grains, is about 5 %).
constexpr double kEnergyTolerance = 0.10;

enum class Expect { valid, refused, stopped };

struct Cell {
  using Keys = std::vector<std::pair<std::string, std::string>>;
  Cell(std::string n, Keys s, Expect e = Expect::valid, std::string c = "")
      : name(std::move(n)), set(std::move(s)), expect(e), cause(std::move(c)) {}
  std::string name;  // "slip = 0.99"
  Keys set;          // section, "key = value"
  Expect expect;
  std::string cause;  // a refusal's or a stop's message holds this
};

// The small scene of tiny.toml with the cell's keys set.
std::string study_text(const std::string& name, const Cell& c) {
  std::map<std::string, std::map<std::string, std::string>> s{
      {"study", {{"name", "\"" + name + "\""}, {"fidelity", "\"draft\""}}},
      {"terrain", {{"depth", "0.025"}, {"size_scale", "4.0"}, {"stiffness_scale", "0.1"}}},
      {"wheel", {{"diameter", "0.06"}, {"width", "0.05"}, {"lugs", "6"}, {"lug_height", "0.008"}, {"mass", "1.0"}, {"speed_scale", "3.0"}}},
      {"environment", {}},
      {"run", {{"travel", "0.01"}, {"series_points", "50"}, {"snapshots", "[1]"}}}};
  for (const auto& [section, line] : c.set) {
    const std::size_t eq = line.find(" = ");
    s[section][line.substr(0, eq)] = line.substr(eq + 3);
  }
  std::string t;
  for (const auto& [section, keys] : s) {
    t += "[" + section + "]\n";
    for (const auto& [k, v] : keys) t += k + " = " + v + "\n";
  }
  return t;
}

std::string query(const std::string& db, const std::string& sql, const std::string& format = "csv") {
  const auto r = run("query \"" + sql + "\" --format " + format + " --db " + db);
  EXPECT_EQ(r.code, 0) << sql;
  return r.out;
}

void table_row(const Cell& c, std::string outcome) {
  const char* path = std::getenv("REGOLITH_STABILITY_TABLE");
  if (!path) return;
  // One line, without the temporary file's name.
  while (!outcome.empty() && (outcome.back() == '\n' || outcome.back() == ' ')) outcome.pop_back();
  if (const std::size_t toml = outcome.find(".toml:"); toml != std::string::npos) {
    const std::size_t from = outcome.rfind(' ', toml) + 1, to = outcome.find(": ", toml + 6);
    if (to != std::string::npos) outcome.erase(from, to + 2 - from);
  }
  const std::size_t ws = outcome.find("  ");
  if (ws != std::string::npos) outcome.erase(ws, 1);
  std::ofstream(path, std::ios::app) << "| " << c.name << " | " << outcome << " |\n";
}

// Adds every cell to one store, runs the lot, and checks each cell's outcome. dp_over_w, when
// given, gets the valid cells' DP/W as stored (all its digits).
void run_matrix(const std::vector<Cell>& cells, std::map<std::string, std::string>* dp_over_w = nullptr) {
  TempDir dir;
  const std::string db = dir / "m.db";
  std::vector<std::string> names;
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const Cell& c = cells[k];
    const std::string name = "cell" + std::to_string(k);
    names.push_back(name);
    const std::string file = dir / (name + ".toml");
    std::ofstream(file) << study_text(name, c);
    const auto r = run("study add " + file + " --db " + db, true);
    if (c.expect == Expect::refused) {
      EXPECT_NE(r.code, 0) << c.name << ": " << r.out;
      EXPECT_NE(r.out.find(c.cause), std::string::npos) << c.name << ": " << r.out;
      const std::size_t at = r.out.find("cannot run: ");
      table_row(c, "refused: " + (at == std::string::npos ? r.out.substr(r.out.find(':') + 1) : r.out.substr(at + 12)));
    } else {
      ASSERT_EQ(r.code, 0) << c.name << ": " << r.out;
    }
  }
  if (fs::exists(db)) {
    const auto r = run("run --threads 2 --max-attempts 1 --log-s 600 --db " + db, true);
    EXPECT_TRUE(r.code == 0 || r.code == 1) << r.out;  // 1: a cell stopped, as some must
  }
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const Cell& c = cells[k];
    if (c.expect == Expect::refused) continue;
    const std::string of_cell = " FROM jobs j JOIN study_jobs sj ON sj.job_id = j.id JOIN studies s ON s.id = sj.study_id WHERE s.name = '" +
                                names[k] + "'";
    const reports::CsvTable job = reports::parse_csv(query(db, "SELECT j.id, j.status, coalesce(j.error, '')" + of_cell));
    ASSERT_EQ(job.rows.size(), 1u) << c.name;
    const std::string id = job.rows[0][0], status = job.rows[0][1], error = job.rows[0][2];
    if (c.expect == Expect::stopped) {
      EXPECT_EQ(status, "failed") << c.name;
      EXPECT_NE(error.find(c.cause), std::string::npos) << c.name << ": " << error;
      EXPECT_EQ(query(db, "SELECT count(*) FROM results WHERE job_id = " + id), "count(*)\n0\n") << c.name;
      table_row(c, "stopped: " + error);
      continue;
    }
    ASSERT_EQ(status, "done") << c.name << ": " << error;
    // Every stored figure finite: NaN is stored as NULL, and JSON writes NULL and infinities as null.
    const std::string results = query(db, "SELECT * FROM results WHERE job_id = " + id, "json");
    EXPECT_EQ(results.find("null"), std::string::npos) << c.name << ": " << results;
    const std::string series = query(db, "SELECT * FROM series WHERE job_id = " + id, "json");
    EXPECT_EQ(series.find("null"), std::string::npos) << c.name;
    const reports::CsvTable r = reports::parse_csv(
        query(db, "SELECT drive_energy_balance, dp_over_w, t_over_wr, sinkage_m_mean, dt_s, overlap_max_ratio, inertial_number, "
                  "electrostatics_skipped FROM results WHERE job_id = " + id));
    ASSERT_EQ(r.rows.size(), 1u) << c.name;
    const double balance = std::stod(r.rows[0][0]);
    EXPECT_LT(std::fabs(balance), kEnergyTolerance) << c.name;
    if (dp_over_w) (*dp_over_w)[c.name] = r.rows[0][1];
    const bool skip_asked = c.name.find("charge_skip_ratio") != std::string::npos;
    EXPECT_EQ(r.rows[0][7], skip_asked ? "1" : "0") << c.name;  // the skip is recorded with the job
    char row[400];
    std::snprintf(row, sizeof row, "valid: DP/W %.3f, T/(W r) %.3f, sinkage %.1f mm, energy books %.2g %%, dt %.2g s, largest overlap %.2g, I %.2g",
                  std::stod(r.rows[0][1]), std::stod(r.rows[0][2]), 1e3 * std::stod(r.rows[0][3]), 100 * balance,
                  std::stod(r.rows[0][4]), std::stod(r.rows[0][5]), std::stod(r.rows[0][6]));
    table_row(c, row + std::string(skip_asked ? ", electrostatics left out" : ""));
  }
}

TEST(Stability, SlipFromFreeRollingToSpinningAndBraked) {
  run_matrix({{"slip = 0", {{"run", "slip = 0"}}},
              {"slip = 0.01", {{"run", "slip = 0.01"}}},
              {"slip = 0.5", {{"run", "slip = 0.5"}}},
              {"slip = 0.99", {{"run", "slip = 0.99"}}},
              {"slip = 1.0", {{"run", "slip = 1.0"}}},
              {"slip = -0.5 (braking)", {{"run", "slip = -0.5"}, {"run", "braking = true"}}},
              {"slip = -0.5 without braking", {{"run", "slip = -0.5"}}, Expect::refused, "braking = true"}});
}

TEST(Stability, GravityFromNoneToFiveG) {
  run_matrix({{"gravity = 0", {{"environment", "gravity = 0"}}, Expect::refused, "gravity = 0 is out of range"},
              {"gravity = 0.1", {{"environment", "gravity = 0.1"}}},
              {"gravity = 1.63", {{"environment", "gravity = 1.63"}}},
              {"gravity = 3.71", {{"environment", "gravity = 3.71"}}},
              {"gravity = 50", {{"environment", "gravity = 50"}}}});
}

TEST(Stability, ChargeUpToRepulsionDominating) {
  const auto moon = std::pair<std::string, std::string>{"environment", "gravity = 1.63"};
  run_matrix({{"charge_scale = 1 (Moon)", {moon, {"environment", "charge_scale = 1"}}},
              {"charge_scale = 1e3 (Moon)", {moon, {"environment", "charge_scale = 1e3"}}},
              {"charge_scale = 1e6 (Moon)", {moon, {"environment", "charge_scale = 1e6"}}},
              {"charge_scale = 1e3 + coulomb (Moon)", {moon, {"environment", "charge_scale = 1e3"}, {"environment", "coulomb = true"}},
               Expect::stopped, "the charges lift grains"},
              {"charge_scale = 1e6 + coulomb (Moon)", {moon, {"environment", "charge_scale = 1e6"}, {"environment", "coulomb = true"}},
               Expect::refused, "the repulsion, not the contacts, would set the dynamics"}});
}

TEST(Stability, StiffnessFromTheOverlapGuardToAStepThatFollows) {
  const auto one = std::pair<std::string, std::string>{"terrain", "stiffness_scale = 1"};
  run_matrix({{"kn = ks = 1e5 N/m", {one, {"terrain", "kn = 1e5"}, {"terrain", "ks = 1e5"}}, Expect::stopped, "overlap reached"},
              {"kn = ks = 5e7 N/m", {one, {"terrain", "kn = 5e7"}, {"terrain", "ks = 5e7"}}},
              // 200 times stiffer: a step 14 times shorter, so a wheel half the size on a thinner bed.
              {"kn = ks = 1e10 N/m (half-size wheel)",
               {one, {"terrain", "kn = 1e10"}, {"terrain", "ks = 1e10"}, {"wheel", "diameter = 0.03"}, {"wheel", "lug_height = 0.004"},
                {"wheel", "mass = 0.25"}, {"terrain", "depth = 0.012"}, {"run", "travel = 0.004"}}}});
}

TEST(Stability, TimeStepSafety) {
  run_matrix({{"dt_safety = 0.05", {{"run", "dt_safety = 0.05"}}},
              {"dt_safety = 0.9", {{"run", "dt_safety = 0.9"}}, Expect::stopped, "did not settle"},
              {"dt_safety = 1.5", {{"run", "dt_safety = 1.5"}}, Expect::refused, "dt_safety = 1.5 is out of range"}});
}

TEST(Stability, FrictionAndDamping) {
  run_matrix({{"friction = 0", {{"terrain", "friction = 0"}}},
              {"friction = 2", {{"terrain", "friction = 2"}}},
              {"damping = 0", {{"terrain", "damping = 0"}}},
              {"damping = 1.0", {{"terrain", "damping = 1.0"}}}});
}

TEST(Stability, WheelLoad) {
  // The small wheel (1 kg by default) on soft draft contacts: ten and two hundred times its load
  // press them past the guard, a stop that names the load and the stiffness.
  run_matrix({{"mass = 0.1 kg", {{"wheel", "mass = 0.1"}}},
              {"mass = 11.8 kg", {{"wheel", "mass = 11.8"}}, Expect::stopped, "raise stiffness_scale (or kn), or lower the load"},
              {"mass = 200 kg", {{"wheel", "mass = 200"}}, Expect::stopped, "overlap reached"}});
}

TEST(Stability, SpeedKnobsAtTheirEdges) {
  const auto moon = std::pair<std::string, std::string>{"environment", "gravity = 1.63"};
  std::map<std::string, std::string> dp;
  run_matrix(
      {{"as tiny.toml", {}},
       {"skin = 0.002 m (5x the default)", {{"run", "skin = 0.002"}}},
       {"density_scale = 100", {{"run", "density_scale = 100"}}},
       {"density_scale = 2e4", {{"run", "density_scale = 2e4"}}, Expect::refused, "density_scale = 20000 is out of range"},
       {"charge_scale = 1e3 (Moon), charge_skip_ratio = 1e-3", {moon, {"environment", "charge_scale = 1e3"}, {"environment", "charge_skip_ratio = 1e-3"}}},
       {"bed_length = 0.3 m (the test needs 0.162 m)", {{"terrain", "bed_length = 0.3"}}}},
      &dp);
  // The skin changes which pairs are candidates, never the forces: the same drawbar pull to the bit.
  EXPECT_EQ(dp.at("skin = 0.002 m (5x the default)"), dp.at("as tiny.toml"));
}

TEST(Stability, ScenesThatCannotBeBuiltAreRefused) {
  run_matrix({{"bed shallower than the lugs", {{"terrain", "depth = 0.005"}}, Expect::refused, "not deeper than lug_height"},
              {"bin shorter than the wheel needs", {{"terrain", "bed_length = 0.05"}}, Expect::refused, "shorter than the test needs"}});
  // Beds of no grain and of one grain, through `regolith bed`.
  auto r = run("bed --length 0.004 --depth 0.002 --size-scale 4", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("does not fit the 0.004 x 0.002 m bin"), std::string::npos) << r.out;
  table_row({"empty bed: a bin smaller than a grain (`regolith bed`)", {}}, "refused: " + r.out.substr(r.out.find("bed: ")));
  r = run("bed --length 0.003 --depth 0.0025 --gsd 2:0,2.001:100", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("of its largest grains across"), std::string::npos) << r.out;
  table_row({"one-grain bed: a bin 1.25 grains across (`regolith bed`)", {}}, "refused: " + r.out.substr(r.out.find("bed: ")));
}

}  // namespace
