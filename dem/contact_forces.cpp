// The force pass: every contact computes its force from the law in contact_law.hpp, then
// every body gathers its contacts in a fixed order (bit-identical for any thread count).
#include <algorithm>
#include <cmath>

#include "dem/contact_law.hpp"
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
        if (std::fabs(rnext) >= pc.p.rolling_friction * r_roll * fn && rnext != 0.0)
          acc.fric += -m * w_rel * dt - (rnext * rnext - rold * rold) * half_inv_kr;
      } else {
        acc.fric += rold * rold * half_inv_kr;
      }
    } else if (touching) {
      acc.fric += -m * w_rel * dt;
    }
  }
}

}  // namespace

void World::compute_forces(bool update_history) {
  if (pair_consts_.size() != materials_.pairs().size()) {
    pair_consts_.clear();
    for (const PairParams& p : materials_.pairs()) pair_consts_.push_back(pair_consts(p));
  }
  const std::vector<PairConsts>& pcs = pair_consts_;
  const double dt = update_history ? dt_ : 0.0;  // a first evaluation neither ages history nor dissipates
  const std::size_t n = ct_a_.size();
  const std::size_t n_cap = n - n_dd_;
  const std::size_t chunks_dd = chunk_count(n_dd_);
  const std::size_t chunks = chunks_dd + chunk_count(n_cap);
  if (partial_.size() < chunks) partial_.resize(chunks);
  std::vector<Partial>& acc = partial_;
  for (std::size_t k = 0; k < chunks; ++k) acc[k].elastic = acc[k].damp = acc[k].fric = acc[k].max_ratio = 0, acc[k].touching = 0;

  auto dd = [&]<bool kRolling>(std::size_t chunk, std::size_t c0, std::size_t c1) {
    Partial& a = acc[chunk];
    for (std::size_t c = c0; c < c1; ++c) {
      const std::uint32_t i = ct_a_[c], j = ct_b_[c];
      const double dx = ex_x_[j] - ex_x_[i], dy = ex_y_[j] - ex_y_[i];
      const double d2 = dx * dx + dy * dy, rs = ex_r_[i] + ex_r_[j];
      const bool touching = d2 < rs * rs;
      const double d = std::sqrt(d2);
      const double inv = d > 0 ? 1.0 / d : 0.0;
      const double nx = d > 0 ? dx * inv : 1.0, ny = dy * inv;
      const double u = rs - d;
      const double arm = ex_r_[i] - 0.5 * u;
      const double px = ex_x_[i] + arm * nx, py = ex_y_[i] + arm * ny;
      const std::uint32_t bi = ex_body_[i], bj = ex_body_[j];
      // Contact-point velocities v + w x (p - X).
      const double vrx = (bvx_[bi] - bw_[bi] * (py - by_[bi])) - (bvx_[bj] - bw_[bj] * (py - by_[bj]));
      const double vry = (bvy_[bi] + bw_[bi] * (px - bx_[bi])) - (bvy_[bj] + bw_[bj] * (px - bx_[bj]));
      const double ri = ex_r_[i], rj = ex_r_[j];
      respond<kRolling>(pcs[ct_pair_[c]], ct_sqrt_meff_[c], touching, nx, ny, u, vrx, vry, bw_[bi] - bw_[bj],
                        ri * rj / rs, u / std::min(ri, rj), dt_, dt, ct_spring_[c],
                        kRolling ? &ct_roll_[c] : nullptr, ct_fx_[c], ct_fy_[c], kRolling ? &ct_mr_[c] : nullptr, a);
      ct_px_[c] = px;
      ct_py_[c] = py;
    }
  };
  auto dc = [&]<bool kRolling>(std::size_t chunk, std::size_t q0, std::size_t q1) {
    Partial& a = acc[chunks_dd + chunk];
    for (std::size_t q = q0; q < q1; ++q) {
      const std::size_t c = n_dd_ + q;
      const std::uint32_t i = ct_a_[c], k = ct_b_[c];
      // Closest point of the capsule's core segment to the disk centre.
      const double ux = cp_bx_[k] - cp_ax_[k], uy = cp_by_[k] - cp_ay_[k];
      const double len2 = ux * ux + uy * uy;
      const double s = len2 > 0 ? std::clamp(((ex_x_[i] - cp_ax_[k]) * ux + (ex_y_[i] - cp_ay_[k]) * uy) / len2, 0.0, 1.0) : 0.0;
      const double dx = cp_ax_[k] + s * ux - ex_x_[i], dy = cp_ay_[k] + s * uy - ex_y_[i];
      const double d2 = dx * dx + dy * dy, rs = ex_r_[i] + cp_r_[k];
      const bool touching = d2 < rs * rs;
      const double d = std::sqrt(d2);
      const double inv = d > 0 ? 1.0 / d : 0.0;
      const double nx = d > 0 ? dx * inv : 0.0, ny = d > 0 ? dy * inv : -1.0;
      const double u = rs - d;
      const double arm = ex_r_[i] - 0.5 * u;
      const double px = ex_x_[i] + arm * nx, py = ex_y_[i] + arm * ny;
      const std::uint32_t bi = ex_body_[i], bj = cp_body_[k];
      const double vrx = (bvx_[bi] - bw_[bi] * (py - by_[bi])) - (bvx_[bj] - bw_[bj] * (py - by_[bj]));
      const double vry = (bvy_[bi] + bw_[bi] * (px - bx_[bi])) - (bvy_[bj] + bw_[bj] * (px - bx_[bj]));
      // Against a capsule the rolling radius is the disk's (the capsule counts as flat).
      respond<kRolling>(pcs[ct_pair_[c]], ct_sqrt_meff_[c], touching, nx, ny, u, vrx, vry, bw_[bi] - bw_[bj], ex_r_[i],
                        u / ex_r_[i], dt_, dt, ct_spring_[c], kRolling ? &ct_roll_[c] : nullptr, ct_fx_[c],
                        ct_fy_[c], kRolling ? &ct_mr_[c] : nullptr, a);
      ct_px_[c] = px;
      ct_py_[c] = py;
    }
  };
  if (rolling_on_) {
    for_chunks(exec(), n_dd_, [&](std::size_t k, std::size_t b, std::size_t e) { dd.template operator()<true>(k, b, e); });
    for_chunks(exec(), n_cap, [&](std::size_t k, std::size_t b, std::size_t e) { dc.template operator()<true>(k, b, e); });
  } else {
    for_chunks(exec(), n_dd_, [&](std::size_t k, std::size_t b, std::size_t e) { dd.template operator()<false>(k, b, e); });
    for_chunks(exec(), n_cap, [&](std::size_t k, std::size_t b, std::size_t e) { dc.template operator()<false>(k, b, e); });
  }

  // Gather: F = sum of +-f, torque = sum of (p - X) x (+-f) (+ rolling torque).
  const std::size_t nb = bx_.size();
  for_chunks(exec(), nb, [&](std::size_t, std::size_t b0, std::size_t b1) {
    for (std::size_t b = b0; b < b1; ++b) {
      double fx = 0, fy = 0, tq = 0;
      for (std::uint32_t r = bref_begin_[b]; r < bref_begin_[b + 1]; ++r) {
        const std::uint32_t c = bref_[r] >> 1;
        const double sgn = (bref_[r] & 1u) ? -1.0 : 1.0;
        const double cfx = sgn * ct_fx_[c], cfy = sgn * ct_fy_[c];
        fx += cfx;
        fy += cfy;
        tq += (ct_px_[c] - bx_[b]) * cfy - (ct_py_[c] - by_[b]) * cfx;
        if (rolling_on_) tq += sgn * ct_mr_[c];
      }
      bfx_[b] = fx;
      bfy_[b] = fy;
      btq_[b] = tq;
    }
  });

  double elastic = 0, damp = 0, fric = 0, max_ratio = 0;
  std::int64_t touching = 0;
  for (std::size_t k = 0; k < chunks; ++k) {
    const Partial& a = acc[k];
    elastic += a.elastic;
    damp += a.damp;
    fric += a.fric;
    max_ratio = std::max(max_ratio, a.max_ratio);
    touching += a.touching;
  }
  energy_.elastic = elastic;
  if (update_history) {
    energy_.dissipated_damping += damp;
    energy_.dissipated_friction += fric;
  }
  counters_.touching = touching;
  counters_.max_overlap_ratio = max_ratio;
  forces_valid_ = true;
}

std::vector<World::ContactView> World::touching_contacts() const {
  std::vector<ContactView> out;
  for (std::size_t c = 0; c < ct_a_.size(); ++c) {
    if (ct_fx_[c] == 0.0 && ct_fy_[c] == 0.0) continue;
    out.push_back({static_cast<int>(ct_a_[c]), static_cast<int>(ct_b_[c]), c >= n_dd_, ct_fx_[c], ct_fy_[c], ct_px_[c],
                   ct_py_[c]});
  }
  return out;
}

}  // namespace dem
