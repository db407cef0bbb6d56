// Tests for union-of-disks / union-of-spheres mass properties against closed forms and against
// independent integrations (x-sweeps of the union, solids of revolution, slicing across the plane).
#include "dem/mass_properties.hpp"
#include "dem/quadrature.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using dem::AreaMoments;
using dem::Disk;
using dem::MassModel;
using dem::MassProperties;
using dem::union_area_moments;
using dem::union_mass_properties;

constexpr double kPi = std::numbers::pi;
constexpr double kRho = 2650.0;  // kg/m^3

double rel(double actual, double expected) { return std::abs(actual - expected) / std::abs(expected); }

// The reference integrations below use the engine's Gauss-Legendre rule, checked here on
// its own: n points integrate polynomials up to degree 2n - 1 exactly.
std::vector<std::pair<double, double>> gl_rule(int n) { return dem::gauss_legendre(n); }

TEST(GaussLegendre, IntegratesPolynomialsOfDegree2nMinus1Exactly) {
  for (int n : {4, 7, 16, 40}) {
    const auto rule = gl_rule(n);
    for (int p = 0; p <= 2 * n - 1; ++p) {
      double sum = 0;
      for (const auto& [x, w] : rule) sum += w * std::pow(x, p);
      const double exact = p % 2 ? 0.0 : 2.0 / (p + 1);
      EXPECT_NEAR(sum, exact, 1e-13) << "n " << n << " degree " << p;
    }
  }
}

using Moments = std::array<double, 4>;  // ∫ 1, ∫ x, ∫ y, ∫ (x^2 + y^2) over the region

AreaMoments centred(const Moments& m) {
  const double cx = m[1] / m[0], cy = m[2] / m[0];
  return {m[0], cx, cy, m[3] - m[0] * (cx * cx + cy * cy)};
}

// Independent 2D reference: at each x the union is a union of vertical chords
// [y_i - h_i, y_i + h_i], integrated in y in closed form. Over x: composite Gauss–Legendre with
// breaks at every chord end and every circle–circle intersection (where the chord union changes
// shape); x = a + (b - a)(1 - cos(pi u))/2 per panel absorbs the sqrt(r - |x - x_i|) ends.
AreaMoments sweep(const std::vector<Disk>& disks) {
  std::vector<double> xs;
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const Disk& a = disks[i];
    xs.push_back(a.x - a.r);
    xs.push_back(a.x + a.r);
    for (std::size_t j = i + 1; j < disks.size(); ++j) {
      const Disk& b = disks[j];
      const double dx = b.x - a.x, dy = b.y - a.y, d = std::hypot(dx, dy);
      if (d >= a.r + b.r || d <= std::abs(a.r - b.r)) continue;
      const double l = (d * d + a.r * a.r - b.r * b.r) / (2 * d), h = std::sqrt(a.r * a.r - l * l);
      xs.push_back(a.x + (l * dx - h * dy) / d);
      xs.push_back(a.x + (l * dx + h * dy) / d);
    }
  }
  std::sort(xs.begin(), xs.end());
  static const auto rule = gl_rule(40);
  Moments m{};
  std::vector<std::pair<double, double>> chords;
  for (std::size_t p = 0; p + 1 < xs.size(); ++p) {
    const double a = xs[p], b = xs[p + 1];
    if (b <= a) continue;
    for (const auto& [t, w] : rule) {
      const double u = 0.5 * (t + 1);
      const double x = a + (b - a) * 0.5 * (1 - std::cos(kPi * u));
      const double wx = 0.5 * w * (b - a) * 0.5 * kPi * std::sin(kPi * u);
      chords.clear();
      for (const Disk& d : disks) {
        const double h2 = d.r * d.r - (x - d.x) * (x - d.x);
        if (h2 > 0) chords.emplace_back(d.y - std::sqrt(h2), d.y + std::sqrt(h2));
      }
      std::sort(chords.begin(), chords.end());
      for (std::size_t k = 0; k < chords.size();) {
        double lo = chords[k].first, hi = chords[k].second;
        for (++k; k < chords.size() && chords[k].first <= hi; ++k) hi = std::max(hi, chords[k].second);
        m[0] += wx * (hi - lo);
        m[1] += wx * x * (hi - lo);
        m[2] += wx * (hi * hi - lo * lo) / 2;
        m[3] += wx * (x * x * (hi - lo) + (hi * hi * hi - lo * lo * lo) / 3);
      }
    }
  }
  return centred(m);
}

// Union of the two disks as A1 + A2 - lens, the lens split by the radical line into a segment
// of each circle: segment beyond a chord at distance s from the centre, alpha = acos(s/r):
// area r^2 (alpha - sin alpha cos alpha), first moment 2/3 r^3 sin^3 alpha along the axis.
AreaMoments two_disk_exact(const Disk& a, const Disk& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, d = std::hypot(dx, dy);
  const double x0 = (d * d + a.r * a.r - b.r * b.r) / (2 * d);
  const double al = std::acos(x0 / a.r), be = std::acos((d - x0) / b.r);
  const double s1 = a.r * a.r * (al - std::sin(al) * std::cos(al));
  const double s2 = b.r * b.r * (be - std::sin(be) * std::cos(be));
  const double g1 = 2.0 / 3 * std::pow(a.r * std::sin(al), 3), g2 = 2.0 / 3 * std::pow(b.r * std::sin(be), 3);
  const double lens = s1 + s2, u = (g1 + s2 * d - g2) / lens;  // lens centroid, along the axis from a
  const double a1 = kPi * a.r * a.r, a2 = kPi * b.r * b.r, area = a1 + a2 - lens;
  const double cx = (a1 * a.x + a2 * b.x - lens * (a.x + u * dx / d)) / area;
  const double cy = (a1 * a.y + a2 * b.y - lens * (a.y + u * dy / d)) / area;
  return {area, cx, cy, 0};
}

// Classic circle–circle lens area, as a second, formula-level check of the segment split.
double lens_area(double r1, double r2, double d) {
  return r1 * r1 * std::acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1)) +
         r2 * r2 * std::acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2)) -
         0.5 * std::sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2));
}

// Spheres with collinear centres make a solid of revolution about that line, radius
// R(s) with R^2 = max_i(r_i^2 - (s - s_i)^2): piecewise quadratic with breaks at the sphere ends
// and at each radical plane, so 4-point Gauss–Legendre per piece is exact. With s along the
// in-plane line: V = pi ∫R^2, ∫∫∫ s dV = pi ∫ s R^2, and about the normal to the plane through
// the origin I = ∫ (pi s^2 R^2 + pi R^4/4) ds (a disk's ∫∫ y^2 dA = pi R^4/4).
MassProperties collinear_exact(double ox, double oy, double phi, const std::vector<std::pair<double, double>>& sr) {
  std::vector<double> br;
  for (const auto& [s, r] : sr) {
    br.push_back(s - r);
    br.push_back(s + r);
    for (const auto& [s2, r2] : sr) {
      if (s2 != s) br.push_back((s2 * s2 - s * s + r * r - r2 * r2) / (2 * (s2 - s)));
    }
  }
  std::sort(br.begin(), br.end());
  static const auto rule = gl_rule(4);
  double v = 0, ms = 0, i0 = 0;
  for (std::size_t p = 0; p + 1 < br.size(); ++p) {
    const double half = 0.5 * (br[p + 1] - br[p]), mid = 0.5 * (br[p + 1] + br[p]);
    for (const auto& [t, w] : rule) {
      const double s = mid + half * t;
      double r2 = 0;
      for (const auto& [si, ri] : sr) r2 = std::max(r2, ri * ri - (s - si) * (s - si));
      v += w * half * kPi * r2;
      ms += w * half * kPi * s * r2;
      i0 += w * half * (kPi * s * s * r2 + kPi * r2 * r2 / 4);
    }
  }
  const double sc = ms / v;
  return {kRho * v, ox + sc * std::cos(phi), oy + sc * std::sin(phi), kRho * (i0 - v * sc * sc)};
}

// Adaptive Gauss–Legendre (7 points, halves until they agree to tol per leaf; a fixed tol, as
// a halving one would sink below rounding noise) of a vector integrand: it resolves the sqrt
// and ^{3/2} endpoint behaviour of the slice moments at the breaks it is given.
template <class F>
Moments adaptive(const F& f, double a, double b, double tol, int depth = 0) {
  static const auto rule = gl_rule(7);
  auto gl = [&](double lo, double hi) {
    Moments s{};
    for (const auto& [t, w] : rule) {
      const Moments v = f(0.5 * (lo + hi) + 0.5 * (hi - lo) * t);
      for (int k = 0; k < 4; ++k) s[k] += 0.5 * (hi - lo) * w * v[k];
    }
    return s;
  };
  const double m = 0.5 * (a + b);
  const Moments whole = gl(a, b), left = gl(a, m), right = gl(m, b);
  double err = 0;
  for (int k = 0; k < 4; ++k) err = std::max(err, std::abs(left[k] + right[k] - whole[k]));
  if (err < tol || depth > 30) return {left[0] + right[0], left[1] + right[1], left[2] + right[2], left[3] + right[3]};
  const Moments l = adaptive(f, a, m, tol, depth + 1), r = adaptive(f, m, b, tol, depth + 1);
  return {l[0] + r[0], l[1] + r[1], l[2] + r[2], l[3] + r[3]};
}

// Positions along x (or y) where a cross-slice x = const (or y = const) has a kink in its
// moments: the sphere ends, the extremes of each pair's intersection circle (centre m on the
// centre line, radius h, in the plane normal to the unit centre line e, so spread h |e_y| in x),
// and the triple points (the radical centre of three spheres, where it lies inside them).
std::vector<double> cross_events(const std::vector<Disk>& s, bool along_x) {
  std::vector<double> ev;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double ci = along_x ? s[i].x : s[i].y;
    ev.insert(ev.end(), {ci - s[i].r, ci + s[i].r});
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      const double ex = s[j].x - s[i].x, ey = s[j].y - s[i].y, d = std::hypot(ex, ey);
      if (d <= std::abs(s[i].r - s[j].r) || d >= s[i].r + s[j].r) continue;
      const double l = (d * d + s[i].r * s[i].r - s[j].r * s[j].r) / (2 * d), h = std::sqrt(s[i].r * s[i].r - l * l);
      const double m = ci + l * (along_x ? ex : ey) / d, spread = h * std::abs(along_x ? ey : ex) / d;
      ev.insert(ev.end(), {m - spread, m + spread});
      for (std::size_t k = j + 1; k < s.size(); ++k) {
        const double fx = s[k].x - s[i].x, fy = s[k].y - s[i].y, det = ex * fy - ey * fx;
        if (std::abs(det) < 1e-12) continue;
        const double bj = 0.5 * (d * d + s[i].r * s[i].r - s[j].r * s[j].r);
        const double bk = 0.5 * (fx * fx + fy * fy + s[i].r * s[i].r - s[k].r * s[k].r);
        const double qx = (bj * fy - bk * ey) / det, qy = (ex * bk - fx * bj) / det;
        if (qx * qx + qy * qy < s[i].r * s[i].r) ev.push_back(ci + (along_x ? qx : qy));
      }
    }
  }
  std::sort(ev.begin(), ev.end());
  return ev;
}

// Independent 3D reference for spheres centred in z = 0: slice across the plane, at fixed x
// (cross-section: disks in the (y, z) plane, through the 2D routine checked above against the
// sweep) for V, ∫x dV, ∫y dV and ∫x^2 dV; and at fixed y for ∫y^2 dV. Adaptive panels between
// the kinks, so that no thin protrusion can hide between the first nodes.
MassProperties sphere_by_cross_slices(const std::vector<Disk>& clump) {
  const double len = clump[0].r;  // work in units of len so that one absolute tolerance fits
  std::vector<Disk> spheres;
  for (const Disk& s : clump) spheres.push_back({s.x / len, s.y / len, s.r / len});
  auto slice = [&](double at, bool fixed_x) {
    std::vector<Disk> cut;
    for (const Disk& s : spheres) {
      const double off = fixed_x ? at - s.x : at - s.y;
      if (s.r * s.r - off * off > 0) cut.push_back({fixed_x ? s.y : s.x, 0, std::sqrt(s.r * s.r - off * off)});
    }
    if (cut.empty()) return AreaMoments{};
    return union_area_moments(cut);
  };
  auto integrate = [](const auto& f, const std::vector<double>& ev) {
    Moments sum{};
    for (std::size_t p = 0; p + 1 < ev.size(); ++p) {
      if (ev[p + 1] <= ev[p]) continue;
      const Moments m = adaptive(f, ev[p], ev[p + 1], 1e-14);
      for (int k = 0; k < 4; ++k) sum[k] += m[k];
    }
    return sum;
  };
  const Moments mx = integrate([&](double x) {
    const AreaMoments a = slice(x, true);
    return Moments{a.area, x * a.area, a.cx * a.area, x * x * a.area};
  }, cross_events(spheres, true));
  const Moments my = integrate([&](double y) {
    const AreaMoments a = slice(y, false);
    return Moments{a.area, 0, 0, y * y * a.area};
  }, cross_events(spheres, false));
  const double cx = mx[1] / mx[0], cy = mx[2] / mx[0];
  const double inertia = mx[3] + my[3] - mx[0] * (cx * cx + cy * cy);
  return {kRho * mx[0] * std::pow(len, 3), cx * len, cy * len, kRho * inertia * std::pow(len, 5)};
}

void expect_same(const AreaMoments& got, const AreaMoments& want, double tol, double size) {
  EXPECT_LE(rel(got.area, want.area), tol);
  EXPECT_LE(std::abs(got.cx - want.cx), tol * size);
  EXPECT_LE(std::abs(got.cy - want.cy), tol * size);
  EXPECT_LE(rel(got.polar, want.polar), tol);
}

void expect_same(const MassProperties& got, const MassProperties& want, double tol, double size) {
  EXPECT_LE(rel(got.mass, want.mass), tol);
  EXPECT_LE(std::abs(got.cx - want.cx), tol * size);
  EXPECT_LE(std::abs(got.cy - want.cy), tol * size);
  EXPECT_LE(rel(got.inertia, want.inertia), tol);
}

std::vector<Disk> transformed(const std::vector<Disk>& disks, double angle, double tx, double ty) {
  std::vector<Disk> out;
  for (const Disk& d : disks) {
    out.push_back({std::cos(angle) * d.x - std::sin(angle) * d.y + tx, std::sin(angle) * d.x + std::cos(angle) * d.y + ty, d.r});
  }
  return out;
}

// Centre disk plus two lobes that overlap it and each other (a triple-covered region).
const std::vector<Disk> kClump3 = {{0, 0, 1e-3}, {0.7e-3, 0.9e-3, 0.6e-3}, {-0.2e-3, 1.1e-3, 0.55e-3}};
// Six disks, one inside another and one duplicated, in a chain with a loop.
const std::vector<Disk> kClump6 = {{0, 0, 1.0},    {1.2, 0.3, 0.7},  {0.1, 0.2, 0.3},
                                   {1.2, 0.3, 0.7}, {0.6, 1.1, 0.65}, {-0.9, 0.4, 0.5}};

TEST(UnionAreaMoments, SingleDiskIsExact) {
  const double r = 3.7e-3;
  const std::vector<Disk> disks = {{1.5e-3, -2.0e-3, r}};
  const AreaMoments a = union_area_moments(disks);
  // Closed-form arc integrals: only rounding separates them from the exact values.
  EXPECT_LE(rel(a.area, kPi * r * r), 1e-12);
  EXPECT_LE(std::abs(a.cx - 1.5e-3), 1e-12 * r);
  EXPECT_LE(std::abs(a.cy + 2.0e-3), 1e-12 * r);
  EXPECT_LE(rel(a.polar, kPi * r * r * r * r / 2), 1e-12);

  const MassProperties d = union_mass_properties(disks, kRho, MassModel::disk);
  const double m2 = kRho * kPi * r * r;
  EXPECT_LE(rel(d.mass, m2), 1e-12);  // rho times the exact area above
  EXPECT_LE(rel(d.inertia, m2 * r * r / 2), 1e-12);

  const MassProperties s = union_mass_properties(disks, kRho, MassModel::sphere);
  const double m3 = kRho * 4.0 / 3 * kPi * r * r * r;
  // Requested accuracy of the height quadrature; for one sphere the integrands are polynomials.
  EXPECT_LE(rel(s.mass, m3), 1e-9);
  EXPECT_LE(rel(s.inertia, 0.4 * m3 * r * r), 1e-9);
  EXPECT_LE(std::abs(s.cx - 1.5e-3), 1e-12 * r);
  EXPECT_LE(std::abs(s.cy + 2.0e-3), 1e-12 * r);
}

TEST(UnionAreaMoments, TwoOverlappingDisksMatchLensAndSweep) {
  struct Case { double r1, r2, d; };
  const std::vector<Case> cases = {{1, 1, 0.05}, {1, 1, 0.5}, {1, 1, 1.0}, {1, 1, 1.5}, {1, 1, 1.999},
                                   {1, 0.4, 0.61}, {1, 0.4, 0.8}, {1, 0.4, 1.1}, {1, 0.4, 1.39},
                                   {0.3, 1, 0.75}, {0.3, 1, 1.2}};
  const double phi = 0.37;
  for (const Case& c : cases) {
    SCOPED_TRACE("r1=" + std::to_string(c.r1) + " r2=" + std::to_string(c.r2) + " d=" + std::to_string(c.d));
    const std::vector<Disk> disks = {{0.2, -0.1, c.r1}, {0.2 + c.d * std::cos(phi), -0.1 + c.d * std::sin(phi), c.r2}};
    const AreaMoments got = union_area_moments(disks);
    const AreaMoments exact = two_disk_exact(disks[0], disks[1]);
    const double union_area = kPi * (c.r1 * c.r1 + c.r2 * c.r2) - lens_area(c.r1, c.r2, c.d);
    // Both closed form; acos near tangency costs a few digits, hence 1e-10 rather than 1e-14.
    EXPECT_LE(rel(got.area, union_area), 1e-10);
    EXPECT_LE(rel(exact.area, union_area), 1e-10);
    EXPECT_LE(std::abs(got.cx - exact.cx), 1e-10);
    EXPECT_LE(std::abs(got.cy - exact.cy), 1e-10);
    // The sweep's mapped panels reach ~1e-15, ~3e-11 within 1e-3 of tangency: 1e-9.
    expect_same(got, sweep(disks), 1e-9, 1.0);
  }
}

TEST(UnionAreaMoments, ContainedAndDuplicateDisksAddNothing) {
  const std::vector<Disk> big = {{0.5, 0.5, 2.0}};
  const AreaMoments alone = union_area_moments(big);
  const std::vector<Disk> inner = {{0.5, 0.5, 2.0}, {1.0, 0.2, 0.7}};
  const std::vector<Disk> touching_inside = {{1.5, 0.5, 1.0}, {0.5, 0.5, 2.0}};  // internally tangent
  const std::vector<Disk> twice = {{0.5, 0.5, 2.0}, {0.5, 0.5, 2.0}, {0.5, 0.5, 2.0}};
  for (const auto* disks : {&inner, &touching_inside, &twice}) {
    // Same arcs as the lone disk, so agreement is to rounding.
    expect_same(union_area_moments(*disks), alone, 1e-13, 2.0);
    expect_same(union_mass_properties(*disks, kRho, MassModel::sphere),
                union_mass_properties(big, kRho, MassModel::sphere), 1e-12, 2.0);
  }
}

TEST(UnionAreaMoments, DisjointDisksAddWithParallelAxis) {
  const std::vector<Disk> disks = {{0, 0, 1.0}, {3.0, 1.0, 0.5}, {-1.0, 2.5, 0.8}};
  double a = 0, sx = 0, sy = 0, v = 0, vx = 0, vy = 0;
  for (const Disk& d : disks) {
    a += kPi * d.r * d.r, sx += kPi * d.r * d.r * d.x, sy += kPi * d.r * d.r * d.y;
    const double vi = 4.0 / 3 * kPi * d.r * d.r * d.r;
    v += vi, vx += vi * d.x, vy += vi * d.y;
  }
  const double cx = sx / a, cy = sy / a, scx = vx / v, scy = vy / v;
  double polar = 0, inertia = 0;
  for (const Disk& d : disks) {
    const double ai = kPi * d.r * d.r, vi = 4.0 / 3 * kPi * d.r * d.r * d.r;
    polar += ai * d.r * d.r / 2 + ai * ((d.x - cx) * (d.x - cx) + (d.y - cy) * (d.y - cy));
    inertia += kRho * vi * (0.4 * d.r * d.r + (d.x - scx) * (d.x - scx) + (d.y - scy) * (d.y - scy));
  }
  // Exact sums: rounding only (the sphere one through the polynomial height integrand).
  expect_same(union_area_moments(disks), AreaMoments{a, cx, cy, polar}, 1e-12, 1.0);
  expect_same(union_mass_properties(disks, kRho, MassModel::sphere), MassProperties{kRho * v, scx, scy, inertia}, 1e-12, 1.0);
  const MassProperties m = union_mass_properties(disks, kRho, MassModel::disk);
  EXPECT_LE(rel(m.mass, kRho * a), 1e-12);
  EXPECT_LE(rel(m.inertia, kRho * polar), 1e-12);
}

TEST(UnionAreaMoments, ClumpsMatchSweep) {
  // Sweep good to ~1e-14 here, against closed-form arcs: 1e-9 leaves margin.
  expect_same(union_area_moments(kClump3), sweep(kClump3), 1e-9, 1e-3);
  expect_same(union_area_moments(kClump6), sweep(kClump6), 1e-9, 1.0);
}

TEST(UnionAreaMoments, InvariantUnderRotationAndTranslation) {
  for (const auto* clump : {&kClump3, &kClump6}) {
    const double size = (*clump)[0].r, angle = 0.83, tx = 12.5 * size, ty = -7.25 * size;
    const std::vector<Disk> moved = transformed(*clump, angle, tx, ty);
    const AreaMoments a = union_area_moments(*clump), b = union_area_moments(moved);
    // Same geometry, other arcs' end angles and rounding only: 1e-12.
    EXPECT_LE(rel(b.area, a.area), 1e-12);
    EXPECT_LE(rel(b.polar, a.polar), 1e-12);
    EXPECT_LE(std::abs(b.cx - (std::cos(angle) * a.cx - std::sin(angle) * a.cy + tx)), 1e-12 * size);
    EXPECT_LE(std::abs(b.cy - (std::sin(angle) * a.cx + std::cos(angle) * a.cy + ty)), 1e-12 * size);
    const MassProperties s = union_mass_properties(*clump, kRho, MassModel::sphere);
    const MassProperties t = union_mass_properties(moved, kRho, MassModel::sphere);
    EXPECT_LE(rel(t.mass, s.mass), 1e-12);
    EXPECT_LE(rel(t.inertia, s.inertia), 1e-12);
  }
  // 1 mm disks 12 m from the origin: the centres themselves carry eps * 12 m ~ 3e-15 m, i.e.
  // ~3e-12 of the clump size, which bounds what any method can keep: 1e-10.
  const std::vector<Disk> far = transformed(kClump3, 0.0, 12.0, -7.0);
  const AreaMoments a = union_area_moments(kClump3), b = union_area_moments(far);
  EXPECT_LE(rel(b.area, a.area), 1e-10);
  EXPECT_LE(rel(b.polar, a.polar), 1e-10);
  EXPECT_LE(std::abs(b.cx - a.cx - 12.0), 1e-10 * 1e-3);
  const MassProperties s = union_mass_properties(kClump3, kRho, MassModel::sphere);
  const MassProperties t = union_mass_properties(far, kRho, MassModel::sphere);
  EXPECT_LE(rel(t.mass, s.mass), 1e-10);
  EXPECT_LE(rel(t.inertia, s.inertia), 1e-10);
}

TEST(SphereModel, TwoEqualSpheresMatchClosedFormVolume) {
  const double r = 2e-3;
  for (double d : {0.02 * r, 0.5 * r, r, 1.5 * r, 1.99 * r}) {
    SCOPED_TRACE("d/R=" + std::to_string(d / r));
    const std::vector<Disk> disks = {{0.1e-3, 0.3e-3, r}, {0.1e-3 + d * 0.6, 0.3e-3 + d * 0.8, r}};
    const MassProperties m = union_mass_properties(disks, kRho, MassModel::sphere);
    const double v = 2 * (4.0 / 3 * kPi * r * r * r) - kPi * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12;
    EXPECT_LE(rel(m.mass, kRho * v), 1e-6);  // requested tolerance; measured ~1e-15
    // Same solid about the same axis, by revolution about the centre line (exact pieces).
    expect_same(m, collinear_exact(0.1e-3, 0.3e-3, std::atan2(0.8, 0.6), {{0, r}, {d, r}}), 1e-10, r);
  }
}

TEST(SphereModel, CollinearSpheresMatchSolidOfRevolution) {
  const double phi = -1.1;
  auto at = [&](double s, double r) { return Disk{0.5 + s * std::cos(phi), -0.2 + s * std::sin(phi), r}; };
  const std::vector<std::vector<std::pair<double, double>>> cases = {
      {{0, 1.0}, {0.9, 0.45}}, {{0, 1.0}, {0.62, 0.4}}, {{0, 0.3}, {0.9, 1.0}},
      {{0, 1.0}, {1.3, 0.7}, {2.1, 0.5}}, {{0, 1.0}, {0.8, 0.6}, {1.2, 0.6}}};
  for (const auto& sr : cases) {
    std::vector<Disk> disks;
    for (const auto& [s, r] : sr) disks.push_back(at(s, r));
    // Revolution reference is exact; 1e-10 bounds the height quadrature near tangencies.
    expect_same(union_mass_properties(disks, kRho, MassModel::sphere), collinear_exact(0.5, -0.2, phi, sr), 1e-10, 1.0);
  }
}

TEST(SphereModel, ClumpsMatchCrossSlicing) {
  // The cross-slice reference reaches ~1e-15 here (~1e-11 on near-duplicate spheres): 1e-9.
  expect_same(union_mass_properties(kClump3, kRho, MassModel::sphere), sphere_by_cross_slices(kClump3), 1e-9, 1e-3);
  expect_same(union_mass_properties(kClump6, kRho, MassModel::sphere), sphere_by_cross_slices(kClump6), 1e-9, 1.0);
}

TEST(MassProperties, DiskModelScalesAreaMoments) {
  const AreaMoments a = union_area_moments(kClump3);
  const MassProperties m = union_mass_properties(kClump3, kRho, MassModel::disk);
  EXPECT_DOUBLE_EQ(m.mass, kRho * a.area);  // the same numbers times rho
  EXPECT_DOUBLE_EQ(m.inertia, kRho * a.polar);
  EXPECT_DOUBLE_EQ(m.cx, a.cx);
  EXPECT_DOUBLE_EQ(m.cy, a.cy);
}

void expect_invalid(const std::vector<Disk>& disks, double density, const std::vector<std::string>& words) {
  try {
    union_mass_properties(disks, density, MassModel::disk);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    for (const std::string& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
  }
}

TEST(MassProperties, InvalidInputThrows) {
  const double nan = std::nan(""), inf = INFINITY;
  const Disk ok{0, 0, 1e-3};
  EXPECT_THROW(union_area_moments(std::vector<Disk>{}), std::invalid_argument);
  expect_invalid({}, kRho, {"empty"});
  expect_invalid({ok, ok, {1e-3, 0, -1e-3}}, kRho, {"disk 2", "radius", "-0.001"});
  expect_invalid({{0, 0, 0}}, kRho, {"disk 0", "radius 0"});
  expect_invalid({ok, {0, 0, nan}}, kRho, {"disk 1", "nan"});
  expect_invalid({ok, {0, 0, inf}}, kRho, {"disk 1", "inf"});
  expect_invalid({ok, {nan, 0, 1e-3}}, kRho, {"disk 1", "centre", "nan"});
  expect_invalid({ok, ok, ok, {0, -inf, 1e-3}}, kRho, {"disk 3", "centre", "-inf"});
  expect_invalid({ok}, 0.0, {"density", "0"});
  expect_invalid({ok}, -2650.0, {"density", "-2650"});
  expect_invalid({ok}, nan, {"density", "nan"});
  EXPECT_THROW(union_area_moments(std::vector<Disk>{{0, 0, -1}}), std::invalid_argument);
}

}  // namespace
