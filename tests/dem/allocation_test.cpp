// The step allocates nothing once a world has run, on one thread or on several, except for a
// neighbour rebuild's scratch. This binary replaces the global operator new to count every
// allocation (it is built without the sanitizers, which replace it themselves).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

#include "dem/random.hpp"
#include "dem/scenes/validation.hpp"
#include "dem/world.hpp"
#include "runner/tbb_executor.hpp"

namespace {
std::atomic<std::int64_t> g_allocations{0};

void* counted(std::size_t n, std::size_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = align > alignof(std::max_align_t) ? std::aligned_alloc(align, (n + align - 1) / align * align)
                                              : std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return counted(n, 0); }
void* operator new[](std::size_t n) { return counted(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace dem {
namespace {

// 3,000 disks and 200 two-disk clumps packed a little too tight in a box, so that they spring
// apart, and a blade turning into them: contacts that open and close, rebuilds every few dozen
// steps, disk-disk and disk-capsule pairs, centred and rotated placement.
World crowded_box() {
  WorldDef def;
  def.xmin = -0.06, def.xmax = 0.06, def.ymin = -0.01, def.ymax = 0.3;
  MaterialTable m;
  MaterialDef g = scenes::table2_material();
  m.add(g);
  g.boundary = true;
  m.add(g);
  World w(def, m);
  Random rng(11);
  for (int k = 0; k < 3200; ++k) {
    BodyDef d;
    const double x = -0.055 + 1.95e-3 * (k % 50), y = 1.2e-3 + 1.95e-3 * (k / 50), r = 1e-3 * (0.9 + 0.1 * rng.uniform());
    d.disks.push_back({x, y, k < 3000 ? r : 0.6 * r, 0});
    if (k >= 3000) d.disks.push_back({x + 0.3 * r, y, 0.6 * r, 0});
    d.vx = 0.4 * (rng.uniform() - 0.5), d.vy = -0.3;
    w.add_body(d);
  }
  BodyDef blade;
  blade.capsules.push_back({-0.02, 0.128, 0.02, 0.128, 1e-3, 1});  // just above the top row, ploughing in
  blade.mass = 1, blade.inertia = 1, blade.cx = 0, blade.cy = 0.128, blade.vy = -1.0, blade.omega = 20;
  blade.fix = kFixAll;
  w.add_body(blade);
  w.add_wall(def.xmin + 1e-3, 0.0, def.xmax - 1e-3, 0.0, 1);
  w.add_wall(def.xmin + 1e-3, 0.0, def.xmin + 1e-3, 0.25, 1);
  w.add_wall(def.xmax - 1e-3, 0.0, def.xmax - 1e-3, 0.25, 1);
  return w;
}

// Steps between rebuilds allocate nothing. A rebuild allocates its scratch (the grid, the
// candidate rows, the old list kept for the history merge) and frees it again, so that it
// does not count against the memory per element: a bounded number of blocks, not one per
// contact.
void expect_no_allocation(World& w) {
  // Warm up: the first steps size the contact list and the buffers.
  ASSERT_TRUE(w.run(3000).ok()) << w.status().message;
  std::int64_t in_steps = 0, in_rebuilds = 0, rebuilds = 0, most = 0;
  for (int k = 0; k < 3000; ++k) {
    const std::int64_t r0 = w.counters().rebuilds, a0 = g_allocations.load();
    ASSERT_TRUE(w.step().ok()) << w.status().message;
    const std::int64_t a = g_allocations.load() - a0;
    if (w.counters().rebuilds == r0) {
      in_steps += a;
    } else {
      in_rebuilds += a, ++rebuilds, most = std::max(most, a);
    }
  }
  ASSERT_GT(rebuilds, 20);  // the stretch measured has rebuilds in it
  ASSERT_GT(w.counters().touching, 200);
  EXPECT_EQ(in_steps, 0) << "allocations in " << 3000 - rebuilds << " steps without a rebuild";
  EXPECT_LE(most, 24) << "allocations in one rebuild (" << in_rebuilds << " in " << rebuilds << ")";
}

TEST(Step, AllocatesNothingBetweenRebuildsOnOneThread) {
  World w = crowded_box();
  expect_no_allocation(w);
}

TEST(Step, AllocatesNothingBetweenRebuildsOnTwoThreads) {
  World w = crowded_box();
  runner::TbbExecutor ex(2);
  w.set_executor(&ex);
  expect_no_allocation(w);
}

}  // namespace
}  // namespace dem
