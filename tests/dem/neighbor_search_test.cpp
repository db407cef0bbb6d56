// The cell grid against an O(N^2) scan, and tangential history across neighbour rebuilds.
#include <gtest/gtest.h>

#include <algorithm>
#include <tuple>
#include <vector>

#include "dem/random.hpp"
#include "dem/scenes/validation.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

// Random disks (and two-disk clumps) in a 50 mm box; on a jittered lattice when they must
// not overlap (scenes that move), anywhere otherwise.
World random_scene(std::uint64_t seed, int n, double skin, bool clumps, bool lattice = false) {
  MaterialTable m;
  m.add(scenes::table2_material());
  WorldDef def;
  def.xmin = def.ymin = 0;
  def.xmax = def.ymax = 0.05;
  def.skin = skin;
  def.gx = def.gy = 0;
  World w(def, m);
  Random rng(seed);
  for (int k = 0; k < n; ++k) {
    BodyDef d;
    double x = rng.uniform(0.002, 0.048), y = rng.uniform(0.002, 0.048);
    const double r = rng.uniform(0.2e-3, 1.0e-3);
    if (lattice) x = 0.002 + (k % 19) * 2.4e-3 + rng.uniform(-5e-5, 5e-5), y = 0.002 + (k / 19) * 2.4e-3;
    d.disks.push_back({x, y, r, 0});
    if (clumps && k % 2) d.disks.push_back({x + 0.6 * r, y, 0.5 * r, 0});
    w.add_body(d);
  }
  return w;
}

// On every instruction set the scan has (it tests eight candidates at a time under AVX-512),
// and with a third of the bodies frozen in one scene of each kind (two frozen bodies make no
// pair).
TEST(NeighbourSearch, GridEqualsBruteForceOnRandomScenes) {
  for (const KernelIsa isa : {KernelIsa::scalar, KernelIsa::avx512}) {
    if (!kernel_isa_supported(isa)) continue;
    set_kernel_isa(isa);
    for (std::uint64_t seed : {1u, 2u, 3u})
      for (bool clumps : {false, true})
        for (double skin : {1e-5, 2e-4, 1e-3}) {
          World w = random_scene(seed, 1500, skin, clumps);
          if (seed == 2) {
            std::vector<int> frozen;
            for (int b = 0; b < w.body_count(); b += 3) frozen.push_back(b);
            w.freeze(frozen);
          }
          w.prepare();
          auto grid = w.neighbour_pairs();
          auto brute = w.brute_force_pairs();
          std::sort(grid.begin(), grid.end());
          ASSERT_FALSE(brute.empty());
          EXPECT_EQ(grid, brute) << "seed " << seed << " skin " << skin << " clumps " << clumps << " instruction set "
                                 << static_cast<int>(isa);
          // Disks of one clump never pair.
          for (const auto& [i, j] : grid) EXPECT_NE(w.element_body()[i], w.element_body()[j]);
        }
  }
  set_kernel_isa(KernelIsa::automatic);
}

TEST(NeighbourSearch, StillExactAfterMotionAndRebuilds) {
  World w = random_scene(9, 360, 1e-4, true, true);
  for (int b = 0; b < w.body_count(); ++b) w.set_velocity(b, 0.05 * std::sin(b), 0.05 * std::cos(b), 0);
  ASSERT_TRUE(w.run(20000).ok()) << w.status().message;
  ASSERT_GT(w.counters().rebuilds, 3);
  w.set_fix(0, 0);  // forces a rebuild at the next step, after which the lists are fresh
  w.step();
  auto grid = w.neighbour_pairs();
  std::sort(grid.begin(), grid.end());
  EXPECT_EQ(grid, w.brute_force_pairs());
}

// 300 disks in rows in a walled bin, moving sideways at up to `speed`; skin 0 = automatic.
World bin_of_disks(double skin, double speed) {
  MaterialTable m;
  MaterialDef g = scenes::table2_material();
  m.add(g);
  g.boundary = true;
  m.add(g);
  WorldDef def;
  def.xmin = -0.005, def.xmax = 0.035, def.ymin = -0.005, def.ymax = 0.06;
  def.skin = skin;
  def.dt = 5e-7;
  World w(def, m);
  w.add_wall(0, 0, 0.03, 0, 1);
  w.add_wall(0, 0, 0, 0.05, 1);
  w.add_wall(0.03, 0, 0.03, 0.05, 1);
  Random rng(5);
  for (int k = 0; k < 300; ++k) {
    BodyDef d;
    const double r = rng.uniform(0.3e-3, 0.6e-3);
    d.disks.push_back({0.001 + (k % 24) * 1.2e-3, 0.001 + (k / 24) * 1.3e-3, r, 0});
    d.vx = rng.uniform(-speed, speed);
    w.add_body(d);
  }
  return w;
}

// Only touching pairs carry force and the gather keeps their order, so a run with a
// different skin (different candidate lists, different rebuild moments) must give the same
// bodies bit for bit -- unless history is lost or garbled at a rebuild.
TEST(NeighbourSearch, HistorySurvivesRebuilds) {
  const auto run = [](double skin) {
    World w = bin_of_disks(skin, 0.05);
    EXPECT_TRUE(w.run(20000).ok());
    return std::make_pair(std::vector<double>(w.body_x().begin(), w.body_x().end()), w.counters().rebuilds);
  };
  const auto [a, rebuilds_a] = run(2e-5);
  const auto [b, rebuilds_b] = run(2e-4);
  EXPECT_GT(rebuilds_a, 2 * rebuilds_b);  // really different rebuild schedules
  EXPECT_EQ(a, b);
}

// A blade (one capsule) sweeping at 1 m/s above a box of slow disks, never touching them:
// its speed widens its own pairs' skin, not the disks' (World::automatic_skin). The disks
// keep about the candidate pairs they have without the blade (the rebuilds come at other
// moments, so not exactly the same), where one skin for all would have taken the blade's,
// and their motion is the same to the bit in every case.
TEST(NeighbourSearch, AFastCapsuleWidensOnlyItsOwnPairsSkin) {
  const auto run = [](bool blade, double skin) {
    World w = bin_of_disks(skin, 0.02);
    if (blade) {
      BodyDef b;
      b.capsules.push_back({0.002, 0.04, 0.008, 0.04, 0.5e-3, 1});
      b.fix = kFixAll | kNoGravity;
      b.vx = 1.0;
      w.add_body(b);
    }
    EXPECT_TRUE(w.run(10000).ok()) << w.status().message;
    auto pairs = w.neighbour_pairs();
    std::sort(pairs.begin(), pairs.end());
    return std::make_tuple(pairs, std::vector<double>(w.body_x().begin(), w.body_x().begin() + 303), w.counters().rebuilds);
  };
  const auto [with_pairs, with_x, with_rebuilds] = run(true, 0);
  const auto [without_pairs, without_x, without_rebuilds] = run(false, 0);
  // The widest automatic skin, 0.4 of the smallest radius, which one skin for all would take.
  const auto [wide_pairs, wide_x, wide_rebuilds] = run(true, 0.4 * 0.3e-3);
  EXPECT_GT(with_rebuilds, without_rebuilds);  // the blade's pairs did need rebuilds of their own
  // The disks' candidates stay near what they are without the blade (7 and 6 when this was
  // written), far from the wide skin's (30).
  EXPECT_LT(2 * with_pairs.size(), wide_pairs.size());
  EXPECT_LT(2 * without_pairs.size(), wide_pairs.size());
  EXPECT_EQ(with_x, without_x);
  EXPECT_EQ(with_x, wide_x);
}

}  // namespace
}  // namespace dem
