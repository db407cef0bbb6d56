// The sine and cosine of a body's angle, in plain arithmetic: the same bits on every
// instruction set and in vector lanes (GCC vectorises a loop of these under `omp simd`,
// where it cannot vectorise a call to the C library's sin and cos).
//
// The angle is reduced to r in [-pi/4, pi/4] by k quarter turns, k = round(a 2/pi), with pi/2
// in three parts (Cody and Waite): the first two have 27 significant bits, so k times either
// is exact for |k| < 2^26, and a - k P1 is exact too (the two are within a factor of two).
// Then sin r and cos r are their Taylor series to r^17 and r^16; the first term left out is
// below 1e-19 on that interval. The result is within about one unit in the last place of the
// C library's (tests/dem/rotation_test.cpp measures it). The reduction holds for |a| up to
// kMaxReducedAngle (about 1e8 rad, a grain turning at 1,000 rad/s for a day); beyond it the
// callers reduce the angle exactly first (sin_cos_any).
//
// Every step below is one IEEE operation on doubles (the build keeps fused multiply-adds
// out), so the result does not depend on how many lanes compute it.
#pragma once

#include <cmath>

namespace dem {

inline constexpr double kMaxReducedAngle = 67108864.0 * 1.5707963267948966;  // 2^26 quarter turns, rad

struct SinCos {
  double s, c;
};

// |a| <= kMaxReducedAngle (or not a number: then both are not numbers).
[[gnu::always_inline]] inline SinCos sin_cos(double a) {
  constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
  constexpr double kP1 = 0x1.921fb54p+0;     // pi/2 to 27 bits
  constexpr double kP2 = 0x1.10b461p-30;     // the next 25 bits
  constexpr double kP3 = 0x1.a62633145c06ep-58;  // the rest, to 53 bits
  constexpr double kRound = 0x1.8p52;        // adding and taking it away rounds to an integer
  const double k = (a * kTwoOverPi + kRound) - kRound;
  const double r = ((a - k * kP1) - k * kP2) - k * kP3;
  // The quarter q = k mod 4, in doubles: k / 4 is exact, and so is its floor.
  const double k4 = k * 0.25;
  const double near = (k4 + kRound) - kRound;
  const double fl = near > k4 ? near - 1.0 : near;
  const double q = k - 4.0 * fl;  // 0, 1, 2 or 3
  const double z = r * r;
  const double ps =
      -1.0 / 6 +
      z * (1.0 / 120 +
           z * (-1.0 / 5040 +
                z * (1.0 / 362880 +
                     z * (-1.0 / 39916800 +
                          z * (1.0 / 6227020800 + z * (-1.0 / 1307674368000 + z * (1.0 / 355687428096000 +
                                                                                  z * (-1.0 / 121645100408832000))))))));
  const double pc =
      1.0 / 24 +
      z * (-1.0 / 720 +
           z * (1.0 / 40320 +
                z * (-1.0 / 3628800 +
                     z * (1.0 / 479001600 + z * (-1.0 / 87178291200 + z * (1.0 / 20922789888000))))));
  const double sr = r + r * (z * ps);
  const double cr = 1.0 - (0.5 * z - z * (z * pc));
  // sin(r + q pi/2) and cos(r + q pi/2): q = 1 is (cos r, -sin r), q = 2 (-sin r, -cos r),
  // q = 3 (-cos r, sin r).
  const bool odd = q == 1.0 || q == 3.0;
  const double s0 = odd ? cr : sr, c0 = odd ? sr : cr;
  return {q >= 2.0 ? -s0 : s0, (q == 1.0 || q == 2.0) ? -c0 : c0};
}

// Any angle: one beyond kMaxReducedAngle is first taken modulo the double nearest 2 pi, which
// std::remainder does exactly.
inline SinCos sin_cos_any(double a) {
  if (std::fabs(a) > kMaxReducedAngle) a = std::remainder(a, 6.283185307179586);
  return sin_cos(a);
}

}  // namespace dem
