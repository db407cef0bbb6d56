// The world as a whole: thread-count independence, checkpoints, the time-step limit, the
// guards, energy bookkeeping, kinematic bodies and servo walls.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <span>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "dem/random.hpp"
#include "dem/scenes/packing.hpp"
#include "dem/scenes/settle.hpp"
#include "dem/scenes/validation.hpp"
#include "dem/world.hpp"
#include "runner/tbb_executor.hpp"

namespace dem {
namespace {

MaterialTable grain_and_wall(double mu = 0.18) {
  MaterialDef g = scenes::table2_material();
  g.friction = mu;
  MaterialTable m;
  m.add(g);
  g.boundary = true;
  m.add(g);
  return m;
}

// A dense bed of 5,000 bodies (clumps and disks), shared by the determinism tests.
const std::vector<std::uint8_t>& dense_bed() {
  static const std::vector<std::uint8_t> bytes = [] {
    scenes::DenseBedSpec spec;
    spec.elements = 7500;  // 2,500 3-disk clumps ...
    spec.clumps = true;
    spec.growth_steps = 1500;
    spec.settle_steps = 500;
    runner::TbbExecutor ex(2);
    return scenes::make_dense_bed(spec, &ex).save();
  }();
  return bytes;
}

TEST(World, BitIdenticalForAnyThreadCount) {
  std::uint64_t reference = 0;
  for (int threads : {1, 2, 4}) {
    World w = World::load(dense_bed());
    ASSERT_GE(w.body_count(), 2500);
    runner::TbbExecutor ex(threads);
    w.set_executor(&ex);
    ASSERT_TRUE(w.run(10000).ok()) << w.status().message;
    const std::uint64_t h = w.state_hash();
    if (threads == 1) reference = h;
    EXPECT_EQ(h, reference) << threads << " threads";
  }
}

TEST(World, DisksOnlyBedIsBitIdenticalAcrossThreads) {
  scenes::DenseBedSpec spec;
  spec.elements = 5000;
  spec.growth_steps = 1000;
  spec.settle_steps = 200;
  const std::vector<std::uint8_t> bed = scenes::make_dense_bed(spec).save();
  std::uint64_t reference = 0;
  for (int threads : {1, 2, 4}) {
    World w = World::load(bed);
    ASSERT_EQ(w.body_count(), 5003);  // the disks and three walls
    runner::TbbExecutor ex(threads);
    w.set_executor(&ex);
    ASSERT_TRUE(w.run(10000).ok()) << w.status().message;
    if (threads == 1) reference = w.state_hash();
    EXPECT_EQ(w.state_hash(), reference) << threads << " threads";
  }
}

// The force pass adds each contact into its two bodies as it goes; chunks of contacts run at
// once, and a body touched by several has its later terms held back and added in order. Each
// body's force must still be its contacts' forces summed in contact order, to the bit.
TEST(World, BodyForceIsItsContactsSummedInContactOrder) {
  scenes::DenseBedSpec spec;
  spec.elements = 3000;  // several chunks of contacts, so some bodies' terms are held back
  spec.settle_steps = 3000;
  World w = scenes::make_dense_bed(spec);
  runner::TbbExecutor ex(2);
  w.set_executor(&ex);
  ASSERT_TRUE(w.run(10).ok()) << w.status().message;
  const auto el_body = w.element_body(), cap_body = w.capsule_body();
  std::vector<double> fx(static_cast<std::size_t>(w.body_count()), 0.0), fy(fx.size(), 0.0);
  const auto contacts = w.touching_contacts();
  ASSERT_GT(contacts.size(), 4096u);
  for (const World::ContactView& c : contacts) {
    const std::size_t a = el_body[static_cast<std::size_t>(c.element)];
    const std::size_t b = c.capsule ? cap_body[static_cast<std::size_t>(c.other)] : el_body[static_cast<std::size_t>(c.other)];
    fx[a] += c.fx, fy[a] += c.fy;
    fx[b] -= c.fx, fy[b] -= c.fy;
  }
  int differ = 0;
  for (std::size_t b = 0; b < fx.size(); ++b) differ += fx[b] != w.body_fx()[b] || fy[b] != w.body_fy()[b];
  EXPECT_EQ(differ, 0) << "bodies whose force is not the ordered sum of their contacts'";
}

// The disk-disk force pass exists twice, scalar and vectorised (compiled for AVX2 and
// AVX-512): each must give the scalar pass's bits, on disks and on clumps.
TEST(World, EveryInstructionSetGivesTheSameBits) {
  for (const bool clumps : {false, true}) {
    scenes::DenseBedSpec spec;
    spec.elements = 3000;
    spec.clumps = clumps;
    spec.settle_steps = 3000;  // a collapsing pile is a contact network too, and is built in seconds
    const std::vector<std::uint8_t> bed = scenes::make_dense_bed(spec).save();
    std::uint64_t reference = 0;
    int compared = 0;
    for (const KernelIsa isa : {KernelIsa::scalar, KernelIsa::avx2, KernelIsa::avx512}) {
      if (!kernel_isa_supported(isa)) continue;
      set_kernel_isa(isa);
      ASSERT_EQ(kernel_isa(), isa);
      World w = World::load(bed);
      ASSERT_TRUE(w.run(3000).ok()) << w.status().message;
      ASSERT_GT(w.counters().touching, 200);  // a contact network, not a gas
      if (isa == KernelIsa::scalar) reference = w.state_hash();
      EXPECT_EQ(w.state_hash(), reference) << "instruction set " << static_cast<int>(isa) << (clumps ? ", clumps" : ", disks");
      ++compared;
    }
    set_kernel_isa(KernelIsa::automatic);
    EXPECT_GE(compared, 1);
  }
}

// The half-kicks and the placement follow the force pass's instruction set: every kind of
// body must step to the same bits on each. A box of falling disks (a chunk of them centred,
// placed eight records at a time under AVX-512) with clumps, bodies under a constant force,
// a body whose x velocity is prescribed, one that may not turn, and a bonded chain (moved
// by the substeps, skipped by the first half-kick). One disk in five is of a second, stiffer
// and rougher grain, so that the force pass meets runs of contacts with mixed pairs of
// materials as well as runs of one pair.
World every_kind_of_body() {
  WorldDef def;
  def.xmin = -0.05, def.xmax = 0.05, def.ymin = -0.01, def.ymax = 0.2;
  MaterialTable materials = grain_and_wall();
  MaterialDef rough = scenes::table2_material();
  rough.name = "rough grain", rough.kn = 8e7, rough.ks = 6e7, rough.friction = 0.4;
  const int second = materials.add(rough);
  World w(def, materials);
  Random rng(7);
  const double r = 1e-3;
  for (int k = 0; k < 2200; ++k) {  // more than one chunk of centred disks
    BodyDef d;
    d.disks.push_back({-0.045 + 2.1 * r * (k % 40), 0.0012 + 2.1 * r * (k / 40), r * (0.7 + 0.3 * rng.uniform()),
                       k % 5 == 3 ? second : 0});
    d.vx = 0.2 * (rng.uniform() - 0.5), d.vy = -0.2;  // thrown at the floor and at each other
    if (k % 97 == 0) d.fx = 1e-3, d.fy = -2e-3;  // a constant body force
    w.add_body(d);
  }
  for (int k = 0; k < 30; ++k) {  // clumps on top
    BodyDef c;
    const double x = -0.04 + 0.0027 * k, y = 0.13;
    c.disks = {{x, y, r, 0}, {x + r, y, 0.6 * r, 0}};
    c.omega = 5.0 * (k % 3 - 1);
    if (k % 5 == 0) c.fix = kFixOmega;  // may not turn
    w.add_body(c);
  }
  BodyDef plunger;
  plunger.disks.push_back({0.0, 0.16, 3 * r, 0});
  plunger.vx = 0.02;
  plunger.fix = kFixVx;  // x velocity prescribed, y free
  w.add_body(plunger);
  int prev = -1;
  for (int k = 0; k < 4; ++k) {
    BodyDef link;
    link.disks.push_back({-0.01 + 2.5 * r * k, 0.18, r, 0});
    const int id = w.add_body(link);
    if (prev >= 0) w.add_bond(prev, id, 5e6, 0.5);
    prev = id;
  }
  // Capsules that move, for the disk-capsule pass: a blade ploughing into the pile's top at a
  // prescribed speed and turning rate, and a free rod thrown at the pile. The blade is body kBlade.
  BodyDef blade;
  blade.capsules.push_back({0.01, 0.119, 0.03, 0.119, 1e-3, 0});
  blade.mass = 0.05, blade.inertia = 2e-6, blade.cx = 0.02, blade.cy = 0.119;
  blade.vy = -1.0, blade.omega = 30.0, blade.fix = kFixAll;
  w.add_body(blade);
  BodyDef rod;
  rod.capsules.push_back({-0.03, 0.119, -0.015, 0.1195, 1e-3, second});
  rod.mass = 0.01, rod.inertia = 3e-7, rod.cx = -0.0225, rod.cy = 0.11925;
  rod.vy = -1.0, rod.omega = -4.0;
  w.add_body(rod);
  w.add_wall(def.xmin + 0.001, 0.0, def.xmax - 0.001, 0.0, 1);
  w.add_wall(def.xmin + 0.001, 0.0, def.xmin + 0.001, 0.19, 1);
  w.add_wall(def.xmax - 0.001, 0.0, def.xmax - 0.001, 0.19, 1);
  return w;
}
constexpr std::size_t kBlade = 2235;

TEST(World, EveryKindOfBodyStepsToTheSameBitsOnEveryInstructionSet) {
  const std::vector<std::uint8_t> start = every_kind_of_body().save();
  std::uint64_t reference = 0;
  int compared = 0;
  for (const KernelIsa isa : {KernelIsa::scalar, KernelIsa::avx2, KernelIsa::avx512}) {
    if (!kernel_isa_supported(isa)) continue;
    set_kernel_isa(isa);
    World w = World::load(start);
    int blade_pushed = 0;  // of 16 stretches of 1,000 steps, those that end with the blade in the pile
    for (int k = 0; k < 16; ++k) {
      ASSERT_TRUE(w.run(1000).ok()) << w.status().message;
      blade_pushed += w.body_fy()[kBlade] != 0.0;
    }
    EXPECT_GE(blade_pushed, 4);
    ASSERT_GT(w.counters().touching, 30);      // landing on the floor and on each other
    ASSERT_GT(w.counters().rebuilds, 100);     // the neighbour list kept up
    // The bond substeps ran (the chain has fallen) and the plunger kept its speed.
    EXPECT_LT(w.body_y()[2231], 0.18);
    EXPECT_EQ(w.body_vx()[2230], 0.02);
    if (isa == KernelIsa::scalar) reference = w.state_hash();
    EXPECT_EQ(w.state_hash(), reference) << "instruction set " << static_cast<int>(isa);
    ++compared;
  }
  set_kernel_isa(KernelIsa::automatic);
  EXPECT_GE(compared, 1);
}

TEST(World, ResumeFromCheckpointGivesTheSameBits) {
  World straight = World::load(dense_bed());
  ASSERT_TRUE(straight.run(3000).ok());
  const std::vector<std::uint8_t> mid = straight.save();
  ASSERT_TRUE(straight.run(3000).ok());
  World resumed = World::load(mid);
  runner::TbbExecutor ex(2);
  resumed.set_executor(&ex);
  ASSERT_TRUE(resumed.run(3000).ok());
  EXPECT_EQ(resumed.state_hash(), straight.state_hash());
  EXPECT_EQ(resumed.time(), straight.time());
  EXPECT_EQ(resumed.energy().dissipated_friction, straight.energy().dissipated_friction);
}

// 60 disks and a clump dropped into a box, 40,000 steps in: contacts with history.
World small_heap() {
  WorldDef def;
  def.xmin = def.ymin = -0.05;
  def.xmax = def.ymax = 0.05;
  World w(def, grain_and_wall());  // Table 2 grains and walls, as the file's writer had them
  w.add_wall(-0.02, 0, 0.02, 0, 1);
  w.add_wall(-5.6e-3, 0, -5.6e-3, 0.02, 1);
  w.add_wall(5.6e-3, 0, 5.6e-3, 0.02, 1);
  for (int k = 0; k < 60; ++k) {
    BodyDef d;
    const double r = (0.4 + 0.05 * (k % 3)) * 1e-3;
    d.disks.push_back({(k % 10 - 4.5) * 1.1e-3, (k / 10) * 1.1e-3 + 0.6e-3, r, 0});
    d.vx = 1e-3 * ((k * 7) % 5 - 2);
    w.add_body(d);
  }
  BodyDef clump;
  clump.disks.push_back({-0.3e-3, 7.4e-3, 0.45e-3, 0});
  clump.disks.push_back({0.3e-3, 7.42e-3, 0.45e-3, 0});
  w.add_body(clump);
  if (!w.run(40000).ok()) throw std::runtime_error(w.status().message);
  return w;
}

// Two worlds in the same state of motion: every body's position, velocity and force to the
// bit. Their energies agree to rounding: the file below was written before the energies were
// summed in lanes (lane_sums.hpp), which moved their last bits and nothing else.
void expect_same_motion(const World& a, const World& b) {
  const auto same = [](const auto& x, const auto& y) {
    bool equal = x.size() == y.size();
    for (std::size_t k = 0; equal && k < x.size(); ++k) equal = x[k] == y[k];
    return equal;
  };
  EXPECT_TRUE(same(a.body_x(), b.body_x()) && same(a.body_y(), b.body_y()) && same(a.body_angle(), b.body_angle()));
  EXPECT_TRUE(same(a.body_vx(), b.body_vx()) && same(a.body_vy(), b.body_vy()) && same(a.body_omega(), b.body_omega()));
  EXPECT_TRUE(same(a.body_fx(), b.body_fx()) && same(a.body_fy(), b.body_fy()) && same(a.body_torque(), b.body_torque()));
  const Energy& ea = a.energy();
  const Energy& eb = b.energy();
  const double scale = std::fabs(eb.mechanical()) + eb.dissipated_damping + eb.dissipated_friction;
  for (const auto& [x, y] : {std::pair{ea.kinetic_translational, eb.kinetic_translational},
                             {ea.kinetic_rotational, eb.kinetic_rotational}, {ea.potential, eb.potential},
                             {ea.elastic, eb.elastic}, {ea.dissipated_damping, eb.dissipated_damping},
                             {ea.dissipated_friction, eb.dissipated_friction}, {ea.work_input, eb.work_input}})
    EXPECT_NEAR(x, y, 1e-12 * scale);
}

// A checkpoint of format 2 (written before the gather lists went, with every contact's
// force) still resumes: to the same motion as the same world stepped here, and with its
// contacts' forces readable at once.
TEST(World, CheckpointOfFormat2Resumes) {
  std::ifstream in(std::string(REGOLITH_TEST_DATA) + "/small_heap_format2.bin", std::ios::binary);
  ASSERT_TRUE(in) << "tests/dem/data/small_heap_format2.bin";
  const std::vector<std::uint8_t> old((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  World resumed = World::load(old);
  World here = small_heap();
  ASSERT_TRUE(resumed.contact_forces_kept());
  expect_same_motion(resumed, here);
  const auto contacts = resumed.touching_contacts();
  ASSERT_GT(contacts.size(), 0u);
  EXPECT_EQ(contacts.size(), here.touching_contacts().size());
  EXPECT_EQ(contacts.front().fx, here.touching_contacts().front().fx);
  ASSERT_TRUE(resumed.run(400).ok());
  ASSERT_TRUE(here.run(400).ok());
  expect_same_motion(resumed, here);
}

TEST(World, CorruptCheckpointIsRefused) {
  std::vector<std::uint8_t> bytes = World::load(dense_bed()).save();
  std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(bytes.size() / 2));
  EXPECT_THROW(World::load(cut), std::runtime_error);
  bytes[0] = 'X';
  EXPECT_THROW(World::load(bytes), std::runtime_error);
}

World one_disk_on_floor(const WorldDef& def) {
  World w(def, grain_and_wall());
  w.add_wall(-0.01, 0, 0.01, 0, 1);
  BodyDef d;
  d.disks.push_back({0, 0.25e-3, 0.25e-3, 0});
  w.add_body(d);
  return w;
}

// Far-field freezing on a column of five equal disks resting on a floor. With the floor and
// the two lowest disks frozen, the three above rest on the frozen second as on a wall: at rest
// it carries their weight, 3 m g, exactly (statics). The frozen pair of disks and the floor
// leave the contact list, nothing frozen moves by a bit, and the step stays what it was.
// Thawed, the disks take their contacts back and the floor carries all five, 5 m g.
TEST(World, FrozenBodiesHoldStillAndCarryWhatRestsOnThem) {
  WorldDef def;
  def.xmin = def.ymin = -0.02;
  def.xmax = def.ymax = 0.02;
  World w(def, grain_and_wall());
  const int floor = w.add_wall(-0.005, 0, 0.005, 0, 1);
  const double r = 0.5e-3;
  std::vector<int> disks;
  for (int k = 0; k < 5; ++k) {
    BodyDef d;
    d.disks.push_back({0, r + 2 * r * k, r, 0});
    disks.push_back(w.add_body(d));
  }
  ASSERT_TRUE(w.run(40000).ok()) << w.status().message;
  const double m = w.body_mass()[static_cast<std::size_t>(disks[0])], g = 9.81;
  EXPECT_NEAR(w.body_fy()[static_cast<std::size_t>(floor)], -5 * m * g, 1e-3 * 5 * m * g);
  const double dt = w.dt();
  const auto pairs_before = w.neighbour_pairs().size();
  const std::vector<int> frozen = {floor, disks[0], disks[1]};
  w.freeze(frozen);
  EXPECT_THROW(w.set_velocity(disks[0], 0, 1, 0), std::invalid_argument);  // it would pass through disk 1
  EXPECT_THROW(w.set_fix(disks[0], 0), std::invalid_argument);
  const double x1 = w.body_x()[1], y1 = w.body_y()[1], y2 = w.body_y()[2];
  ASSERT_TRUE(w.run(20000).ok()) << w.status().message;
  EXPECT_EQ(w.dt(), dt);
  EXPECT_EQ(w.body_x()[1], x1);
  EXPECT_EQ(w.body_y()[1], y1);
  EXPECT_EQ(w.body_y()[2], y2);
  EXPECT_EQ(w.neighbour_pairs().size(), pairs_before - 1);  // disks 0 and 1 are no pair now
  EXPECT_NEAR(w.body_fy()[static_cast<std::size_t>(disks[1])], -3 * m * g, 1e-3 * 3 * m * g);
  EXPECT_EQ(w.body_fy()[static_cast<std::size_t>(disks[0])], 0.0);  // only frozen neighbours
  try {
    w.thaw(std::vector<int>{disks[2]});
    FAIL() << "a body that is not frozen was thawed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("body 3 is not frozen"), std::string::npos) << e.what();
  }
  w.thaw(std::vector<int>{disks[0], disks[1]});
  ASSERT_TRUE(w.run(40000).ok()) << w.status().message;
  EXPECT_EQ(w.dt(), dt);
  EXPECT_EQ(w.neighbour_pairs().size(), pairs_before);
  EXPECT_NEAR(w.body_fy()[static_cast<std::size_t>(floor)], -5 * m * g, 1e-3 * 5 * m * g);
  EXPECT_LT(w.energy_residual(), 1e-3 * 5 * m * g * 10 * r);  // the books close over both
}

// The step skips the half-kicks and the placing of runs of 64 bodies that are all frozen,
// and a rebuild the scan of frozen elements with no free one near (World::skip_frozen_runs):
// it must leave every bit as visiting them does. Three worlds: a settled bed of clumps (placed
// rotated) and one of single disks (placed as centred), each with its walls, a middle third of
// its grains (whole runs and a part run at each end) and every seventh grain frozen; and the
// world of every kind of body before its first step, frozen in a block of disks and in its
// last run of 64 bodies, which holds one of each kind. Each is stepped, saved and
// loaded (the loaded world skips from its first step), partly thawed and stepped again.
TEST(World, SkippingRunsOfFrozenBodiesChangesNoBit) {
  scenes::DenseBedSpec spec;
  spec.elements = 3000;
  spec.settle_steps = 1000;
  const std::vector<std::uint8_t> disks = scenes::make_dense_bed(spec).save();
  const std::vector<std::uint8_t> mixed = every_kind_of_body().save();
  for (const std::vector<std::uint8_t>* start : {&dense_bed(), &disks, &mixed}) {
    const char* name = start == &mixed ? "every kind of body" : start == &disks ? "disks" : "clumps";
    std::uint64_t hash[2] = {};
    for (const bool skip : {false, true}) {
      World w = World::load(*start);
      if (!skip) w.skip_frozen_runs(false);
      const int n = w.body_count();
      std::vector<int> frozen, thawed;
      if (start == &mixed) {
        // A block of disks, and the last run of 64 bodies: disks, the clumps, the plunger, the
        // bonded chain, the blade, the rod and the walls.
        for (int b = 300; b < 1200; ++b) frozen.push_back(b);
        for (int b = n - 64; b < n; ++b) frozen.push_back(b);
        ASSERT_EQ(n, 2240);
      } else {
        const int lo = n / 3 + 5, hi = 2 * n / 3 + 9;
        ASSERT_GE(hi - lo, 10 * 64);
        for (int b = 0; b < n; ++b)
          if (b < 3 || (b >= lo && b < hi) || b % 7 == 0) frozen.push_back(b);
      }
      for (int k = 0; k < 200; ++k) thawed.push_back(frozen[frozen.size() / 2 + static_cast<std::size_t>(k)]);
      w.freeze(frozen);
      ASSERT_TRUE(w.run(1500).ok()) << name << ": " << w.status().message;
      World resumed = World::load(w.save());
      if (!skip) resumed.skip_frozen_runs(false);  // skipping is the default
      ASSERT_TRUE(resumed.run(300).ok()) << name << ": " << resumed.status().message;
      if (skip) {
        EXPECT_GT(w.frozen_bodies_skipped(), 1500 * 64) << name;
        EXPECT_GT(resumed.frozen_bodies_skipped(), 300 * 64) << name;
      } else {
        EXPECT_EQ(w.frozen_bodies_skipped() + resumed.frozen_bodies_skipped(), 0) << name;
      }
      resumed.thaw(thawed);
      ASSERT_TRUE(resumed.run(1200).ok()) << name << ": " << resumed.status().message;
      hash[skip] = resumed.state_hash();
    }
    EXPECT_EQ(hash[1], hash[0]) << name;
  }
}

// A body driven by a servo would move: it cannot be frozen until the servo is cleared.
TEST(World, ABodyWithAServoIsNotFrozen) {
  WorldDef def;
  def.xmin = def.ymin = -0.02;
  def.xmax = def.ymax = 0.02;
  World w = one_disk_on_floor(def);
  w.set_fix(1, kFixVy);
  w.set_servo(1, ServoDef{1, -1.0, 1e-3, 0.01});
  try {
    w.freeze(std::vector<int>{1});
    FAIL() << "a body with a servo was frozen";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("body 1 is driven by a servo"), std::string::npos) << e.what();
  }
  EXPECT_EQ(w.body_fix(1), kFixVy);  // nothing changed
  w.clear_servo(1);
  w.freeze(std::vector<int>{1});
  EXPECT_TRUE(w.body_fix(1) & kFrozen);
}

TEST(World, StepAboveTheCriticalOneIsRefusedWithBothNumbers) {
  WorldDef def;
  def.xmin = def.ymin = -0.02;
  def.xmax = def.ymax = 0.02;
  def.dt_safety = 1.5;
  World w = one_disk_on_floor(def);
  try {
    w.prepare();
    FAIL() << "a safety of 1.5 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1.5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("critical step"), std::string::npos) << e.what();
  }
  // The 0.25 mm disk (m = 2770 pi r^2 = 5.439e-4 kg/m): its spin against the tangential
  // spring, sqrt(I / (ks r^2)) = sqrt(m / (2 ks)), is faster than sqrt(m / kn); the lagged
  // dashpot at zeta = 0.7 narrows it by sqrt(1 + 0.49) - 0.7.
  const double crit = (std::sqrt(1.49) - 0.7) * std::sqrt(2770 * M_PI * 0.25e-3 * 0.25e-3 / (2 * 5e7));
  def.dt_safety = 0.2;
  def.dt = 1.5 * crit;
  World explicit_dt = one_disk_on_floor(def);
  EXPECT_NEAR(explicit_dt.critical_dt(), crit, 1e-12 * crit);
  EXPECT_THROW(explicit_dt.step(), std::invalid_argument);
}

TEST(World, ForcedUnstableStepIsStoppedByTheEnergyGuard) {
  // A small heap with the Table 2 dashpots (zeta 0.7) at 2.5 sqrt(m/k), about 7 times the
  // critical step: velocity Verlet is unstable for the stiffest mode, and the energy guard
  // must stop the run with a reason, not a NaN, even though the dashpots dissipate.
  MaterialDef g = scenes::table2_material();
  MaterialTable m;
  m.add(g);
  g.boundary = true;
  m.add(g);
  WorldDef def;
  def.xmin = def.ymin = -0.02;
  def.xmax = def.ymax = 0.02;
  def.dt = 2.5 * std::sqrt(2770 * M_PI * 0.5e-3 * 0.5e-3 / 5e7);
  def.allow_unstable_dt = true;
  World w(def, m);
  w.add_wall(-0.01, 0, 0.01, 0, 1);
  for (int k = 0; k < 10; ++k) {
    BodyDef d;
    d.disks.push_back({(k % 5) * 1.0e-3, 0.5e-3 + (k / 5) * 1.0e-3, 0.5e-3, 0});
    w.add_body(d);
  }
  const Status s = w.run(200000);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.reason, StopReason::energy_growth) << s.message;
  EXPECT_NE(s.message.find("unstable"), std::string::npos) << s.message;
  // Stopped means stopped: further steps return the same status.
  EXPECT_EQ(w.step().reason, StopReason::energy_growth);
}

TEST(World, GuardsStopWithAReason) {
  WorldDef def;
  def.xmin = def.ymin = -0.02;
  def.xmax = def.ymax = 0.02;
  {
    World w = one_disk_on_floor(def);
    w.set_velocity(1, 50.0, 0, 0);  // leaves the domain in 0.4 ms
    const Status s = w.run(100000);
    EXPECT_EQ(s.reason, StopReason::left_domain) << s.message;
    EXPECT_NE(s.message.find("left the domain"), std::string::npos);
  }
  {
    World w = one_disk_on_floor(def);
    w.set_velocity(1, 0, -400.0, 0);  // hits the floor hard enough to overlap > half its radius
    const Status s = w.run(100000);
    EXPECT_EQ(s.reason, StopReason::overlap) << s.message;
  }
  {
    World w = one_disk_on_floor(def);
    BodyDef feather;  // so light that a large force overflows its velocity
    feather.disks.push_back({0, 0.01, 0.25e-3, 0});
    feather.mass = 1e-300;
    feather.inertia = 1e-300;
    const int b = w.add_body(feather);
    w.set_body_force(b, 1e300, 0);
    const Status s = w.run(10);
    EXPECT_EQ(s.reason, StopReason::non_finite) << s.message;
  }
  EXPECT_THROW(one_disk_on_floor(def).set_velocity(1, NAN, 0, 0), std::invalid_argument);
}

World settling_heap(double safety) {
  World w(WorldDef{.xmin = -0.01, .ymin = -0.01, .xmax = 0.03, .ymax = 0.05, .dt_safety = safety}, grain_and_wall());
  w.add_wall(0, 0, 0.02, 0, 1);
  w.add_wall(0, 0, 0, 0.04, 1);
  w.add_wall(0.02, 0, 0.02, 0.04, 1);
  Random rng(3);
  for (int k = 0; k < 200; ++k) {
    BodyDef d;
    d.disks.push_back({0.001 + (k % 10) * 2e-3, 0.001 + (k / 10) * 1.8e-3, rng.uniform(0.4e-3, 0.8e-3), 0});
    if (k % 3 == 0) d.disks.push_back({d.disks[0].x + 0.3e-3, d.disks[0].y, 0.4e-3, 0});
    d.vx = rng.uniform(-0.1, 0.1);
    w.add_body(d);
  }
  return w;
}

TEST(World, EnergyBalanceClosesToFirstOrderInTheStep) {
  // Dissipation is evaluated with the half-step velocities the forces see, which is first
  // order in omega dt: at safety 0.2 it closes within 10 %, and halving the step halves the
  // residual.
  const auto relative_residual = [](double safety) {
    World w = settling_heap(safety);
    EXPECT_TRUE(w.run(static_cast<std::int64_t>(30000 * 0.2 / safety)).ok()) << w.status().message;
    const Energy& e = w.energy();
    EXPECT_GT(e.dissipated_damping, 0);
    EXPECT_GT(e.dissipated_friction, 0);
    return w.energy_residual() / (e.dissipated_damping + e.dissipated_friction);
  };
  const double coarse = relative_residual(0.2), fine = relative_residual(0.1);
  EXPECT_LT(std::fabs(coarse), 0.1);
  EXPECT_GT(std::fabs(fine / coarse), 0.3);
  EXPECT_LT(std::fabs(fine / coarse), 0.7);
}

// A hexagonal lattice of 400 equal disks pressed together by 2 um inside four walls: every
// disk has six contacts, the stiffest case for the lagged dashpot. At the default safety it
// must come to rest, not chatter.
TEST(World, ConfinedLatticeComesToRestAtTheDefaultStep) {
  World w(WorldDef{.xmin = -0.01, .ymin = -0.01, .xmax = 0.03, .ymax = 0.03, .gy = 0}, grain_and_wall(0.3));
  const double r = 0.5e-3, pitch = 2 * r - 2e-6;
  const int n = 20;
  for (int row = 0; row < n; ++row)
    for (int k = 0; k < n; ++k) {
      BodyDef d;
      d.disks.push_back({r + k * pitch + (row % 2) * 0.5 * pitch, r + row * pitch * std::sqrt(3.0) / 2, r, 0});
      w.add_body(d);
    }
  const double top = r + (n - 1) * pitch * std::sqrt(3.0) / 2 + r - 2e-6, right = r + (n - 0.5) * pitch + r - 2e-6;
  w.add_wall(2e-6, 0, 2e-6, top, 1);
  w.add_wall(right, 0, right, top, 1);
  w.add_wall(0, 2e-6, right, 2e-6, 1);
  w.add_wall(0, top, right, top, 1);
  ASSERT_TRUE(w.run(30000).ok()) << w.status().message;
  const double ke = w.energy().kinetic_translational + w.energy().kinetic_rotational;
  EXPECT_LT(ke, 1e-9 * w.energy().elastic) << "kinetic " << ke << " elastic " << w.energy().elastic;
  EXPECT_GE(w.energy().dissipated_friction, -1e-12);
}

TEST(World, GravityOnAPrescribedAxisDoesNoWork) {
  World w(WorldDef{}, grain_and_wall());
  BodyDef d;
  d.disks.push_back({0, 0.5, 0.01, 0});
  d.fix = kFixVy;
  d.vy = -0.1;
  w.add_body(d);
  ASSERT_TRUE(w.run(2000).ok()) << w.status().message;
  EXPECT_EQ(w.energy().work_input, 0.0);
  EXPECT_NEAR(w.body_vy()[0], -0.1, 0);
}

TEST(World, ScalingBodiesKeepsTheEnergyBalance) {
  World w(WorldDef{.gy = 0}, grain_and_wall());
  BodyDef d;
  d.disks.push_back({0, 0, 1e-3, 0});
  d.vx = 0.1;
  w.add_body(d);
  ASSERT_TRUE(w.run(10).ok());
  for (double f : {0.9, 1.2}) {
    w.scale_bodies(f);
    ASSERT_TRUE(w.run(10).ok());
    EXPECT_NEAR(w.energy_residual(), 0.0, 1e-15);
  }
}

// Two equal disks in a head-on collision: restitution, and the time they touch.
struct Collision {
  double restitution = 0, contact_time = 0, dt = 0;
};
Collision head_on(double inertia_scale) {
  World w(WorldDef{.gy = 0}, grain_and_wall());
  for (double x : {-1e-3, 1e-3}) {  // just touching: both runs meet at the same phase of their steps
    BodyDef d;
    d.disks.push_back({x, 0, 1e-3, 0});
    d.vx = x < 0 ? 0.05 : -0.05;
    w.add_body(d);
  }
  w.scale_inertia(inertia_scale, 0);
  Collision c;
  c.dt = w.dt();
  std::int64_t touching = 0;
  for (int k = 0; k < 200000 && (touching == 0 || w.counters().touching > 0); ++k) {
    EXPECT_TRUE(w.step().ok());
    if (w.counters().touching > 0) ++touching;
  }
  c.contact_time = static_cast<double>(touching) * c.dt;
  c.restitution = (w.body_vx()[1] - w.body_vx()[0]) / 0.1;
  return c;
}

TEST(World, DensityScalingStretchesTimeByItsRootAndKeepsTheRestitution) {
  // k, zeta and the approach speed fixed, the masses x 4: omega_n = sqrt(k / m) halves, so the
  // critical step and the contact time double, while the restitution, a function of zeta
  // alone for the linear spring-dashpot, does not change.
  const Collision one = head_on(1.0), four = head_on(4.0);
  EXPECT_NEAR(four.dt / one.dt, 2.0, 1e-12);
  EXPECT_NEAR(four.contact_time / one.contact_time, 2.0, 2 * one.dt / one.contact_time);
  EXPECT_NEAR(four.restitution, one.restitution, 1e-6);
  EXPECT_GT(one.restitution, 0.05);
  EXPECT_LT(one.restitution, 0.5);
  // With gravity divided by the same factor a disk rests on the floor at the same overlap: its
  // weight is unchanged.
  WorldDef def;
  def.gy = -9.81;
  World a = one_disk_on_floor(def), b = one_disk_on_floor(def);
  b.scale_inertia(4.0, 1);
  b.set_gravity(0, -9.81 / 4);
  ASSERT_TRUE(a.run(40000).ok());
  ASSERT_TRUE(b.run(40000).ok());
  EXPECT_NEAR(b.body_y()[1], a.body_y()[1], 1e-9 * 0.25e-3);
  EXPECT_NEAR(b.energy_residual(), 0.0, 1e-12);
}

TEST(World, MeanOverlapIsTheAverageOverTouchingContacts) {
  // Three disks of radius 1 mm in a row, the outer pairs overlapping by 1 % and 3 % of a
  // radius: the mean overlap ratio is 2 %, the largest 3 %, less what the first step's push
  // opens, (k u / m) dt^2 / 2, about 0.5 % of each overlap at dt_safety 0.2.
  World w(WorldDef{.gy = 0}, grain_and_wall());
  const double r = 1e-3;
  for (double x : {-2 * r + 0.01 * r, 0.0, 2 * r - 0.03 * r}) {
    BodyDef d;
    d.disks.push_back({x, 0, r, 0});
    w.add_body(d);
  }
  ASSERT_TRUE(w.step().ok());
  EXPECT_EQ(w.counters().touching, 2);
  EXPECT_NEAR(w.counters().mean_overlap_ratio, 0.02, 0.01 * 0.02);
  EXPECT_NEAR(w.counters().max_overlap_ratio, 0.03, 0.01 * 0.03);
  EXPECT_LT(w.counters().max_overlap_ratio, 0.03);
}

TEST(World, ClumpMassComesFromTheUnion) {
  World w(WorldDef{}, grain_and_wall());
  BodyDef d;
  d.disks = {{0, 0, 1e-3, 0}, {1e-3, 0, 1e-3, 0}};
  const int b = w.add_body(d);
  // Two unit disks at distance r: union = 2 pi r^2 - lens, lens = 2 r^2 acos(1/2) - r^2 sqrt(3)/2.
  const double r = 1e-3, lens = 2 * r * r * std::acos(0.5) - 0.5 * r * r * std::sqrt(3.0);
  EXPECT_NEAR(w.body_mass()[b], 2770 * (2 * M_PI * r * r - lens), 1e-12 * 2770 * M_PI * r * r);
  EXPECT_NEAR(w.body_x()[b], 0.5e-3, 1e-15);
}

TEST(World, KinematicAxesFollowThePrescription) {
  // x and spin prescribed, y free under gravity: the wheel's way of moving.
  World w(WorldDef{.gy = -1.63}, grain_and_wall());
  BodyDef d;
  d.disks.push_back({0, 0.5, 0.01, 0});
  d.fix = kFixVx | kFixOmega;
  d.vx = 0.02;
  d.omega = -0.5;
  const int b = w.add_body(d);
  w.set_velocity(b, 0.02, 0, -0.5);
  ASSERT_TRUE(w.run(1000).ok());
  EXPECT_DOUBLE_EQ(w.body_vx()[b], 0.02);
  EXPECT_DOUBLE_EQ(w.body_omega()[b], -0.5);
  EXPECT_NEAR(w.body_vy()[b], -1.63 * w.time(), 1e-12);
  EXPECT_NEAR(w.body_x()[b], 0.02 * w.time(), 1e-12);
}

TEST(World, ServoWallHoldsItsTargetForce) {
  // A heavy disk resting on a floor is pressed by a servo-controlled lid with 5 N/m.
  World w(WorldDef{.xmin = -0.01, .ymin = -0.01, .xmax = 0.01, .ymax = 0.01, .gy = 0}, grain_and_wall());
  w.add_wall(-0.005, 0, 0.005, 0, 1);
  const int lid = w.add_wall(-0.005, 2.005e-3, 0.005, 2.005e-3, 1);
  BodyDef d;
  d.disks.push_back({0, 1e-3, 1e-3, 0});
  w.add_body(d);
  // The grain pushes the lid up (+y); it must come down while it feels less than the target.
  // Loop gain |gain| c_n = 0.2 per step (c_n = 923 kg/s/m for this disk) keeps the servo stable.
  w.set_servo(lid, ServoDef{.axis = 1, .target = 5.0, .gain = -2e-4, .max_speed = 0.05});
  ASSERT_TRUE(w.run(40000).ok()) << w.status().message;
  EXPECT_NEAR(w.body_fy()[lid], 5.0, 0.01);
}

// Where a world's disks are, and how far the one that moved most has gone since, in units of
// the smallest radius.
struct Placement {
  std::vector<double> x, y;
  double rmin = 0;
};
Placement placement(const World& w) {
  Placement p;
  p.rmin = std::numeric_limits<double>::infinity();
  for (int e = 0; e < w.element_count(); ++e) {
    p.x.push_back(w.element_x()[e]);
    p.y.push_back(w.element_y()[e]);
    p.rmin = std::min(p.rmin, w.element_r()[e]);
  }
  return p;
}
double largest_move(const Placement& p, const World& w) {
  double d = 0;
  for (std::size_t e = 0; e < p.x.size(); ++e) d = std::max(d, std::hypot(w.element_x()[e] - p.x[e], w.element_y()[e] - p.y[e]));
  return d / p.rmin;
}

// The benchmark's disk bed is at rest when it is handed over, with the overlaps its weight
// makes and no more (a bed grown by radius expansion kept overlaps of a few per cent of a
// radius, and expanded through every run on it), and it stays put while it runs.
TEST(DenseBed, DisksAreSettledAndStayPut) {
  scenes::DenseBedSpec spec;
  spec.elements = 2000;
  World w = scenes::make_dense_bed(spec);
  ASSERT_EQ(w.element_count(), 2000);
  EXPECT_LT(scenes::kinetic_ratio(w), 1e-4);
  EXPECT_LT(scenes::unbalanced_force_ratio(w), 1e-2);
  // Weight alone: a column of ~25 grains of 3.8 g/m on kn = 5e7 N/m overlaps ~2e-8 m at its
  // foot, 1e-4 of the smallest radius; 1e-3 leaves room for force chains. (Measured: largest
  // 1.8e-4, mean 1.6e-5, 1.76 contacts per disk.)
  const double touching = static_cast<double>(w.counters().touching) / w.element_count();
  EXPECT_GT(touching, 1.5);  // a contact network (a settled bed of disks: 1.75)
  EXPECT_LT(w.counters().max_overlap_ratio, 1e-3);
  const Placement before = placement(w);
  w.keep_contact_forces(false);  // as a wheel drive runs
  ASSERT_TRUE(w.run(5000).ok());
  EXPECT_NEAR(static_cast<double>(w.counters().touching) / w.element_count(), touching, 0.02 * touching);
  // In the old bed some disk moved a fifth of the smallest radius every 66 steps (half the
  // skin of the time: it rebuilt every 66 steps). Measured here: 0.18 over the 5,000.
  EXPECT_LT(largest_move(before, w), 0.5) << "of the smallest radius";
  EXPECT_LT(scenes::kinetic_ratio(w), 1e-3);
  // Issue 9's memory budget, with the contact list and its history: 300 bytes per element.
  // The old list of a rebuild is released after its history is merged, the cell grid after
  // the rebuild, and no contact's force is kept: each is added into its bodies as it comes.
  // Measured here: 280 before each body's force became a 32-byte record (8 bytes more each).
  const double bytes = static_cast<double>(w.memory_bytes()) / w.element_count();
  EXPECT_LT(bytes, 300);
  // Kept on request, the contacts' forces come back from the next step.
  EXPECT_THROW(w.touching_contacts(), std::logic_error);
  w.keep_contact_forces(true);
  ASSERT_TRUE(w.run(1).ok());
  EXPECT_LT(scenes::unbalanced_force_ratio(w), 1e-2);
}

// The benchmark's clump bed (at_rest): the bed scene's procedure with one 3-disk template,
// settled to PAPER.md §2.1's criteria, so that it stays put while it is measured (the quick
// clump bed of the tests above keeps expanding from its growth overlaps).
TEST(DenseBed, ClumpsAtRestAreSettledAndStayPut) {
  scenes::DenseBedSpec spec;
  spec.elements = 450;
  spec.clumps = true;
  spec.at_rest = true;
  runner::TbbExecutor ex(2);
  World w = scenes::make_dense_bed(spec, &ex);
  // As many elements as the bin holds: near the count asked for (498 here).
  EXPECT_NEAR(w.element_count(), 450, 0.15 * 450);
  EXPECT_EQ(w.element_count(), 3 * (w.body_count() - 3));  // 3-disk clumps, three walls
  EXPECT_LT(scenes::kinetic_ratio(w), 1e-4);
  EXPECT_LT(scenes::unbalanced_force_ratio(w), 1e-2);
  const Placement before = placement(w);
  const double touching = static_cast<double>(w.counters().touching);
  ASSERT_TRUE(w.run(5000).ok()) << w.status().message;
  EXPECT_LT(largest_move(before, w), 0.5) << "of the smallest radius";  // measured: 0.10
  EXPECT_NEAR(static_cast<double>(w.counters().touching), touching, 0.03 * touching);
}

// A bed written out disk by disk and read back (what `bench --export-bed` and `--bed` do) is
// the same set of disks in the same clumps, whatever order the reader puts them in.
TEST(GivenBed, DisksAndClumpsSurviveTheRoundTrip) {
  scenes::DenseBedSpec spec;
  spec.elements = 300;
  spec.clumps = true;
  spec.growth_steps = 200;
  spec.settle_steps = 100;
  const World built = scenes::make_dense_bed(spec);
  const std::vector<scenes::GivenDisk> out = scenes::bed_disks(built);
  ASSERT_EQ(out.size(), 300u);
  scenes::GivenBedSpec given;
  const World w = scenes::bed_from_disks(out, given);
  EXPECT_EQ(w.element_count(), built.element_count());
  EXPECT_EQ(w.body_count(), built.body_count() - 1);  // three walls, not the dense bed's four (no lid)
  const auto as_set = [](const std::vector<scenes::GivenDisk>& d) {
    // Each disk with the set of its clump mates' positions: clumps, not their numbering.
    std::map<std::int64_t, std::set<std::pair<double, double>>> mates;
    for (const auto& x : d) mates[x.body].insert({x.x, x.y});
    std::set<std::tuple<double, double, double, std::set<std::pair<double, double>>>> s;
    for (const auto& x : d) s.insert({x.x, x.y, x.r, mates[x.body]});
    return s;
  };
  EXPECT_EQ(as_set(scenes::bed_disks(w)), as_set(out));
  // Bad disks are refused with their number.
  std::vector<scenes::GivenDisk> bad = out;
  bad[7].r = -1;
  try {
    (void)scenes::bed_from_disks(bad, given);
    ADD_FAILURE() << "a negative radius was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("disk 8"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dem
