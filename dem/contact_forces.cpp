// The force pass: every contact computes its force from the law in contact_law.hpp and adds
// it into its two bodies, each body's sum in contact order (bit-identical for any thread
// count; World::index_scatter says how).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "dem/contact_law.hpp"
#include "dem/geometry.hpp"
#include "dem/lane_sums.hpp"
#include "dem/transpose8.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

// One contact between side a (a disk) and side b, both seen through their bodies.
// n points from a to b, u is the overlap, (px, py) the contact point, w_rel = w_a - w_b.
// Writes the force on a and updates the spring histories; returns the normal force.
template <bool kRolling, class Acc>
inline void respond(const PairConsts& pc, double sqrt_meff, bool touching, double nx, double ny, double u, double vrx,
                    double vry, double w_rel, double r_roll, double ratio, double dt, double dt_hist, double& spring,
                    double* roll_spring, double& fx, double& fy, double* mr, Acc& acc) {
  const double vn = vrx * nx + vry * ny;   // approach speed, m/s
  const double vs = -vrx * ny + vry * nx;  // sliding speed along t = (-ny, nx), m/s
  const double cn = pc.cn_per_sqrt_m * sqrt_meff, cs = pc.cs_per_sqrt_m * sqrt_meff;
  const double fn_trial = pc.kn * u + cn * vn;
  const double fn = touching ? normal_force(pc.kn, cn, u, vn) : 0.0;
  const double old = spring;
  const TangentialForce t = tangential_force(pc.ks, cs, pc.mu, fn, old, vs, dt_hist);
  const double fs = touching ? t.force : 0.0;
  const double next = touching ? t.spring : 0.0;
  // Force on a: -F_n n + F_s t.
  fx = -fn * nx - fs * ny;
  fy = -fn * ny + fs * nx;
  if (dt_hist > 0) spring = next;
  // Energy: stored springs; dashpot power c v^2 (and, once the no-tension clip holds the
  // force at 0, the spring energy k u |v_n| it lets go); plastic work of sliding; the spring
  // energy of a contact that opens.
  if (touching) {
    acc.elastic += 0.5 * pc.kn * u * u + next * next * pc.half_inv_ks;
    acc.damp += dt * ((fn_trial > 0 ? cn * vn * vn : -pc.kn * u * vn) + (t.sliding ? 0.0 : cs * vs * vs));
    if (t.sliding) acc.fric += -fs * vs * dt - (next * next - old * old) * pc.half_inv_ks;
    acc.max_ratio = std::max(acc.max_ratio, ratio);
    acc.sum_ratio += ratio;
    ++acc.touching;
  } else {
    acc.fric += old * old * pc.half_inv_ks;
  }
  if constexpr (kRolling) {
    const double rold = *roll_spring;
    const RollingTorque r = rolling_torque(pc.p, r_roll, fn, rold, w_rel, dt_hist);
    const double m = touching ? r.torque : 0.0;
    const double rnext = touching ? r.spring : 0.0;
    *mr = m;
    if (dt_hist > 0) *roll_spring = rnext;
    if (pc.p.rolling == RollingModel::elastic_plastic) {
      const double kr = pc.p.rolling_stiffness_coeff * pc.kn * pc.p.rolling_friction * pc.p.rolling_friction * r_roll * r_roll;
      const double half_inv_kr = kr > 0 ? 0.5 / kr : 0.0;
      if (touching) {
        acc.elastic += rnext * rnext * half_inv_kr;
        if (std::fabs(rnext) >= pc.p.rolling_friction * r_roll * fn)  // capped (or released at F_n = 0)
          acc.fric += -m * w_rel * dt - (rnext * rnext - rold * rold) * half_inv_kr;
      } else {
        acc.fric += rold * rold * half_inv_kr;
      }
    } else if (touching) {
      acc.fric += -m * w_rel * dt;
    }
  }
}

// Adds each contact into its bodies' force and torque. A side flagged in `defer` goes to the
// chunk's next slot instead (side b's force negated: x + (-f) is x - f to the bit), for
// World::add_deferred to add in order once every chunk is done.
struct Scatter {
  ForceRecord* __restrict force;
  double* __restrict slot;  // fx, fy, torque per slot
  const std::uint8_t* __restrict defer;
  std::uint32_t next;  // the chunk's next slot
  // A body's record takes a contact as one vector of four lanes (two halves below AVX), each
  // lane's sum the scalar add's. With three arrays of doubles it took six loads and stores,
  // each to its own cache line: a third of the disk-disk pass on a settled bed. (may_alias:
  // the vector is read and written where the record's doubles are, as __m256d would be.)
  typedef double Lanes __attribute__((vector_size(32), may_alias));
  [[gnu::always_inline]] void put(std::size_t c, std::uint32_t ba, std::uint32_t bb, double f_x, double f_y, double ta,
                                  double tb) {
    const std::uint8_t d = defer[c];
    if (d & 1u) {
      double* q = slot + 3 * std::size_t{next++};
      q[0] = f_x, q[1] = f_y, q[2] = ta;
    } else {
      *reinterpret_cast<Lanes*>(force + ba) += Lanes{f_x, f_y, ta, 0.0};
    }
    if (d & 2u) {
      double* q = slot + 3 * std::size_t{next++};
      q[0] = -f_x, q[1] = -f_y, q[2] = tb;
    } else {
      *reinterpret_cast<Lanes*>(force + bb) += Lanes{-f_x, -f_y, tb, 0.0};  // x + (-f) is x - f to the bit
    }
  }
};

// The disk-disk pass without rolling resistance, vectorised: the hot loop of every dense bed.
// It is written without branches or running sums so that the compiler vectorises it under
// `omp simd`: each contact's force, history and energy terms are computed lane by lane, and
// every operation is IEEE-exact per lane (-ffp-contract=off keeps fused multiply-adds out),
// so the result is the scalar pass's bits on any vector width. The energy terms go to a small
// buffer and are then summed into eight lanes of contacts (lane_sums.hpp), as the scalar pass
// sums them.
struct DdArgs {
  const std::uint32_t *ca, *cb;
  const std::uint16_t* cpair;
  const double* csm;
  double* cspring;
  double* out;  // ContactOut records, 4 doubles each; nullptr when they are not kept
  const double *kn, *ks, *mu, *cn, *cs, *hiks;  // per pair
  double dt_hist, step_dt;
  const DiskRecord* rec;
  const std::uint32_t* ebody;
};

// Side a's and side b's record fields for a run of contacts, field-major: what the AVX-512
// pass reads instead of gathering each field of each lane on its own.
constexpr std::size_t kLaneRun = 64;
struct LaneFields {
  alignas(64) double f[16][kLaneRun];  // 0-7 side a: x, y, r, body x, body y, vx, vy, w; 8-15 side b
  alignas(64) double csm[kLaneRun];    // the contacts' sqrt(effective mass)
  alignas(64) double spring[kLaneRun];  // their tangential springs, in and out
  std::int64_t pair[kLaneRun];  // as wide as the doubles, as EnergyTerms::touching
};

constexpr std::size_t kBlock = 256;  // contacts per buffer fill
struct EnergyTerms {
  double elastic[kBlock], damp[kBlock], fric[kBlock];
  double ratio[kBlock];  // overlap / smaller radius; -0.0 when open, which no sum or max sees
  // 8 bytes, as wide as the doubles: the vectoriser sizes its lanes by the narrowest type,
  // and a byte here made each vector iteration 64 contacts wide, spilling most of its values.
  std::int64_t touching[kBlock];
};
// One contact's law, lane by lane: side a's disk (x, y, r) on body (bx, by) moving at
// (vx, vy, w), and side b's. Writes contact q's force, spring and energy terms.
struct DdOut {
  double* __restrict cspring;
  double* __restrict out;
  double* __restrict e_el;
  double* __restrict e_damp;
  double* __restrict e_fric;
  double* __restrict e_ratio;
  std::int64_t* __restrict e_touch;
};
// The law of one contact in lanes, from its geometry on: the contact point (px, py) on the
// line n = (nx, ny) from side a into side b, the overlap u, whether it touches, and each side's
// body (bx, by) moving at (vx, vy, w). normal_force() and tangential_force() of
// contact_law.hpp, spelt out without calls or branches; both lane passes share it.
struct LaneLaw {
  double fx, fy, ta, tb;  // the force on side a; each body's torque about its centre
  double next;            // the spring after this step (0 when open)
  double fn_trial, vn, vs, fs;
  bool sliding;
};
[[gnu::always_inline]] inline LaneLaw lane_law(double px, double py, double nx, double ny, double u, bool touching,
                                               double bxi, double byi, double vxi, double vyi, double wi, double bxj,
                                               double byj, double vxj, double vyj, double wj, double kn, double ks,
                                               double mu, double cn, double cs, double dt_hist, double old) {
  const double xa = px - bxi, ya = py - byi, xb = px - bxj, yb = py - byj;
  // Contact-point velocities v + w x (p - X).
  const double vrx = (vxi - wi * ya) - (vxj - wj * yb);
  const double vry = (vyi + wi * xa) - (vyj + wj * xb);
  const double vn = vrx * nx + vry * ny;   // approach speed
  const double vs = -vrx * ny + vry * nx;  // sliding speed along t = (-ny, nx)
  const double fn_trial = kn * u + cn * vn;
  const double fn = (touching & (fn_trial > 0.0)) ? fn_trial : 0.0;
  const double spring = old - ks * vs * dt_hist;
  const double trial = spring - cs * vs;
  const double cap = mu * fn;
  const bool sliding = std::fabs(trial) > cap;
  const double clamped = spring < -cap ? -cap : (cap < spring ? cap : spring);
  const double fs = touching ? (sliding ? std::copysign(cap, trial) : trial) : 0.0;
  const double next = touching ? (sliding ? clamped : spring) : 0.0;
  const double fx = -fn * nx - fs * ny;
  const double fy = -fn * ny + fs * nx;
  // Torques about each body's centre, (p - X) x F.
  return {fx, fy, xa * fy - ya * fx + 0.0, -(xb * fy - yb * fx) - 0.0, next, fn_trial, vn, vs, fs, sliding};
}

// Contact q's energy terms: stored springs; dashpot power c v^2 (and, once the no-tension clip
// holds the force at 0, the spring energy k u |v_n| it lets go); plastic work of sliding; the
// spring energy of a contact that opens. `ratio` is the overlap over the smaller radius.
[[gnu::always_inline]] inline void lane_energy(std::size_t q, const LaneLaw& l, bool touching, double u, double ratio,
                                               double old, double kn, double cn, double cs, double hiks,
                                               double step_dt, const DdOut& o) {
  const double next = l.next, vn = l.vn, vs = l.vs;
  o.e_el[q] = touching ? 0.5 * kn * u * u + next * next * hiks : 0.0;
  o.e_damp[q] = touching ? step_dt * ((l.fn_trial > 0 ? cn * vn * vn : -kn * u * vn) + (l.sliding ? 0.0 : cs * vs * vs)) : 0.0;
  o.e_fric[q] = touching ? (l.sliding ? -l.fs * vs * step_dt - (next * next - old * old) * hiks : 0.0) : old * old * hiks;
  o.e_ratio[q] = touching ? ratio : -0.0;
  o.e_touch[q] = touching;
}

// The distance between the centres (or from a disk's centre to a capsule's core), and its
// inverse where it is not 0, lane by lane for both lane laws. Every lane divides and then
// picks its result: a division under a condition would keep the compiler from vectorising
// (it may trap).
struct LaneGap {
  double d, inv;  // inv is 0 where d is
  bool apart;     // d > 0
};
[[gnu::always_inline]] inline LaneGap lane_gap(double d2) {
  const double d = std::sqrt(d2);
  const double inv_any = 1.0 / d;
  const bool apart = d > 0;
  return {d, apart ? inv_any : 0.0, apart};
}

[[gnu::always_inline]] inline void dd_law(std::size_t q, double xi, double yi, double ri, double bxi, double byi,
                                          double vxi, double vyi, double wi, double xj, double yj, double rj,
                                          double bxj, double byj, double vxj, double vyj, double wj, double kn,
                                          double ks, double mu, double cn, double cs, double hiks, double dt_hist,
                                          double step_dt, bool age, const DdOut& o) {
  const double dx = xj - xi, dy = yj - yi;
  const double d2 = dx * dx + dy * dy, rs = ri + rj;
  const bool touching = d2 < rs * rs;
  const LaneGap g = lane_gap(d2);
  const double nx = g.apart ? dx * g.inv : 1.0, ny = dy * g.inv;
  const double u = rs - g.d;
  const double arm = ri - 0.5 * u;
  const double old = o.cspring[q];
  const LaneLaw l = lane_law(xi + arm * nx, yi + arm * ny, nx, ny, u, touching, bxi, byi, vxi, vyi, wi, bxj, byj, vxj,
                             vyj, wj, kn, ks, mu, cn, cs, dt_hist, old);
  // Field-major (the ContactOut fields of contact q at q, kBlock + q, ...): written as
  // records, the four vectors went through a 4 x 8 transpose, 40 shuffles per 8 contacts.
  o.out[q] = touching ? l.fx : 0.0;
  o.out[kBlock + q] = touching ? l.fy : 0.0;
  o.out[2 * kBlock + q] = touching ? l.ta : 0.0;
  o.out[3 * kBlock + q] = touching ? l.tb : 0.0;
  // An open contact releases what is left of its spring; a first evaluation ages nothing.
  const double kept = touching ? l.next : (old != 0.0 ? 0.0 : old);
  o.cspring[q] = age ? kept : old;
  lane_energy(q, l, touching, u, u / (ri < rj ? ri : rj), old, kn, cn, cs, hiks, step_dt, o);
}

// Contacts [c0, c0 + n), the disks' and bodies' fields read from the contact and pair arrays.
[[gnu::always_inline]] inline void dd_forces(const DdArgs& g, std::size_t c0, std::size_t n, EnergyTerms& et,
                                             double* run_out) {
  const std::uint16_t* __restrict cpair = g.cpair + c0;
  const double* __restrict csm = g.csm + c0;
  const double* __restrict pkn = g.kn;
  const double* __restrict pks = g.ks;
  const double* __restrict pmu = g.mu;
  const double* __restrict pcn = g.cn;
  const double* __restrict pcs = g.cs;
  const double* __restrict phiks = g.hiks;
  const DdOut o{g.cspring + c0, run_out, et.elastic, et.damp, et.fric, et.ratio, et.touching};
  const double dt_hist = g.dt_hist, step_dt = g.step_dt;
  const bool age = dt_hist > 0;
  const DiskRecord* __restrict rec = g.rec;
  const std::uint32_t* __restrict ca = g.ca + c0;
  const std::uint32_t* __restrict cb = g.cb + c0;
#pragma omp simd
  for (std::size_t q = 0; q < n; ++q) {
    const DiskRecord& a = rec[ca[q]];
    const DiskRecord& b = rec[cb[q]];
    const std::uint16_t p = cpair[q];
    dd_law(q, a.x, a.y, a.r, a.bx, a.by, a.vx, a.vy, a.w, b.x, b.y, b.r, b.bx, b.by, b.vx, b.vy, b.w, pkn[p], pks[p],
           pmu[p], pcn[p] * csm[q], pcs[p] * csm[q], phiks[p], dt_hist, step_dt, age, o);
  }
}

// A chunk's energy terms in eight lanes (lane_sums.hpp). One running sum over the chunk
// waited on its own last result at every contact: 6 % of the step on a settled bed.

// One lane's sums, as respond() adds them (the scalar pass); the vectorised disk-capsule pass
// keeps a whole chunk's sums in one, in contact order.
struct LaneSums {
  double elastic = 0, damp = 0, fric = 0, max_ratio = 0, sum_ratio = 0;
  std::int64_t touching = 0;
};

// The eight lanes field-major (the vector passes).
struct DdSums {
  alignas(64) double elastic[kLanes] = {}, damp[kLanes] = {}, fric[kLanes] = {}, max_ratio[kLanes] = {},
                     sum_ratio[kLanes] = {};
  std::int64_t touching[kLanes] = {};
};

DdSums field_major(const LaneSums (&l)[kLanes]) {
  DdSums s;
  for (std::size_t k = 0; k < kLanes; ++k) {
    s.elastic[k] = l[k].elastic, s.damp[k] = l[k].damp, s.fric[k] = l[k].fric;
    s.max_ratio[k] = l[k].max_ratio, s.sum_ratio[k] = l[k].sum_ratio, s.touching[k] = l[k].touching;
  }
  return s;
}

// A chunk's lanes into its Partial. The largest overlap and the count do not depend on order.
template <class Partial>
inline void close_lanes(const DdSums& s, Partial& a) {
  a.elastic = lane_tree(s.elastic), a.damp = lane_tree(s.damp), a.fric = lane_tree(s.fric);
  a.sum_ratio = lane_tree(s.sum_ratio);
  a.max_ratio = 0, a.touching = 0;
  for (std::size_t k = 0; k < kLanes; ++k) a.max_ratio = std::max(a.max_ratio, s.max_ratio[k]), a.touching += s.touching[k];
}

// Terms of contacts [0, n) of a run that starts at a multiple of kLanes into the chunk. Adding
// a 0 where the scalar pass adds nothing (an open contact) changes no lane's sum, and an open
// contact's ratio is -0.0, which no sum or maximum sees.
[[gnu::always_inline]] inline void dd_sum(const EnergyTerms& et, std::size_t n, DdSums& s) {
  // Raw pointers: through the two structs the compiler must assume the sums alias the terms.
  double* __restrict el = s.elastic;
  double* __restrict dm = s.damp;
  double* __restrict fr = s.fric;
  double* __restrict mx = s.max_ratio;
  double* __restrict sr = s.sum_ratio;
  std::int64_t* __restrict tc = s.touching;
  const double* __restrict e_el = et.elastic;
  const double* __restrict e_dm = et.damp;
  const double* __restrict e_fr = et.fric;
  const double* __restrict e_r = et.ratio;
  const std::int64_t* __restrict e_t = et.touching;
  std::size_t q = 0;
  for (; q + kLanes <= n; q += kLanes) {
#pragma omp simd
    for (std::size_t l = 0; l < kLanes; ++l) {
      el[l] += e_el[q + l], dm[l] += e_dm[q + l], fr[l] += e_fr[q + l];
      mx[l] = std::max(mx[l], e_r[q + l]), sr[l] += e_r[q + l], tc[l] += e_t[q + l];
    }
  }
  for (std::size_t l = 0; q < n; ++q, ++l) {
    el[l] += e_el[q], dm[l] += e_dm[q], fr[l] += e_fr[q];
    mx[l] = std::max(mx[l], e_r[q]), sr[l] += e_r[q], tc[l] += e_t[q];
  }
}

// Contacts [c0, c0 + n), whose ContactOut fields are in run_out (field-major, kBlock
// apart), into their bodies (and into the kept records). Side b's body is body_b[cb[c]]: the
// elements' bodies for disk-disk contacts, the capsules' for disk-capsule ones.
[[gnu::always_inline]] inline void dd_scatter(const DdArgs& g, const std::uint32_t* body_b, std::size_t c0, std::size_t n,
                                              const double* run_out, Scatter& sc) {
  const std::uint32_t* __restrict ca = g.ca + c0;
  const std::uint32_t* __restrict cb = g.cb + c0;
  const std::uint32_t* __restrict ebody = g.ebody;
  const std::uint32_t* __restrict bbody = body_b;
  Scatter local = sc;  // in registers: through the reference, every store would reload its pointers
  for (std::size_t q = 0; q < n; ++q) {
    const double* o = run_out + q;
    local.put(c0 + q, ebody[ca[q]], bbody[cb[q]], o[0], o[kBlock], o[2 * kBlock], o[3 * kBlock]);
  }
  sc.next = local.next;
  if (g.out)
    for (std::size_t q = 0; q < n; ++q)
      for (std::size_t k = 0; k < 4; ++k) g.out[4 * (c0 + q) + k] = run_out[k * kBlock + q];
}

// One chunk of contacts [c0, c1): forces into the bodies, the chunk's sums back.
[[gnu::always_inline, maybe_unused]] inline void dd_chunk_body(const DdArgs& g, std::size_t c0, std::size_t c1, DdSums& s,
                                                               Scatter& sc) {
  EnergyTerms et;
  alignas(64) double run_out[4 * kBlock];
  for (std::size_t b = c0; b < c1; b += kBlock) {
    const std::size_t n = std::min(kBlock, c1 - b);
    dd_forces(g, b, n, et, run_out);
    dd_sum(et, n, s);
    dd_scatter(g, g.ebody, b, n, run_out, sc);
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define REGOLITH_KERNEL_CLONES 1
// The records of eight disks, rows of a matrix, written as its columns: field k of the
// eight into f[k][q, q + 8).
[[gnu::target("arch=x86-64-v4"), gnu::always_inline]] inline void records_to_lanes(const DiskRecord* rec,
                                                                                  const std::uint32_t* idx,
                                                                                  double (*f)[kLaneRun], std::size_t q) {
  __m512d rows[8], cols[8];
  for (int k = 0; k < 8; ++k) rows[k] = _mm512_load_pd(&rec[idx[k]].x);
  transpose8(rows, cols);
  for (int k = 0; k < 8; ++k) _mm512_store_pd(f[k] + q, cols[k]);
}

// A full run of kLaneRun contacts from their fields in lanes (the run's contact q in column q;
// a short run repeats its last contact, whose copies nothing reads). A fixed trip count leaves
// the compiler no tail to mask. With kUniform every contact of the run has the same pair of
// materials, whose constants are then read once instead of once per lane: the same numbers,
// so the same bits.
template <bool kUniform>
[[gnu::target("arch=x86-64-v4"), gnu::always_inline]] inline void dd_lanes(const DdArgs& g, EnergyTerms& et,
                                                                          double* run_out, LaneFields& lanes) {
  const std::int64_t* __restrict cpair = lanes.pair;
  const double* __restrict csm = lanes.csm;
  const double* __restrict pkn = g.kn;
  const double* __restrict pks = g.ks;
  const double* __restrict pmu = g.mu;
  const double* __restrict pcn = g.cn;
  const double* __restrict pcs = g.cs;
  const double* __restrict phiks = g.hiks;
  const std::int64_t p0 = cpair[0];
  const double kn0 = pkn[p0], ks0 = pks[p0], mu0 = pmu[p0], cn0 = pcn[p0], cs0 = pcs[p0], hiks0 = phiks[p0];
  const DdOut o{lanes.spring, run_out, et.elastic, et.damp, et.fric, et.ratio, et.touching};
  const double dt_hist = g.dt_hist, step_dt = g.step_dt;
  const bool age = dt_hist > 0;
  const auto& f = lanes.f;
  const double* __restrict xi = f[0];
  const double* __restrict yi = f[1];
  const double* __restrict ri = f[2];
  const double* __restrict bxi = f[3];
  const double* __restrict byi = f[4];
  const double* __restrict vxi = f[5];
  const double* __restrict vyi = f[6];
  const double* __restrict wi = f[7];
  const double* __restrict xj = f[8];
  const double* __restrict yj = f[9];
  const double* __restrict rj = f[10];
  const double* __restrict bxj = f[11];
  const double* __restrict byj = f[12];
  const double* __restrict vxj = f[13];
  const double* __restrict vyj = f[14];
  const double* __restrict wj = f[15];
#pragma omp simd
  for (std::size_t q = 0; q < kLaneRun; ++q) {
    if constexpr (kUniform) {
      dd_law(q, xi[q], yi[q], ri[q], bxi[q], byi[q], vxi[q], vyi[q], wi[q], xj[q], yj[q], rj[q], bxj[q], byj[q],
             vxj[q], vyj[q], wj[q], kn0, ks0, mu0, cn0 * csm[q], cs0 * csm[q], hiks0, dt_hist, step_dt, age, o);
    } else {
      const std::int64_t p = cpair[q];
      dd_law(q, xi[q], yi[q], ri[q], bxi[q], byi[q], vxi[q], vyi[q], wi[q], xj[q], yj[q], rj[q], bxj[q], byj[q],
             vxj[q], vyj[q], wj[q], pkn[p], pks[p], pmu[p], pcn[p] * csm[q], pcs[p] * csm[q], phiks[p], dt_hist,
             step_dt, age, o);
    }
  }
}

// AVX-512: each run of contacts first has its two disks' records turned field-major (two
// 64-byte loads per contact instead of sixteen gathered fields), then the law runs on them.
// A scratch kernel of this law on a settled bed of 10,000 disks took 8.9 ns per pair this
// way against 22 ns gathering.
[[gnu::target("arch=x86-64-v4")]] void dd_chunk_v4(const DdArgs& g, std::size_t c0, std::size_t c1, DdSums& s,
                                                   Scatter& sc) {
  EnergyTerms et;
  LaneFields lanes;
  alignas(64) double run_out[4 * kBlock];
  for (std::size_t b = c0; b < c1; b += kLaneRun) {
    const std::size_t n = std::min(kLaneRun, c1 - b);
    for (std::size_t q = 0; q < kLaneRun; q += 8) {
      std::uint32_t ia[8], ib[8];  // a short run repeats its last contact
      for (std::size_t k = 0; k < 8; ++k) {
        const std::size_t c = b + std::min(q + k, n - 1);
        ia[k] = g.ca[c], ib[k] = g.cb[c];
      }
      records_to_lanes(g.rec, ia, lanes.f, q);
      records_to_lanes(g.rec, ib, lanes.f + 8, q);
    }
    std::int64_t mixed = 0;  // nonzero if the run has more than one pair of materials
    const std::int64_t p0 = g.cpair[b];
    const bool full = n == kLaneRun;
    if (full) {
      // Vector moves: GCC made the loop below two calls of `rep movsq`, which take tens of
      // cycles to start (4 % of the pass).
      for (std::size_t q = 0; q < kLaneRun; q += 8) {
        _mm512_store_pd(lanes.csm + q, _mm512_loadu_pd(g.csm + b + q));
        _mm512_store_pd(lanes.spring + q, _mm512_loadu_pd(g.cspring + b + q));
      }
    } else {
      for (std::size_t q = 0; q < n; ++q) lanes.csm[q] = g.csm[b + q], lanes.spring[q] = g.cspring[b + q];
    }
    for (std::size_t q = 0; q < n; ++q) {
      lanes.pair[q] = g.cpair[b + q];
      mixed |= lanes.pair[q] ^ p0;
    }
    for (std::size_t q = n; q < kLaneRun; ++q)
      lanes.csm[q] = lanes.csm[n - 1], lanes.spring[q] = lanes.spring[n - 1], lanes.pair[q] = lanes.pair[n - 1];
    if (mixed == 0)
      dd_lanes<true>(g, et, run_out, lanes);
    else
      dd_lanes<false>(g, et, run_out, lanes);
    if (full)
      for (std::size_t q = 0; q < kLaneRun; q += 8) _mm512_storeu_pd(g.cspring + b + q, _mm512_load_pd(lanes.spring + q));
    else
      std::memcpy(g.cspring + b, lanes.spring, n * sizeof(double));
    dd_sum(et, n, s);
    dd_scatter(g, g.ebody, b, n, run_out, sc);
  }
}
[[gnu::target("arch=x86-64-v3")]] void dd_chunk_v3(const DdArgs& g, std::size_t c0, std::size_t c1, DdSums& s,
                                                   Scatter& sc) {
  dd_chunk_body(g, c0, c1, s, sc);
}

// The disk-capsule pass without rolling resistance, vectorised as the disk-disk pass is:
// respond() and closest_on_segment() spelt out without branches, lane by lane, so each
// contact's force, torques and spring are the scalar pass's bits. Its energy terms are then
// summed one contact after another into the chunk's sums, as the scalar pass sums them
// (adding a 0 where it adds nothing, and a -0.0 ratio for an open contact, changes no sum).
// The capsules (a wheel's rim and lugs, walls) are few, so their fields are gathered.
struct DcArgs {
  const double *ax, *ay, *bx, *by, *r;  // capsule core segments and radii
  const std::uint32_t* body;            // capsule's body
  const double *body_x, *body_y, *body_vx, *body_vy, *body_w;
};

// Contact q between side a's disk (x, y, r) on body (bx, by) moving at (vx, vy, w) and the
// capsule from (ax, ay) to (ex, ey) of radius rk on body (bxj, byj) moving at (vxj, vyj, wj).
[[gnu::always_inline]] inline void dc_law(std::size_t q, double xi, double yi, double ri, double bxi, double byi,
                                          double vxi, double vyi, double wi, double ax, double ay, double ex,
                                          double ey, double rk, double bxj, double byj, double vxj, double vyj,
                                          double wj, double kn, double ks, double mu, double cn, double cs,
                                          double hiks, double dt_hist, double step_dt, bool age, const DdOut& o) {
  // The point of the core segment closest to the disk centre (closest_on_segment()).
  const double ux = ex - ax, uy = ey - ay;
  const double len2 = ux * ux + uy * uy;
  const double along = ((xi - ax) * ux + (yi - ay) * uy) / len2;  // every lane divides; a point segment picks 0
  const double t = len2 > 0 ? (along < 0.0 ? 0.0 : (1.0 < along ? 1.0 : along)) : 0.0;
  const double dx = (ax + t * ux) - xi, dy = (ay + t * uy) - yi;
  const double d2 = dx * dx + dy * dy, rs = ri + rk;
  const bool touching = d2 < rs * rs;
  const LaneGap g = lane_gap(d2);
  const double nx = g.apart ? dx * g.inv : 0.0, ny = g.apart ? dy * g.inv : -1.0;
  const double u = rs - g.d;
  const double arm = ri - 0.5 * u;
  const double px = xi + arm * nx, py = yi + arm * ny;
  const double old = o.cspring[q];
  const LaneLaw l = lane_law(px, py, nx, ny, u, touching, bxi, byi, vxi, vyi, wi, bxj, byj, vxj, vyj, wj, kn, ks, mu,
                             cn, cs, dt_hist, old);
  // An open contact's force is the scalar pass's -0 n + 0 t, signed zeros and all: the kept
  // records are part of the saved state.
  o.out[q] = l.fx;
  o.out[kBlock + q] = l.fy;
  o.out[2 * kBlock + q] = l.ta;
  o.out[3 * kBlock + q] = l.tb;
  o.cspring[q] = age ? l.next : old;
  lane_energy(q, l, touching, u, u / ri, old, kn, cn, cs, hiks, step_dt, o);
}

// The disks' records and the contacts' own fields for a run of disk-capsule contacts.
struct DcLanes {
  alignas(64) double f[8][kLaneRun];  // side a: x, y, r, body x, body y, vx, vy, w
  alignas(64) double csm[kLaneRun];
  alignas(64) double spring[kLaneRun];
  std::int64_t pair[kLaneRun];  // 8 bytes, as wide as the doubles (see EnergyTerms)
  std::int64_t cap[kLaneRun];
  std::int64_t body[kLaneRun];  // the capsule's
};

[[gnu::target("arch=x86-64-v4"), gnu::always_inline]] inline void dc_lanes(const DdArgs& g, const DcArgs& k,
                                                                          EnergyTerms& et, double* run_out,
                                                                          DcLanes& lanes) {
  const std::int64_t* __restrict cpair = lanes.pair;
  const std::int64_t* __restrict ccap = lanes.cap;
  const std::int64_t* __restrict cbody = lanes.body;
  const double* __restrict csm = lanes.csm;
  const double* __restrict pkn = g.kn;
  const double* __restrict pks = g.ks;
  const double* __restrict pmu = g.mu;
  const double* __restrict pcn = g.cn;
  const double* __restrict pcs = g.cs;
  const double* __restrict phiks = g.hiks;
  const double* __restrict kax = k.ax;
  const double* __restrict kay = k.ay;
  const double* __restrict kbx = k.bx;
  const double* __restrict kby = k.by;
  const double* __restrict kr = k.r;
  const double* __restrict bx = k.body_x;
  const double* __restrict by = k.body_y;
  const double* __restrict bvx = k.body_vx;
  const double* __restrict bvy = k.body_vy;
  const double* __restrict bw = k.body_w;
  const DdOut o{lanes.spring, run_out, et.elastic, et.damp, et.fric, et.ratio, et.touching};
  const double dt_hist = g.dt_hist, step_dt = g.step_dt;
  const bool age = dt_hist > 0;
  const auto& f = lanes.f;
  const double* __restrict xi = f[0];
  const double* __restrict yi = f[1];
  const double* __restrict ri = f[2];
  const double* __restrict bxi = f[3];
  const double* __restrict byi = f[4];
  const double* __restrict vxi = f[5];
  const double* __restrict vyi = f[6];
  const double* __restrict wi = f[7];
#pragma omp simd
  for (std::size_t q = 0; q < kLaneRun; ++q) {
    const std::int64_t p = cpair[q], c = ccap[q], b = cbody[q];
    dc_law(q, xi[q], yi[q], ri[q], bxi[q], byi[q], vxi[q], vyi[q], wi[q], kax[c], kay[c], kbx[c], kby[c], kr[c], bx[b],
           by[b], bvx[b], bvy[b], bw[b], pkn[p], pks[p], pmu[p], pcn[p] * csm[q], pcs[p] * csm[q], phiks[p], dt_hist,
           step_dt, age, o);
  }
}

// Disk-capsule contacts [c0, c1) of the contact list (the disk-disk ones come first), their
// energy terms added into s one contact after another, as respond() adds them.
[[gnu::target("arch=x86-64-v4")]] void dc_chunk_v4(const DdArgs& g, const DcArgs& k, std::size_t c0, std::size_t c1,
                                                   LaneSums& s, Scatter& sc) {
  EnergyTerms et;
  DcLanes lanes;
  alignas(64) double run_out[4 * kBlock];
  for (std::size_t b = c0; b < c1; b += kLaneRun) {
    const std::size_t n = std::min(kLaneRun, c1 - b);
    for (std::size_t q = 0; q < kLaneRun; q += 8) {
      std::uint32_t ia[8];  // a short run repeats its last contact
      for (std::size_t j = 0; j < 8; ++j) ia[j] = g.ca[b + std::min(q + j, n - 1)];
      records_to_lanes(g.rec, ia, lanes.f, q);
    }
    for (std::size_t q = 0; q < kLaneRun; ++q) {
      const std::size_t c = b + std::min(q, n - 1);
      lanes.csm[q] = g.csm[c], lanes.spring[q] = g.cspring[c], lanes.pair[q] = g.cpair[c];
      lanes.cap[q] = g.cb[c], lanes.body[q] = k.body[g.cb[c]];
    }
    dc_lanes(g, k, et, run_out, lanes);
    std::memcpy(g.cspring + b, lanes.spring, n * sizeof(double));
    for (std::size_t q = 0; q < n; ++q) {
      s.elastic += et.elastic[q], s.damp += et.damp[q], s.fric += et.fric[q];
      s.max_ratio = std::max(s.max_ratio, et.ratio[q]), s.sum_ratio += et.ratio[q], s.touching += et.touching[q];
    }
    dd_scatter(g, k.body, b, n, run_out, sc);
  }
}
#endif

// The vectorised pass for an instruction set, or nullptr for the scalar pass. Without
// AVX-512 the scalar pass is the faster (measured: regolith bench --isa), so it is the
// automatic choice there.
using DdChunkFn = void (*)(const DdArgs&, std::size_t, std::size_t, DdSums&, Scatter&);

bool cpu_has(KernelIsa isa) {
#ifdef REGOLITH_KERNEL_CLONES
  __builtin_cpu_init();
  if (isa == KernelIsa::avx512)
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
  if (isa == KernelIsa::avx2)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2");
#endif
  return isa == KernelIsa::scalar || isa == KernelIsa::automatic;
}

DdChunkFn dd_chunk_for([[maybe_unused]] KernelIsa isa) {
#ifdef REGOLITH_KERNEL_CLONES
  if (isa == KernelIsa::automatic) isa = cpu_has(KernelIsa::avx512) ? KernelIsa::avx512 : KernelIsa::scalar;
  if (isa == KernelIsa::avx512) return dd_chunk_v4;
  if (isa == KernelIsa::avx2) return dd_chunk_v3;
#endif
  return nullptr;
}

struct KernelChoice {
  std::atomic<bool> made{false};
  std::atomic<DdChunkFn> fn{nullptr};
};
KernelChoice g_kernel;  // chosen on first use, or by set_kernel_isa()

DdChunkFn dd_chunk() {
  if (!g_kernel.made.load(std::memory_order_acquire)) {
    g_kernel.fn.store(dd_chunk_for(KernelIsa::automatic), std::memory_order_relaxed);
    g_kernel.made.store(true, std::memory_order_release);
  }
  return g_kernel.fn.load(std::memory_order_relaxed);
}

}  // namespace

void set_kernel_isa(KernelIsa isa) {
  g_kernel.fn.store(dd_chunk_for(isa), std::memory_order_relaxed);
  g_kernel.made.store(true, std::memory_order_release);
}

KernelIsa kernel_isa() {
#ifdef REGOLITH_KERNEL_CLONES
  const DdChunkFn f = dd_chunk();
  if (f == dd_chunk_v4) return KernelIsa::avx512;
  if (f == dd_chunk_v3) return KernelIsa::avx2;
#endif
  return KernelIsa::scalar;
}

bool kernel_isa_supported(KernelIsa isa) { return cpu_has(isa); }

void World::compute_forces(bool update_history) {
  if (pair_consts_.size() != materials_.pairs().size()) {
    pair_consts_.clear();
    for (const PairParams& p : materials_.pairs()) pair_consts_.push_back(pair_consts(p));
    // The same constants pair-major for the vectorised pass: kn, ks, mu, cn, cs, 1/(2 ks).
    const std::size_t np = pair_consts_.size();
    pair_soa_.assign(6 * np, 0.0);
    for (std::size_t k = 0; k < np; ++k) {
      const PairConsts& c = pair_consts_[k];
      pair_soa_[k] = c.kn, pair_soa_[np + k] = c.ks, pair_soa_[2 * np + k] = c.mu;
      pair_soa_[3 * np + k] = c.cn_per_sqrt_m, pair_soa_[4 * np + k] = c.cs_per_sqrt_m, pair_soa_[5 * np + k] = c.half_inv_ks;
    }
  }
  const std::vector<PairConsts>& pcs = pair_consts_;
  const double dt = update_history ? dt_ : 0.0;  // a first evaluation neither ages history nor dissipates
  const std::size_t n = ct_a_.size();
  const std::size_t n_cap = n - n_dd_;
  const std::size_t chunks_dd = chunk_count(n_dd_);
  const std::size_t chunks = chunks_dd + chunk_count(n_cap);
  if (partial_.size() < chunks) partial_.resize(chunks);
  std::vector<Partial>& acc = partial_;
  for (std::size_t k = 0; k < chunks; ++k) acc[k].elastic = acc[k].damp = acc[k].fric = acc[k].max_ratio = acc[k].sum_ratio = 0, acc[k].touching = 0;

  // Raw pointers: the loops store doubles, which the compiler must otherwise assume may
  // alias every double member it reads.
  const DiskRecord* __restrict disk = disk_.data();
  const std::uint32_t* __restrict ebody = ex_body_.data();
  const double* __restrict bx = bx_.data();
  const double* __restrict by = by_.data();
  const double* __restrict bvx = bvx_.data();
  const double* __restrict bvy = bvy_.data();
  const double* __restrict bw = bw_.data();
  const std::uint32_t* __restrict ca = ct_a_.data();
  const std::uint32_t* __restrict cb = ct_b_.data();
  const std::uint16_t* __restrict cpair = ct_pair_.data();
  const double* __restrict csm = ct_sqrt_meff_.data();
  double* __restrict cspring = ct_spring_.data();
  double* __restrict croll = ct_roll_.data();
  const bool keep = keep_contact_forces_;
  if (keep) ct_out_.resize(n);
  ContactOut* __restrict out = keep ? ct_out_.data() : nullptr;
  // Each body's force and torque start from zero (the step's first pass over the bodies
  // clears them once it has used them); the chunks add their contacts into them.
  if (!forces_cleared_)
    for_chunks(exec(), bx_.size(), [this](std::size_t, std::size_t b0, std::size_t b1) { clear_forces(b0, b1); });
  forces_cleared_ = false;
  const auto scatter = [this](std::size_t chunk) {
    return Scatter{bforce_.data(), slot_.data(), ct_defer_.data(), defer_base_[chunk]};
  };
  const double step_dt = dt_;
  // Captured by value: pointers held in the closure would be reloaded on every iteration.
  auto dd = [=, &acc, &pcs]<bool kRolling>(std::size_t chunk, std::size_t c0, std::size_t c1) {
    LaneSums lanes[kLanes];  // local: a heap struct may alias the outputs
    Scatter sc = scatter(chunk);
    for (std::size_t c = c0; c < c1; ++c) {
      LaneSums& a = lanes[(c - c0) % kLanes];
      const std::uint32_t i = ca[c], j = cb[c];
      const double dx = disk[j].x - disk[i].x, dy = disk[j].y - disk[i].y;
      const double d2 = dx * dx + dy * dy, ri = disk[i].r, rj = disk[j].r, rs = ri + rj;
      if (d2 >= rs * rs) {
        // Open: no force; a spring left from an earlier touch is released.
        const double old = cspring[c];
        if (old != 0.0) {
          a.fric += old * old * pcs[cpair[c]].half_inv_ks;
          if (dt > 0) cspring[c] = 0.0;
        }
        sc.put(c, ebody[i], ebody[j], 0.0, 0.0, 0.0, 0.0);
        if (keep) out[c] = {0.0, 0.0, {0.0, 0.0}};
        if constexpr (kRolling) {
          const double rold = croll[c];
          if (rold != 0.0) {
            const PairParams& p = pcs[cpair[c]].p;
            const double rr = ri * rj / rs;
            const double kr = p.rolling_stiffness_coeff * p.kn * p.rolling_friction * p.rolling_friction * rr * rr;
            if (p.rolling == RollingModel::elastic_plastic && kr > 0) a.fric += rold * rold * 0.5 / kr;
            if (dt > 0) croll[c] = 0.0;
          }
        }
        continue;
      }
      const double d = std::sqrt(d2);
      const double inv = d > 0 ? 1.0 / d : 0.0;
      const double nx = d > 0 ? dx * inv : 1.0, ny = dy * inv;
      const double u = rs - d;
      const double arm = ri - 0.5 * u;
      const double px = disk[i].x + arm * nx, py = disk[i].y + arm * ny;
      const std::uint32_t bi = ebody[i], bj = ebody[j];
      // Contact-point velocities v + w x (p - X).
      const double vrx = (bvx[bi] - bw[bi] * (py - by[bi])) - (bvx[bj] - bw[bj] * (py - by[bj]));
      const double vry = (bvy[bi] + bw[bi] * (px - bx[bi])) - (bvy[bj] + bw[bj] * (px - bx[bj]));
      double fx, fy, mr = 0;
      respond<kRolling>(pcs[cpair[c]], csm[c], true, nx, ny, u, vrx, vry, bw[bi] - bw[bj], ri * rj / rs,
                        u / std::min(ri, rj), step_dt, dt, cspring[c], kRolling ? &croll[c] : nullptr, fx, fy, &mr, a);
      // Torques about each body's centre: (p - X) x F, and the rolling torque.
      const double ta = (px - bx[bi]) * fy - (py - by[bi]) * fx + mr;
      const double tb = -((px - bx[bj]) * fy - (py - by[bj]) * fx) - mr;
      sc.put(c, bi, bj, fx, fy, ta, tb);
      if (keep) out[c] = {fx, fy, {ta, tb}};
    }
    close_lanes(field_major(lanes), acc[chunk]);
  };
  auto dc = [&]<bool kRolling>(std::size_t chunk, std::size_t q0, std::size_t q1) {
    Partial& a = acc[chunks_dd + chunk];
    Scatter sc = scatter(chunks_dd + chunk);
    for (std::size_t q = q0; q < q1; ++q) {
      const std::size_t c = n_dd_ + q;
      const std::uint32_t i = ct_a_[c], k = ct_b_[c];
      // Closest point of the capsule's core segment to the disk centre.
      const DiskRecord& di = disk_[i];
      const Point near = closest_on_segment(di.x, di.y, cp_ax_[k], cp_ay_[k], cp_bx_[k], cp_by_[k]);
      const double dx = near.x - di.x, dy = near.y - di.y;
      const double d2 = dx * dx + dy * dy, rs = di.r + cp_r_[k];
      const bool touching = d2 < rs * rs;
      const double d = std::sqrt(d2);
      const double inv = d > 0 ? 1.0 / d : 0.0;
      const double nx = d > 0 ? dx * inv : 0.0, ny = d > 0 ? dy * inv : -1.0;
      const double u = rs - d;
      const double arm = di.r - 0.5 * u;
      const double px = di.x + arm * nx, py = di.y + arm * ny;
      const std::uint32_t bi = ex_body_[i], bj = cp_body_[k];
      const double vrx = (bvx_[bi] - bw_[bi] * (py - by_[bi])) - (bvx_[bj] - bw_[bj] * (py - by_[bj]));
      const double vry = (bvy_[bi] + bw_[bi] * (px - bx_[bi])) - (bvy_[bj] + bw_[bj] * (px - bx_[bj]));
      // Against a capsule the rolling radius is the disk's (the capsule counts as flat).
      double fx, fy, mr = 0;
      respond<kRolling>(pcs[ct_pair_[c]], ct_sqrt_meff_[c], touching, nx, ny, u, vrx, vry, bw_[bi] - bw_[bj], di.r,
                        u / di.r, dt_, dt, ct_spring_[c], kRolling ? &ct_roll_[c] : nullptr, fx, fy, &mr, a);
      const double ta = (px - bx_[bi]) * fy - (py - by_[bi]) * fx + mr;
      const double tb = -((px - bx_[bj]) * fy - (py - by_[bj]) * fx) - mr;
      sc.put(c, bi, bj, fx, fy, ta, tb);
      if (keep) ct_out_[c] = {fx, fy, {ta, tb}};
    }
  };
  // The disk-disk and the disk-capsule chunks run as one set of tasks: only a body's first
  // chunk adds into it directly, whichever kind that chunk is.
  const auto both = [&](auto&& dd_chunk_fn, auto&& dc_chunk_fn) { for_chunks(exec(), n_dd_, dd_chunk_fn, n_cap, dc_chunk_fn); };
  const DdChunkFn kernel = dd_chunk();
  if (rolling_on_) {
    both([&](std::size_t k, std::size_t b, std::size_t e) { dd.template operator()<true>(k, b, e); },
         [&](std::size_t k, std::size_t b, std::size_t e) { dc.template operator()<true>(k, b, e); });
  } else if (!kernel) {
    both([&](std::size_t k, std::size_t b, std::size_t e) { dd.template operator()<false>(k, b, e); },
         [&](std::size_t k, std::size_t b, std::size_t e) { dc.template operator()<false>(k, b, e); });
  } else {
    const std::size_t np = pcs.size();
    const DdArgs g{ca, cb, cpair, csm, cspring, reinterpret_cast<double*>(out),
                   pair_soa_.data(), pair_soa_.data() + np, pair_soa_.data() + 2 * np, pair_soa_.data() + 3 * np,
                   pair_soa_.data() + 4 * np, pair_soa_.data() + 5 * np, dt, step_dt,
                   disk_.data(), ebody};
    const auto dd_chunk_fn = [&](std::size_t k, std::size_t b, std::size_t e) {
      DdSums s;
      Scatter sc = scatter(k);
      kernel(g, b, e, s, sc);
      close_lanes(s, acc[k]);
    };
#ifdef REGOLITH_KERNEL_CLONES
    if (kernel == dd_chunk_v4) {
      const DcArgs caps{cp_ax_.data(), cp_ay_.data(), cp_bx_.data(), cp_by_.data(), cp_r_.data(), cp_body_.data(),
                        bx, by, bvx, bvy, bw};
      both(dd_chunk_fn, [&](std::size_t k, std::size_t b, std::size_t e) {
        LaneSums s;
        Scatter sc = scatter(chunks_dd + k);
        dc_chunk_v4(g, caps, n_dd_ + b, n_dd_ + e, s, sc);
        Partial& a = acc[chunks_dd + k];
        a.elastic = s.elastic, a.damp = s.damp, a.fric = s.fric, a.max_ratio = s.max_ratio, a.sum_ratio = s.sum_ratio;
        a.touching = s.touching;
      });
    } else
#endif
      both(dd_chunk_fn, [&](std::size_t k, std::size_t b, std::size_t e) { dc.template operator()<false>(k, b, e); });
  }
  contact_forces_kept_ = keep;

  double elastic = 0, damp = 0, fric = 0, max_ratio = 0, sum_ratio = 0;
  std::int64_t touching = 0;
  for (std::size_t k = 0; k < chunks; ++k) {
    const Partial& a = acc[k];
    elastic += a.elastic;
    damp += a.damp;
    fric += a.fric;
    max_ratio = std::max(max_ratio, a.max_ratio);
    sum_ratio += a.sum_ratio;
    touching += a.touching;
  }
  energy_.elastic = elastic + bond_elastic_;
  if (update_history) {
    energy_.dissipated_damping += damp;
    energy_.dissipated_friction += fric;
  }
  counters_.touching = touching;
  counters_.max_overlap_ratio = max_ratio;
  counters_.mean_overlap_ratio = touching > 0 ? sum_ratio / static_cast<double>(touching) : 0.0;
  forces_valid_ = true;
}

void World::add_deferred(std::size_t b0, std::size_t b1) {
  // The slots' terms, each body's in contact order, after what its first chunk added.
  const std::uint32_t* __restrict body = defer_body_.data();
  const std::uint32_t* __restrict begin = defer_begin_.data();
  const std::uint32_t* __restrict slots = defer_slot_.data();
  const double* __restrict slot = slot_.data();
  ForceRecord* __restrict force = bforce_.data();
  const auto k0 = static_cast<std::size_t>(std::lower_bound(defer_body_.begin(), defer_body_.end(), b0) - defer_body_.begin());
  for (std::size_t k = k0; k < defer_body_.size() && body[k] < b1; ++k) {
    const std::uint32_t b = body[k];
    ForceRecord& f = force[b];
    double x = f.fx, y = f.fy, t = f.tq;
    for (std::uint32_t r = begin[k]; r < begin[k + 1]; ++r) {
      const double* q = slot + 3 * std::size_t{slots[r]};
      x += q[0], y += q[1], t += q[2];
    }
    f.fx = x, f.fy = y, f.tq = t;
  }
}

void World::finish_forces(bool kick) {
  // Each chunk of bodies takes its held-back terms, then (with kick) its second half-kick
  // while its bodies are in cache.
  const std::size_t nb = bx_.size();
  partial_.resize(std::max(partial_.size(), chunk_count(nb)));
  for_chunks(exec(), nb, [this, kick](std::size_t chunk, std::size_t b0, std::size_t b1) {
    add_deferred(b0, b1);
    if (kick) kick_second_half(chunk, b0, b1);
  });
}

void World::keep_contact_forces(bool on) {
  keep_contact_forces_ = on;
  if (!on && !ct_out_.empty()) {
    std::vector<ContactOut>().swap(ct_out_);
    contact_forces_kept_ = false;
  }
}

std::vector<World::ContactView> World::touching_contacts() const {
  if (!contact_forces_kept_)
    throw std::logic_error(keep_contact_forces_ ? "touching_contacts: no force evaluation since the contact list was built; step first"
                                                : "touching_contacts: contact forces are not kept (keep_contact_forces(true), then step)");
  std::vector<ContactView> out;
  for (std::size_t c = 0; c < ct_a_.size(); ++c) {
    const ContactOut& o = ct_out_[c];
    if (o.fx == 0.0 && o.fy == 0.0) continue;
    // The contact point, from the geometry: on the line of centres (or to the capsule's
    // closest point), R_a - u/2 from the disk's centre.
    const std::uint32_t i = ct_a_[c], k = ct_b_[c];
    double qx, qy, rb;
    const DiskRecord& a = disk_[i];
    if (c < n_dd_) {
      qx = disk_[k].x, qy = disk_[k].y, rb = disk_[k].r;
    } else {
      const Point q = closest_on_segment(a.x, a.y, cp_ax_[k], cp_ay_[k], cp_bx_[k], cp_by_[k]);
      qx = q.x, qy = q.y, rb = cp_r_[k];
    }
    const double dx = qx - a.x, dy = qy - a.y, d = std::hypot(dx, dy);
    const double u = a.r + rb - d, arm = a.r - 0.5 * u;
    const double px = d > 0 ? a.x + arm * dx / d : a.x, py = d > 0 ? a.y + arm * dy / d : a.y;
    out.push_back({static_cast<int>(i), static_cast<int>(k), c >= n_dd_, o.fx, o.fy, px, py});
  }
  return out;
}

}  // namespace dem
