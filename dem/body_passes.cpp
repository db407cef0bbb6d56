// The half-kicks of velocity Verlet, vectorised (body_passes.hpp). Each body's update picks
// its result per axis (prescribed or free) instead of branching, which is what lets the loop
// vectorise; the order-dependent sums then run over a small buffer into eight lanes of bodies
// (lane_sums.hpp), adding a 0 where nothing was to add (no sum here can be -0.0, so the bits
// do not depend on it).
#include "dem/body_passes.hpp"

#include <algorithm>
#include <cmath>

#include "dem/lane_sums.hpp"
#include "dem/transpose8.hpp"
#include "dem/world.hpp"

// Clang (the fuzz build, at -O1 under the sanitizers) may decline an `omp simd` loop and says
// so as a warning; the loops are only faster vectorised, never different.
#if defined(__clang__)
#pragma clang diagnostic ignored "-Wpass-failed"
#endif

namespace dem {
namespace {

// A finite value times 0 is 0 and anything else NaN. The loops below write each body's sum
// of values to a buffer and or this test over it afterwards: a reduction under `omp simd`
// does not vectorise here (GCC sizes its per-lane copies for the target of the function the
// loop is written in, before it is inlined into the AVX-512 one), and without `omp simd`
// the selects are not vectorised either (a floating-point operation under a condition might
// trap).
inline unsigned not_finite(double v) { return v * 0.0 != 0.0; }

constexpr std::size_t kBlock = 256;  // bodies per buffer fill

inline unsigned any_not_finite(const double* v, std::size_t n) {
  unsigned bad = 0;
  for (std::size_t q = 0; q < n; ++q) bad |= not_finite(v[q]);
  return bad;
}

// Work of the contact forces on prescribed axes, in body order (few bodies have any). A
// prescribed axis takes in the work of the contact forces on it; gravity and body forces on
// that axis act on nothing that moves freely.
template <bool kFirst>
inline double fixed_work(const BodyArrays& B, double h, std::size_t b0, std::size_t b1) {
  // A vectorised scan first: most chunks hold no prescribed body. A frozen body's terms are
  // h F 0, zeros that leave the sum as it is (it starts at +0 and cannot reach -0).
  unsigned any = 0;
  for (std::size_t b = b0; b < b1; ++b) any |= static_cast<unsigned>((B.fix[b] & kFixAll) != 0 && (B.fix[b] & kFrozen) == 0);
  double work = 0;
  if (any == 0) return work;
  for (std::size_t b = b0; b < b1; ++b) {
    const std::uint8_t f = B.fix[b];
    if ((f & kFixAll) == 0 || (f & kFrozen) || (kFirst && B.sub && B.sub[b])) continue;
    if (f & kFixVx) work -= h * B.f[b].fx * B.vx[b];
    if (f & kFixVy) work -= h * B.f[b].fy * B.vy[b];
    if (f & kFixOmega) work -= h * B.f[b].tq * B.w[b];
  }
  return work;
}

// A block's byte flags as 8-byte integers, for the vector loops to read: GCC sizes a vector
// iteration by the narrowest type in the loop, and a byte there made each iteration 64 bodies
// wide, with most of its values spilled to the stack.
[[gnu::always_inline]] inline void widen(const std::uint8_t* __restrict in, std::size_t n, std::int64_t* __restrict out) {
  for (std::size_t q = 0; q < n; ++q) out[q] = in[q];
}

// Whether bodies [b, b + n) are all frozen (body_passes.hpp, kFrozenRun).
[[gnu::always_inline]] inline bool all_frozen(const std::uint8_t* __restrict fix, std::size_t b, std::size_t n) {
  unsigned all = kFrozen;
  for (std::size_t q = 0; q < n; ++q) all &= fix[b + q];
  return all != 0;
}

template <bool kForce, bool kSub>
[[gnu::always_inline]] inline void first_half_body(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                   std::size_t b1, HalfKickSums& s) {
  const double h = k.h, dt = k.dt, gx = k.gx, gy = k.gy;
  double* __restrict x = B.x;
  double* __restrict y = B.y;
  double* __restrict a = B.a;
  double* __restrict vx = B.vx;
  double* __restrict vy = B.vy;
  double* __restrict w = B.w;
  ForceRecord* __restrict force = B.f;
  const double* __restrict m = B.m;
  const double* __restrict inv_m = B.inv_m;
  const double* __restrict inv_i = B.inv_i;
  const double* __restrict ex = B.ex;
  const double* __restrict ey = B.ey;
  const std::uint8_t* __restrict fix = B.fix;
  const std::uint8_t* __restrict sub = B.sub;
  // Before the loop, which clears the forces it has used (prescribed axes keep their speeds).
  s.work = fixed_work<true>(B, h, b0, b1);
  unsigned bad = 0;
  alignas(64) double sum[kBlock];
  alignas(64) std::int64_t flags[kBlock], still[kBlock];
  const std::size_t step = B.any_frozen ? kFrozenRun : kBlock;
  for (std::size_t c0 = b0; c0 < b1; c0 += step) {
    const std::size_t n = std::min(step, b1 - c0);
    if (B.any_frozen && all_frozen(fix, c0, n)) {
      for (std::size_t b = c0; b < c0 + n; ++b) force[b] = ForceRecord{};
      s.skipped += static_cast<std::int64_t>(n);
      continue;
    }
    widen(fix + c0, n, flags);
    if (kSub) widen(sub + c0, n, still);
#pragma omp simd
    for (std::size_t q = 0; q < n; ++q) {
      const std::size_t b = c0 + q;
      const std::int64_t f = flags[q];
      const double mb = m[b];  // read on every lane: a load under a condition does not vectorise
      const double gm = (f & kNoGravity) ? 0.0 : mb;
      const double Fx = force[b].fx + gm * gx + (kForce ? ex[b] : 0.0);
      const double Fy = force[b].fy + gm * gy + (kForce ? ey[b] : 0.0);
      const double vx0 = vx[b], vy0 = vy[b], w0 = w[b], x0 = x[b], y0 = y[b], a0 = a[b];
      const double im = inv_m[b], ii = inv_i[b], t = force[b].tq;
      force[b] = ForceRecord{};  // used: the force pass adds the next ones into it
      const double vx1 = (f & kFixVx) ? vx0 : vx0 + h * Fx * im;
      const double vy1 = (f & kFixVy) ? vy0 : vy0 + h * Fy * im;
      const double w1 = (f & kFixOmega) ? w0 : w0 + h * t * ii;
      const bool moved = !kSub || still[q] == 0;
      const double vx2 = moved ? vx1 : vx0, vy2 = moved ? vy1 : vy0, w2 = moved ? w1 : w0;
      const double x2 = moved ? x0 + dt * vx1 : x0, y2 = moved ? y0 + dt * vy1 : y0, a2 = moved ? a0 + dt * w1 : a0;
      vx[b] = vx2, vy[b] = vy2, w[b] = w2, x[b] = x2, y[b] = y2, a[b] = a2;
      sum[q] = x2 + y2 + a2 + vx2 + vy2 + w2;
    }
    bad |= any_not_finite(sum, n);
  }
  s.finite = bad == 0;
}

// A chunk's kinetic and potential energy in eight lanes (lane_sums.hpp). One running sum per
// energy waited on its own last result at every body: half of this pass on a settled bed.
template <bool kForce>
[[gnu::always_inline]] inline void second_half_body(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                    std::size_t b1, HalfKickSums& s) {
  const double h = k.h, gx = k.gx, gy = k.gy;
  const double* __restrict x = B.x;
  const double* __restrict y = B.y;
  double* __restrict vx = B.vx;
  double* __restrict vy = B.vy;
  double* __restrict w = B.w;
  const ForceRecord* __restrict force = B.f;
  const double* __restrict m = B.m;
  const double* __restrict inertia = B.inertia;
  const double* __restrict inv_m = B.inv_m;
  const double* __restrict inv_i = B.inv_i;
  const double* __restrict ex = B.ex;
  const double* __restrict ey = B.ey;
  const std::uint8_t* __restrict fix = B.fix;
  // The work reads the velocities before the kick (prescribed axes keep theirs anyway).
  s.work = fixed_work<false>(B, h, b0, b1);
  alignas(64) double ke_t[kLanes] = {}, ke_r[kLanes] = {}, pe[kLanes] = {};
  unsigned bad = 0;
  // Per-body energy terms of a block, then summed into the lanes.
  alignas(64) double kx[kBlock], ky[kBlock], kr[kBlock], px[kBlock], py[kBlock], sum[kBlock];
  alignas(64) std::int64_t flags[kBlock];
  const std::size_t step = B.any_frozen ? kFrozenRun : kBlock;  // a multiple of 8 either way
  for (std::size_t c0 = b0; c0 < b1; c0 += step) {
    const std::size_t n = std::min(step, b1 - c0);
    if (B.any_frozen && all_frozen(fix, c0, n)) continue;
    widen(fix + c0, n, flags);
#pragma omp simd
    for (std::size_t q = 0; q < n; ++q) {
      const std::size_t b = c0 + q;
      const std::int64_t f = flags[q];
      const double mb = m[b], ib = inertia[b], im = inv_m[b], ii = inv_i[b];
      const double X = x[b], Y = y[b], vx0 = vx[b], vy0 = vy[b], w0 = w[b], cx = force[b].fx, cy = force[b].fy, t = force[b].tq;
      const double gm = (f & kNoGravity) ? 0.0 : mb;
      const double bodyx = gm * gx + (kForce ? ex[b] : 0.0), bodyy = gm * gy + (kForce ? ey[b] : 0.0);
      const double Fx = cx + bodyx, Fy = cy + bodyy;
      const bool fxd = f & kFixVx, fyd = f & kFixVy, fwd = f & kFixOmega;
      const double vx1 = fxd ? vx0 : vx0 + h * Fx * im;
      const double vy1 = fyd ? vy0 : vy0 + h * Fy * im;
      const double w1 = fwd ? w0 : w0 + h * t * ii;
      vx[b] = vx1, vy[b] = vy1, w[b] = w1;
      kx[q] = fxd ? 0.0 : 0.5 * mb * vx1 * vx1;
      ky[q] = fyd ? 0.0 : 0.5 * mb * vy1 * vy1;
      kr[q] = fwd ? 0.0 : 0.5 * ib * w1 * w1;
      px[q] = fxd ? 0.0 : bodyx * X;
      py[q] = fyd ? 0.0 : bodyy * Y;
      sum[q] = cx + cy + t + vx1 + vy1 + w1;
    }
    bad |= any_not_finite(sum, n);
    // Body q of the chunk into lane q % 8 (each block starts at a multiple of 8).
    const auto add = [&](std::size_t q, std::size_t l) {
      ke_t[l] += kx[q];
      pe[l] -= px[q];
      ke_t[l] += ky[q];
      pe[l] -= py[q];
      ke_r[l] += kr[q];
    };
    std::size_t q = 0;
    for (; q + kLanes <= n; q += kLanes) {
#pragma omp simd
      for (std::size_t l = 0; l < kLanes; ++l) add(q + l, l);
    }
    for (std::size_t l = 0; q < n; ++q, ++l) add(q, l);
  }
  s.ke_t = lane_tree(ke_t), s.ke_r = lane_tree(ke_r), s.pe = lane_tree(pe);
  s.finite = bad == 0;
}

[[gnu::always_inline]] inline void first_half_any(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                  std::size_t b1, HalfKickSums& s) {
  if (B.ex && B.sub) return first_half_body<true, true>(B, k, b0, b1, s);
  if (B.ex) return first_half_body<true, false>(B, k, b0, b1, s);
  if (B.sub) return first_half_body<false, true>(B, k, b0, b1, s);
  first_half_body<false, false>(B, k, b0, b1, s);
}

[[gnu::always_inline]] inline void second_half_any(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                   std::size_t b1, HalfKickSums& s) {
  if (B.ex) return second_half_body<true>(B, k, b0, b1, s);
  second_half_body<false>(B, k, b0, b1, s);
}

// The displacement and domain check of n disks centred at (px[k], py[k]), whose centres at the
// last rebuild were (xref[k], yref[k]).
inline void check_disks(const double* __restrict px, const double* __restrict py, const double* __restrict xref,
                        const double* __restrict yref, std::size_t n, const Domain& box, PlaceCheck& c) {
  for (std::size_t k = 0; k < n; ++k) {
    const double dx = px[k] - xref[k], dy = py[k] - yref[k];
    c.max_disp2 = std::max(c.max_disp2, dx * dx + dy * dy);
    c.any_out |= !(px[k] >= box.xmin && px[k] <= box.xmax && py[k] >= box.ymin && py[k] <= box.ymax);
  }
}

inline PlaceCheck place_centred_scalar(const BodyArrays& B, DiskRecord* __restrict disk, std::size_t b0,
                                       std::size_t b1, std::size_t e0, const double* xref, const double* yref,
                                       const Domain& box, PlaceCheck c = {}) {
  for (std::size_t b = b0, e = e0; b < b1; ++b, ++e) {
    DiskRecord& d = disk[e];
    d.x = B.x[b], d.y = B.y[b], d.bx = B.x[b], d.by = B.y[b], d.vx = B.vx[b], d.vy = B.vy[b], d.w = B.w[b];
  }
  // Body b's disk is e0 + (b - b0): its centre is the body's.
  check_disks(B.x + b0, B.y + b0, xref + e0, yref + e0, b1 - b0, box, c);
  return c;
}

// The rotations of bodies [b0, b0 + n) into c and s (n <= kBlock), from the C library's sine
// and cosine, as the step has always taken them. (A sine and cosine of plain arithmetic would
// vectorise, but it moves last bits, and with them every clump bed's results: tried and
// dropped, see README "Clumps, the neighbour scan and two skins".)
//
// A body whose one element sits at its centre (l = 0) takes c = 1, s = 0 instead: its element
// lands at (X + c 0) - s 0 = X whatever c and s are, unless X is a zero, whose sign the
// library's c and s may flip; so a body at a zero coordinate still takes them. A bed of disks
// is mostly such bodies, but a chunk of them is placed as centred (place_centred) only if all
// are: a single disk's centre of mass is now and then an ulp off its centre (so l != 0), and
// one such disk in 2,048 sends its chunk here.
inline void rotations(const BodyArrays& B, const ElementLayout& L, std::size_t b0, std::size_t n, double* __restrict c,
                      double* __restrict s) {
  const double* __restrict a = B.a + b0;
  const double* __restrict x = B.x + b0;
  const double* __restrict y = B.y + b0;
  const std::uint32_t* __restrict first = L.first + b0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t e = first[k];
    if (first[k + 1] == e + 1 && L.lx[e] == 0.0 && L.ly[e] == 0.0 && x[k] != 0.0 && y[k] != 0.0)
      c[k] = 1.0, s[k] = 0.0;
    else
      c[k] = std::cos(a[k]), s[k] = std::sin(a[k]);
  }
}

// Elements [e, e1) of bodies from bb on, whose rotations are c[b - bb], s[b - bb].
inline void place_rotated_scalar(const BodyArrays& B, DiskRecord* __restrict disk, const ElementLayout& L,
                                 std::size_t bb, std::size_t e, std::size_t e1, const double* c, const double* s,
                                 const Domain& box, PlaceCheck& chk) {
  for (; e < e1; ++e) {
    const std::uint32_t b = L.body[e];
    const double cb = c[b - bb], sb = s[b - bb], lx = L.lx[e], ly = L.ly[e];
    const double x = B.x[b] + cb * lx - sb * ly, y = B.y[b] + sb * lx + cb * ly;
    DiskRecord& d = disk[e];
    d.x = x, d.y = y, d.bx = B.x[b], d.by = B.y[b], d.vx = B.vx[b], d.vy = B.vy[b], d.w = B.w[b];
    const double dx = x - L.xref[e], dy = y - L.yref[e];
    chk.max_disp2 = std::max(chk.max_disp2, dx * dx + dy * dy);
    chk.any_out |= !(x >= box.xmin && x <= box.xmax && y >= box.ymin && y <= box.ymax);
  }
}

// Bodies [b0, b1) a block at a time: their rotations, then their elements by `elements`
// (the block's first body, its count of bodies, its elements [e, e1), the rotations).
template <class Elements>
[[gnu::always_inline]] inline PlaceCheck place_rotated_body(const BodyArrays& B, std::size_t b0, std::size_t b1,
                                                            const ElementLayout& L, Elements elements) {
  PlaceCheck chk;
  alignas(64) double c[kBlock], s[kBlock];
  for (std::size_t bb = b0; bb < b1; bb += kBlock) {
    const std::size_t n = std::min(kBlock, b1 - bb);
    rotations(B, L, bb, n, c, s);
    elements(bb, n, L.first[bb], L.first[bb + n], c, s, chk);
  }
  return chk;
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define REGOLITH_BODY_CLONES 1
// Eight bodies' fields, field-major, turned into their disks' eight records; the radius
// column is masked out of the stores. The check runs on the same registers: a maximum is
// the same in any order, and -ffp-contract=off keeps dx * dx + dy * dy the scalar sum.
[[gnu::target("arch=x86-64-v4")]] PlaceCheck place_v4(const BodyArrays& B, DiskRecord* disk, std::size_t b0,
                                                      std::size_t b1, std::size_t e0, const double* xref,
                                                      const double* yref, const Domain& box) {
  std::size_t b = b0, e = e0;
  __m512d m = _mm512_setzero_pd();
  __mmask8 in = 0xFF;
  const __m512d x0 = _mm512_set1_pd(box.xmin), x1 = _mm512_set1_pd(box.xmax);
  const __m512d y0 = _mm512_set1_pd(box.ymin), y1 = _mm512_set1_pd(box.ymax);
  for (; b + 8 <= b1; b += 8, e += 8) {
    const __m512d x = _mm512_loadu_pd(B.x + b), y = _mm512_loadu_pd(B.y + b);
    const __m512d cols[8] = {x, y, _mm512_setzero_pd(), x, y, _mm512_loadu_pd(B.vx + b), _mm512_loadu_pd(B.vy + b),
                             _mm512_loadu_pd(B.w + b)};
    __m512d rows[8];
    transpose8(cols, rows);
    for (int k = 0; k < 8; ++k) _mm512_mask_store_pd(&disk[e + k].x, 0xFB, rows[k]);
    const __m512d dx = _mm512_sub_pd(x, _mm512_loadu_pd(xref + e)), dy = _mm512_sub_pd(y, _mm512_loadu_pd(yref + e));
    // max(d2, m): where d2 is not a number the running maximum keeps its value, as std::max.
    // (The masked form: GCC 12's _mm512_max_pd passes an undefined register through.)
    m = _mm512_mask_max_pd(m, 0xFF, _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), m);
    in &= _mm512_cmp_pd_mask(x, x0, _CMP_GE_OQ) & _mm512_cmp_pd_mask(x, x1, _CMP_LE_OQ) &
          _mm512_cmp_pd_mask(y, y0, _CMP_GE_OQ) & _mm512_cmp_pd_mask(y, y1, _CMP_LE_OQ);
  }
  alignas(64) double lane[8];
  _mm512_store_pd(lane, m);
  PlaceCheck c{*std::max_element(lane, lane + 8), in != 0xFF};
  return place_centred_scalar(B, disk, b, b1, e, xref, yref, box, c);
}
// A body field in the lanes of eight elements (mask k): with `row`, f_row[0, 8) (those of mask
// kb) permuted, lane q taking f_row[lane[q]]; otherwise gathered, lane q taking f[idx[q]].
// (The masked forms: GCC 12's plain ones pass an undefined register through; see place_v4.)
[[gnu::target("arch=x86-64-v4"), gnu::always_inline]] inline __m512d body_field(bool row, __m512i lane, __mmask8 kb,
                                                                               const double* f_row, __mmask8 k,
                                                                               __m256i idx, const double* f) {
  if (row) return _mm512_maskz_permutexvar_pd(0xFF, lane, _mm512_maskz_loadu_pd(kb, f_row));
  return _mm512_mask_i32gather_pd(_mm512_setzero_pd(), k, idx, f, 8);
}
struct RotatedV4 {
  const BodyArrays& B;
  DiskRecord* disk;
  const ElementLayout& L;
  const Domain& box;
  // Not inlined: the block loop that calls it is written for any target (one call per block).
  // The last group of fewer than eight is masked rather than left to a scalar loop: GCC 12
  // compiles that loop's rotation, inlined here, to fused multiply-adds (vfmaddsub) in spite
  // of -ffp-contract=off, which moved a last bit.
  [[gnu::target("arch=x86-64-v4")]] void operator()(std::size_t bb, std::size_t nb, std::size_t e, std::size_t e1,
                                                    const double* c, const double* s, PlaceCheck& chk) const {
    const double* __restrict px = B.x;
    const double* __restrict py = B.y;
    const double* __restrict pvx = B.vx;
    const double* __restrict pvy = B.vy;
    const double* __restrict pw = B.w;
    const std::uint32_t* __restrict body = L.body;
    __m512d m = _mm512_setzero_pd();
    __mmask8 out = 0;
    const __m512d x0 = _mm512_set1_pd(box.xmin), x1 = _mm512_set1_pd(box.xmax);
    const __m512d y0 = _mm512_set1_pd(box.ymin), y1 = _mm512_set1_pd(box.ymax);
    const __m512d zero = _mm512_setzero_pd();
    for (; e < e1; e += 8) {
      const std::size_t n = std::min<std::size_t>(8, e1 - e);
      const __mmask8 k = static_cast<__mmask8>((1u << n) - 1);
      // Eight elements whose bodies are at most eight in a row (every body between holds an
      // element, as in a bed): each body field is one load, put in the elements' lanes by a
      // permutation. Otherwise (bodies of capsules only between them) the fields are gathered.
      const __m256i bi = _mm256_maskz_loadu_epi32(k, body + e);
      const std::size_t lo = body[e];
      const bool row = body[e + n - 1] - lo < 8;
      const __mmask8 kb = static_cast<__mmask8>((1u << std::min<std::size_t>(8, bb + nb - lo)) - 1);
      const __m512i lane =
          _mm512_maskz_cvtepu32_epi64(0xFF, _mm256_sub_epi32(bi, _mm256_set1_epi32(static_cast<int>(lo))));
      const __m256i local = _mm256_sub_epi32(bi, _mm256_set1_epi32(static_cast<int>(bb)));
      const __m512d bx = body_field(row, lane, kb, px + lo, k, bi, px);
      const __m512d by = body_field(row, lane, kb, py + lo, k, bi, py);
      const __m512d cb = body_field(row, lane, kb, c + (lo - bb), k, local, c);
      const __m512d sb = body_field(row, lane, kb, s + (lo - bb), k, local, s);
      const __m512d lx = _mm512_maskz_loadu_pd(k, L.lx + e), ly = _mm512_maskz_loadu_pd(k, L.ly + e);
      // (X + c lx) - s ly and (Y + s lx) + c ly, the scalar loop's order.
      const __m512d x = _mm512_sub_pd(_mm512_add_pd(bx, _mm512_mul_pd(cb, lx)), _mm512_mul_pd(sb, ly));
      const __m512d y = _mm512_add_pd(_mm512_add_pd(by, _mm512_mul_pd(sb, lx)), _mm512_mul_pd(cb, ly));
      const __m512d cols[8] = {x,
                               y,
                               zero,
                               bx,
                               by,
                               body_field(row, lane, kb, pvx + lo, k, bi, pvx),
                               body_field(row, lane, kb, pvy + lo, k, bi, pvy),
                               body_field(row, lane, kb, pw + lo, k, bi, pw)};
      __m512d rows[8];
      transpose8(cols, rows);
      for (std::size_t q = 0; q < n; ++q) _mm512_mask_store_pd(&disk[e + q].x, 0xFB, rows[q]);
      const __m512d dx = _mm512_sub_pd(x, _mm512_maskz_loadu_pd(k, L.xref + e));
      const __m512d dy = _mm512_sub_pd(y, _mm512_maskz_loadu_pd(k, L.yref + e));
      m = _mm512_mask_max_pd(m, k, _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), m);
      const __mmask8 in = _mm512_cmp_pd_mask(x, x0, _CMP_GE_OQ) & _mm512_cmp_pd_mask(x, x1, _CMP_LE_OQ) &
                          _mm512_cmp_pd_mask(y, y0, _CMP_GE_OQ) & _mm512_cmp_pd_mask(y, y1, _CMP_LE_OQ);
      out |= static_cast<__mmask8>(k & ~in);
    }
    alignas(64) double lanes[8];
    _mm512_store_pd(lanes, m);
    chk.max_disp2 = std::max(chk.max_disp2, *std::max_element(lanes, lanes + 8));
    chk.any_out |= out != 0;
  }
};
// Elements eight at a time: their bodies' fields and rotations, the offsets rotated, and the
// eight records written through the transpose, with the check on the same registers (as
// place_v4).
[[gnu::target("arch=x86-64-v4")]] PlaceCheck place_rotated_v4(const BodyArrays& B, DiskRecord* disk, std::size_t b0,
                                                              std::size_t b1, const ElementLayout& L, const Domain& box) {
  return place_rotated_body(B, b0, b1, L, RotatedV4{B, disk, L, box});
}
[[gnu::target("arch=x86-64-v4")]] void first_v4(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1,
                                                HalfKickSums& s) {
  first_half_any(B, k, b0, b1, s);
}
[[gnu::target("arch=x86-64-v3")]] void first_v3(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1,
                                                HalfKickSums& s) {
  first_half_any(B, k, b0, b1, s);
}
[[gnu::target("arch=x86-64-v4")]] void second_v4(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                 std::size_t b1, HalfKickSums& s) {
  second_half_any(B, k, b0, b1, s);
}
[[gnu::target("arch=x86-64-v3")]] void second_v3(const BodyArrays& B, const StepConsts& k, std::size_t b0,
                                                 std::size_t b1, HalfKickSums& s) {
  second_half_any(B, k, b0, b1, s);
}
#endif

}  // namespace

void first_half_kick_drift(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1, HalfKickSums& s) {
#ifdef REGOLITH_BODY_CLONES
  switch (kernel_isa()) {
    case KernelIsa::avx512: return first_v4(B, k, b0, b1, s);
    case KernelIsa::avx2: return first_v3(B, k, b0, b1, s);
    default: break;
  }
#endif
  first_half_any(B, k, b0, b1, s);
}

namespace {
// Places bodies [b0, b1) with place(r0, r1), one call per run of bodies left between the runs
// of kFrozenRun that are all frozen (all of them at once when none is frozen). The checks
// combine as a maximum and an or, which do not depend on the split.
template <class Place>
PlaceCheck place_unfrozen(const BodyArrays& B, std::size_t b0, std::size_t b1, Place place) {
  if (!B.any_frozen) return place(b0, b1);
  PlaceCheck all;
  const auto add = [&](std::size_t r0, std::size_t r1) {
    if (r0 == r1) return;
    const PlaceCheck c = place(r0, r1);
    all.max_disp2 = std::max(all.max_disp2, c.max_disp2);
    all.any_out |= c.any_out;
  };
  std::size_t run = b0;  // the first body not yet placed or skipped
  for (std::size_t r = b0; r < b1; r += kFrozenRun) {
    const std::size_t n = std::min(kFrozenRun, b1 - r);
    if (all_frozen(B.fix, r, n)) {
      add(run, r);
      run = r + n;
    }
  }
  add(run, b1);
  return all;
}
}  // namespace

PlaceCheck place_centred(const BodyArrays& B, DiskRecord* disk, std::size_t b0, std::size_t b1, std::size_t e0,
                         const double* xref, const double* yref, const Domain& box) {
  return place_unfrozen(B, b0, b1, [&](std::size_t r0, std::size_t r1) {
    const std::size_t e = e0 + (r0 - b0);  // body b's disk is e0 + (b - b0)
#ifdef REGOLITH_BODY_CLONES
    if (kernel_isa() == KernelIsa::avx512) return place_v4(B, disk, r0, r1, e, xref, yref, box);
#endif
    return place_centred_scalar(B, disk, r0, r1, e, xref, yref, box);
  });
}

PlaceCheck place_rotated(const BodyArrays& B, DiskRecord* disk, std::size_t b0, std::size_t b1, const ElementLayout& L,
                         const Domain& box) {
  return place_unfrozen(B, b0, b1, [&](std::size_t r0, std::size_t r1) {
#ifdef REGOLITH_BODY_CLONES
    if (kernel_isa() == KernelIsa::avx512) return place_rotated_v4(B, disk, r0, r1, L, box);
#endif
    const auto scalar = [&](std::size_t bb, std::size_t, std::size_t e, std::size_t e1, const double* c,
                            const double* s, PlaceCheck& chk) { place_rotated_scalar(B, disk, L, bb, e, e1, c, s, box, chk); };
    return place_rotated_body(B, r0, r1, L, scalar);
  });
}

void second_half_kick(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1, HalfKickSums& s) {
#ifdef REGOLITH_BODY_CLONES
  switch (kernel_isa()) {
    case KernelIsa::avx512: return second_v4(B, k, b0, b1, s);
    case KernelIsa::avx2: return second_v3(B, k, b0, b1, s);
    default: break;
  }
#endif
  second_half_any(B, k, b0, b1, s);
}

}  // namespace dem
