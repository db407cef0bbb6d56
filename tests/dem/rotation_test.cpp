// The bodies' rotations (rotation.hpp) and the placement of their elements (place_rotated).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "dem/body_passes.hpp"
#include "dem/random.hpp"
#include "dem/rotation.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

// Within about one unit in the last place of the C library's sine and cosine (whose own
// error is below one): 2^-52 absolute on values of magnitude up to 1. The reduction of a
// large angle is exact to the last bits of pi/2 carried, so the bound holds across the range.
TEST(Rotation, SineAndCosineAgreeWithTheLibraryToAUnitInTheLastPlace) {
  Random rng(11);
  const double ulp1 = std::ldexp(1.0, -52);
  double worst = 0;
  const auto check = [&](double a) {
    const SinCos r = sin_cos(a);
    worst = std::max({worst, std::fabs(r.s - std::sin(a)), std::fabs(r.c - std::cos(a))});
  };
  for (int k = 0; k < 200000; ++k) check(-10 + 20 * rng.uniform());
  for (int k = 0; k < 200000; ++k) check((rng.uniform() - 0.5) * 2 * kMaxReducedAngle);
  // Near the quarter turns, where the reduced angle is smallest and a wrong quadrant shows.
  for (int k = -2000; k <= 2000; ++k) {
    const double a = k * (M_PI / 4);
    check(a), check(std::nextafter(a, 1e300)), check(std::nextafter(a, -1e300));
  }
  EXPECT_LE(worst, ulp1);
  // Exact where the answer is exact.
  EXPECT_EQ(sin_cos(0.0).s, 0.0);
  EXPECT_EQ(sin_cos(0.0).c, 1.0);
  EXPECT_EQ(sin_cos(1e-200).s, 1e-200);  // sin a = a to the last bit below about 1e-8
  EXPECT_EQ(sin_cos(1e-200).c, 1.0);
  EXPECT_TRUE(std::isnan(sin_cos(NAN).s) && std::isnan(sin_cos(NAN).c));
  // Beyond the plain reduction's range the angle is first taken modulo 2 pi.
  const double big = 3.5 * kMaxReducedAngle;
  EXPECT_NEAR(sin_cos_any(big).s, std::sin(big), 1e-7);  // the double nearest 2 pi is 2.4e-16 short
  EXPECT_NEAR(sin_cos_any(big).c, std::cos(big), 1e-7);
}

// Bodies of one to five elements at random angles, some far beyond a turn and a few beyond
// the plain reduction's range, placed by every instruction set: the records are the same
// bits, each element sits at X + R(a) l to rounding, and a single disk at its body's centre
// lands exactly on it.
TEST(Rotation, PlacingElementsGivesTheSameBitsOnEveryInstructionSet) {
  Random rng(5);
  const std::size_t nb = 20000;  // 78 blocks of 256 bodies, each with its last group of elements
  std::vector<double> x(nb), y(nb), a(nb), vx(nb), vy(nb), w(nb), zero(nb, 0.0), one(nb, 1.0);
  std::vector<std::uint8_t> fix(nb, 0);
  std::vector<std::uint32_t> first{0}, body;
  std::vector<double> lx, ly;
  for (std::size_t b = 0; b < nb; ++b) {
    x[b] = rng.uniform() - 0.5, y[b] = rng.uniform(), vx[b] = rng.uniform(), vy[b] = rng.uniform(), w[b] = rng.uniform();
    a[b] = b % 50 == 7 ? 2.5 * kMaxReducedAngle : (rng.uniform() - 0.5) * (b % 3 == 0 ? 1e4 : 7.0);
    const int n = 1 + static_cast<int>(b % 5);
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
  const BodyArrays B{x.data(),    y.data(),    a.data(),    vx.data(),   vy.data(),   w.data(),  zero.data(), zero.data(),
                     zero.data(), one.data(),  one.data(),  one.data(),  one.data(),  nullptr,   nullptr,     fix.data(),
                     nullptr};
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
        const double tol = 1e-15 + 3e-16 * std::fabs(x[b]);
        EXPECT_NEAR(disk[e].x, x[b] + co * lx[e] - s * ly[e], std::fabs(a[b]) > kMaxReducedAngle ? 1e-9 : tol) << e;
        EXPECT_NEAR(disk[e].y, y[b] + s * lx[e] + co * ly[e], std::fabs(a[b]) > kMaxReducedAngle ? 1e-9 : tol) << e;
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
