// `regolith converge`: the ladder it builds, Richardson's estimate, and the command end to end
// on a small scene through the real store.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "reports/csv.hpp"
#include "runner/converge.hpp"
#include "tests/runner/process.hpp"

namespace {

using namespace runner;
using test_process::run;
using test_process::TempDir;
namespace fs = std::filesystem;

const std::string kScene =
    "[study]\nname = \"small\"\n[terrain]\ndepth = 0.025\nsize_scale = 4.0\nstiffness_scale = 0.1\n"
    "[wheel]\ndiameter = 0.06\nwidth = 0.05\nlugs = 6\nlug_height = 0.008\nmass = 1.0\nspeed_scale = 3.0\n"
    "[run]\ntravel = 0.01\nseries_points = 50\nsnapshots = [1]\n";

TEST(Converge, RichardsonRecoversTheLimitAndOrderOfAPowerLaw) {
  // f = 1 + 2 h^2 at h = 4, 2, 1 (a halving ladder) and at an uneven one.
  Extrapolation e = richardson({4, 2, 1}, {33, 9, 3});
  ASSERT_TRUE(e.ok()) << e.why;
  EXPECT_NEAR(e.order, 2.0, 1e-9);
  EXPECT_NEAR(e.value, 1.0, 1e-9);
  e = richardson({0.5, 3, 1.2}, {1 + 0.7 * std::pow(0.5, 1.5), 1 + 0.7 * std::pow(3, 1.5), 1 + 0.7 * std::pow(1.2, 1.5)});
  ASSERT_TRUE(e.ok()) << e.why;
  EXPECT_NEAR(e.order, 1.5, 1e-6);
  EXPECT_NEAR(e.value, 1.0, 1e-6);
  // Toward a target other than 0: f = 5 + 3 (h - 1)^2 at h = 7, 4, 2.5 is 5 at h = 1.
  e = richardson({7, 4, 2.5}, {5 + 3 * 36.0, 5 + 3 * 9.0, 5 + 3 * 2.25}, 1.0);
  ASSERT_TRUE(e.ok()) << e.why;
  EXPECT_NEAR(e.value, 5.0, 1e-9);
  EXPECT_NEAR(e.order, 2.0, 1e-9);
  // Only the three nearest the target count: a wild coarse one changes nothing.
  e = richardson({8, 4, 2, 1}, {-50, 33, 9, 3});
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e.value, 1.0, 1e-9);
  EXPECT_FALSE(richardson({4, 2, 1}, {3, 9, 1}).ok());    // changes direction
  EXPECT_FALSE(richardson({4, 2, 1}, {3.5, 3, 1}).ok());  // the finest step larger: diverging
  EXPECT_FALSE(richardson({4, 2}, {3, 1}).ok());
  // A finest step within twice its standard error is noise, not convergence.
  e = richardson({4, 2, 1}, {33, 9, 3}, 0, {1, 3, 3});  // 9 - 3 = 6 against 2 sqrt(3^2 + 3^2) = 8.5
  EXPECT_NE(e.why.find("within twice its standard error"), std::string::npos) << e.why;
  // The level at the target is the answer itself.
  EXPECT_NE(richardson({4, 2, 1}, {33, 9, 3}, 1.0).why.find("sits at the target"), std::string::npos);
}

TEST(Converge, StudentsTGuardsSmallSamples) {
  EXPECT_DOUBLE_EQ(t95(1), 12.706);
  EXPECT_DOUBLE_EQ(t95(2), 4.303);
  EXPECT_DOUBLE_EQ(t95(0), 1.960);
  EXPECT_LT(t95(100), t95(10));
}

TEST(Converge, RefinementPathsPointAtTheSceneTheyApproximate) {
  EXPECT_EQ(refinement("size_scale", 4)->h, 4);
  EXPECT_EQ(refinement("size_scale", 4)->target, 1);          // the seed's grains
  EXPECT_EQ(refinement("stiffness_scale", 0.5)->h, 2);         // stiffer is finer, Table 2 at 1
  EXPECT_EQ(refinement("density_scale", 16)->h, 4);            // acts as a wheel 4x faster ...
  EXPECT_EQ(refinement("density_scale", 16)->target, 1);       // ... the real density at 1
  EXPECT_EQ(refinement("travel", 0.2)->h, 5);
  EXPECT_EQ(refinement("travel", 0.2)->target, 0);             // the steady state
  EXPECT_FALSE(refinement("friction", 0.3).has_value());
}

TEST(Converge, TheLadderHoldsThePresetsAndOneKnobVariations) {
  LadderSpec spec;
  spec.presets = {"draft", "standard"};
  spec.vary = {"stiffness_scale=0.4,0.8", "lugs=12"};
  spec.slips = {0.2, 0.5};
  spec.replicates = 3;
  const std::string scene = "[study]\nname = \"s\"\n";
  const std::vector<Level> l = converge_ladder(scene, "s.toml", spec);
  ASSERT_EQ(l.size(), 5u);
  EXPECT_EQ(l[0].name, "draft");
  EXPECT_EQ(l[1].name, "standard");
  EXPECT_EQ(l[2].name, "draft stiffness_scale=0.4");
  EXPECT_EQ(l[4].name, "draft lugs=12");
  EXPECT_EQ(l[0].h, 4);
  EXPECT_EQ(l[1].h, 2);
  EXPECT_DOUBLE_EQ(l[2].h, 2.5);
  EXPECT_EQ(l[4].h, 0);  // lugs: no refinement path
  EXPECT_EQ(l[2].target, 1);
  for (const Level& x : l) EXPECT_EQ(x.study.jobs.size(), 2u * 3u) << x.name;
  EXPECT_NE(l[2].study.jobs[0].params.find("\"stiffness_scale\":0.4"), std::string::npos);
  EXPECT_NE(l[4].study.jobs[0].params.find("\"lugs\":12"), std::string::npos);
  EXPECT_NE(l[1].study.jobs[0].params.find("\"size_scale\":2"), std::string::npos);
}

TEST(Converge, BadLaddersAreRefusedNamingWhat) {
  LadderSpec spec;
  const auto error = [&](const std::string& text) {
    try {
      converge_ladder(text, "s.toml", spec);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("[study]\nname = \"s\"\n[sweep]\nslip = [0.1, 0.2]\n").find("s.toml: [sweep]"), std::string::npos);
  spec.vary = {"frction=0.3"};
  EXPECT_NE(error("[study]\nname = \"s\"\n").find("unknown key 'frction'"), std::string::npos);
  spec.vary = {"stiffness_scale"};
  EXPECT_NE(error("[study]\nname = \"s\"\n").find("must be key=v1,v2"), std::string::npos);
  spec.vary = {"dt_safety=2"};
  EXPECT_NE(error("[study]\nname = \"s\"\n").find("level draft dt_safety=2"), std::string::npos);
  spec.vary = {};
  spec.presets = {"draft", "rough"};
  EXPECT_NE(error("[study]\nname = \"s\"\n").find("rough"), std::string::npos);
}

TEST(Converge, RunsTheLadderThroughTheQueueAndWritesItsTable) {
  TempDir dir;
  const std::string file = dir / "small.toml", db = dir / "c.db", out = dir / "conv";
  std::ofstream(file) << kScene;
  const std::string args = "converge " + file + " --levels draft --vary stiffness_scale=0.2,0.4 --slips 0.3 --replicates 2 "
                           "--reference \"draft stiffness_scale=0.4\" --threads 2 --db " + db + " --out " + out;
  auto r = run(args, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 levels x 1 slips x 2 beds = 6 jobs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Richardson along stiffness_scale"), std::string::npos) << r.out;
  for (const char* f : {"converge.csv", "converge.txt", "pareto.gp", "pareto.dat"}) EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  std::ifstream in(fs::path(out) / "converge.csv");
  std::stringstream ss;
  ss << in.rdbuf();
  const reports::CsvTable t = reports::parse_csv(ss.str());
  std::size_t level = 0, wall = 0, dev = 0, mean = 0, note = 0, quantity = 0, z = 0;
  for (std::size_t k = 0; k < t.header.size(); ++k) {
    if (t.header[k] == "level") level = k;
    if (t.header[k] == "wall_s_per_job") wall = k;
    if (t.header[k] == "deviation") dev = k;
    if (t.header[k] == "mean") mean = k;
    if (t.header[k] == "note") note = k;
    if (t.header[k] == "quantity") quantity = k;
    if (t.header[k] == "z") z = k;
  }
  int rows = 0, extrapolated = 0;
  for (const auto& row : t.rows) {
    if (row[level].rfind("extrapolated", 0) == 0) {
      ++extrapolated;
      continue;
    }
    ++rows;
    EXPECT_GT(std::stod(row[wall]), 0) << row[level];
    EXPECT_TRUE(std::isfinite(std::stod(row[mean]))) << row[level];
    if (row[note] == "reference") {
      EXPECT_EQ(std::stod(row[dev]), 0.0);
    } else {
      EXPECT_FALSE(row[z].empty()) << row[level] << " " << row[quantity];
    }
  }
  EXPECT_EQ(rows, 3 * 3);         // levels x quantities at one slip
  EXPECT_EQ(extrapolated, 3);     // one path, three quantities
  // Again: every job is reused, nothing runs, the same table comes out.
  const std::string first = ss.str();
  r = run(args, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(0 new, 6 reused)"), std::string::npos) << r.out;
  std::ifstream again(fs::path(out) / "converge.csv");
  std::stringstream ss2;
  ss2 << again.rdbuf();
  EXPECT_EQ(ss2.str(), first);
}

}  // namespace
