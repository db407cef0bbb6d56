// The placement of bodies' elements (place_rotated): the same on every instruction set.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "dem/body_passes.hpp"
#include "dem/random.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

// Bodies of one to five elements (and a few of none) at random angles, some far beyond a turn,
// placed by every instruction set: the records are the same bits, each element sits at
// X + R(a) l as the scalar step has always computed it, and a single disk at its body's centre
// lands exactly on it.
TEST(Placement, ElementsGetTheSameBitsOnEveryInstructionSet) {
  Random rng(5);
  const std::size_t nb = 20000;  // 78 blocks of 256 bodies, each with its last group of elements
  std::vector<double> x(nb), y(nb), a(nb), vx(nb), vy(nb), w(nb), one(nb, 1.0);
  std::vector<std::uint8_t> fix(nb, 0);
  std::vector<std::uint32_t> first{0}, body;
  std::vector<double> lx, ly;
  for (std::size_t b = 0; b < nb; ++b) {
    x[b] = rng.uniform() - 0.5, y[b] = rng.uniform(), vx[b] = rng.uniform(), vy[b] = rng.uniform(), w[b] = rng.uniform();
    a[b] = (rng.uniform() - 0.5) * (b % 3 == 0 ? 1e4 : 7.0);
    // Single centred disks at a zero coordinate, at angles whose cosine (and sine) is negative:
    // X + c 0 - s 0 is then not always X, and the placement must keep what it gives.
    if (b == 20) x[b] = -0.0, a[b] = 2.5;
    if (b == 40) y[b] = -0.0, a[b] = -2.5;
    if (b == 60) x[b] = 0.0, a[b] = -2.5;
    // Now and then one or two bodies of capsules only, with no element: the elements around
    // them do not belong to bodies in a row.
    const int n = b % 97 == 11 || b % 97 == 12 ? 0 : 1 + static_cast<int>(b % 5);
    for (int k = 0; k < n; ++k) {
      const bool centred = n == 1 && b % 2 == 0;
      lx.push_back(centred ? 0.0 : (rng.uniform() - 0.5) * 2e-3);
      ly.push_back(centred ? 0.0 : (rng.uniform() - 0.5) * 2e-3);
      body.push_back(static_cast<std::uint32_t>(b));
    }
    first.push_back(static_cast<std::uint32_t>(body.size()));
  }
  const std::size_t ne = body.size();
  std::vector<double> xref(ne), yref(ne);
  for (std::size_t e = 0; e < ne; ++e) xref[e] = x[body[e]] + 1e-4 * rng.uniform(), yref[e] = y[body[e]];
  std::vector<ForceRecord> force(nb);
  const BodyArrays B{x.data(),   y.data(),   a.data(),   vx.data(), vy.data(), w.data(),  force.data(), one.data(),
                     one.data(), one.data(), one.data(), nullptr,   nullptr,   fix.data(), nullptr};
  const ElementLayout L{first.data(), body.data(), lx.data(), ly.data(), xref.data(), yref.data()};
  const Domain box{-0.45, 0.45, 0.0, 2.0};  // some bodies lie outside

  std::vector<DiskRecord> reference;
  PlaceCheck ref_check;
  int compared = 0;
  for (const KernelIsa isa : {KernelIsa::scalar, KernelIsa::avx2, KernelIsa::avx512}) {
    if (!kernel_isa_supported(isa)) continue;
    set_kernel_isa(isa);
    std::vector<DiskRecord> disk(ne);
    for (std::size_t e = 0; e < ne; ++e) disk[e].r = 1e-3 + e * 1e-9;
    // Bodies [3, nb - 2): the chunk need not start at a block of the arrays.
    const PlaceCheck c = place_rotated(B, disk.data(), 3, nb - 2, L, box);
    if (isa == KernelIsa::scalar) {
      reference = disk, ref_check = c;
      EXPECT_TRUE(c.any_out);
      for (std::size_t e = first[3]; e < first[nb - 2]; ++e) {
        const std::size_t b = body[e];
        const double s = std::sin(a[b]), co = std::cos(a[b]);
        // Bit for bit: == would take -0.0 for 0.0.
        EXPECT_EQ(std::bit_cast<std::uint64_t>(disk[e].x), std::bit_cast<std::uint64_t>(x[b] + co * lx[e] - s * ly[e])) << e;
        EXPECT_EQ(std::bit_cast<std::uint64_t>(disk[e].y), std::bit_cast<std::uint64_t>(y[b] + s * lx[e] + co * ly[e])) << e;
        if (lx[e] == 0.0 && ly[e] == 0.0) {
          EXPECT_TRUE(disk[e].x == x[b] && disk[e].y == y[b]) << e;
        }
        EXPECT_EQ(disk[e].r, 1e-3 + e * 1e-9);  // the radius is not written
        EXPECT_TRUE(disk[e].bx == x[b] && disk[e].by == y[b] && disk[e].vx == vx[b] && disk[e].vy == vy[b] &&
                    disk[e].w == w[b]);
      }
    } else {
      EXPECT_EQ(std::memcmp(disk.data(), reference.data(), ne * sizeof(DiskRecord)), 0)
          << "instruction set " << static_cast<int>(isa);
      EXPECT_EQ(c.max_disp2, ref_check.max_disp2);
      EXPECT_EQ(c.any_out, ref_check.any_out);
    }
    ++compared;
  }
  set_kernel_isa(KernelIsa::automatic);
  EXPECT_GE(compared, 1);
}

}  // namespace
}  // namespace dem
