// The contact law of PAPER.md §2.2 as small stateless functions: linear normal spring and
// dashpot without tension, incremental tangential spring and dashpot under a Coulomb cap,
// optional rolling resistance. The force kernels call these; tests drive them directly.
#pragma once

#include <algorithm>
#include <cmath>

#include "dem/material.hpp"

namespace dem {

// c = 2 zeta sqrt(m_eff k): the dashpot that gives damping ratio zeta to a spring k
// between two bodies of effective mass m_eff = m_i m_j / (m_i + m_j).
inline double damping_coefficient(double zeta, double m_eff, double k) { return 2.0 * zeta * std::sqrt(m_eff * k); }

// F_n = k_n u + c_n v_n, clipped at 0 ("non-tensile link"). u > 0 is the overlap (m),
// v_n = du/dt the approach speed (m/s). Returns N per m.
inline double normal_force(double kn, double cn, double overlap, double vn) {
  const double f = kn * overlap + cn * vn;
  return f > 0.0 ? f : 0.0;
}

struct TangentialForce {
  double force;   // total tangential force on the first body along t, N/m
  double spring;  // new spring history, N/m
  bool sliding;   // the Coulomb cap is active
};

// Trial F_s = F_s,old - k_s v_s dt - c_s v_s; if |F_s| > mu F_n then F_s = mu F_n sign(F_s).
// The history carries the spring part only, so the dashpot does not accumulate. While the
// cap acts the spring is clamped to it with its own sign: a dashpot that pushes the total
// over the cap must not flip the stored spring to the opposite limit (that would create
// spring energy from nothing). v_s is the sliding speed of the first body relative to the
// second along t.
inline TangentialForce tangential_force(double ks, double cs, double mu, double fn, double spring_old,
                                        double vs, double dt) {
  const double spring = spring_old - ks * vs * dt;
  const double trial = spring - cs * vs;
  const double cap = mu * fn;
  const bool sliding = std::fabs(trial) > cap;
  const double f = sliding ? std::copysign(cap, trial) : trial;
  return {f, sliding ? std::clamp(spring, -cap, cap) : spring, sliding};
}

struct RollingTorque {
  double torque;  // on the first body, N m/m
  double spring;  // new rolling-spring history, N m/m
};

// Rolling resistance between two elements with rolling radius R_r = R_i R_j / (R_i + R_j)
// (R_r = R_i against a flat wall) and relative spin w_rel = w_i - w_j (rad/s).
// Full mobilisation torque M_m = mu_r R_r F_n.
inline RollingTorque rolling_torque(const PairParams& p, double r_roll, double fn, double spring_old, double w_rel,
                                    double dt) {
  const double cap = p.rolling_friction * r_roll * fn;
  if (p.rolling == RollingModel::constant) {
    const double m = w_rel > 0 ? -cap : (w_rel < 0 ? cap : 0.0);
    return {m, 0.0};
  }
  if (p.rolling == RollingModel::elastic_plastic) {
    const double kr = p.rolling_stiffness_coeff * p.kn * p.rolling_friction * p.rolling_friction * r_roll * r_roll;
    const double trial = spring_old - kr * w_rel * dt;
    const double m = std::fabs(trial) > cap ? std::copysign(cap, trial) : trial;
    return {m, m};
  }
  return {0.0, 0.0};
}

// Per-pair constants hoisted out of the force loop: c = cn_per_sqrt_m * sqrt(m_eff).
struct PairConsts {
  double kn, ks, mu, cn_per_sqrt_m, cs_per_sqrt_m, half_inv_ks;
  PairParams p;
};

inline PairConsts pair_consts(const PairParams& p) {
  return {p.kn, p.ks, p.friction, 2.0 * p.zeta_n * std::sqrt(p.kn), 2.0 * p.zeta_t * std::sqrt(p.ks),
          p.ks > 0 ? 0.5 / p.ks : 0.0, p};
}

namespace closed_form {

// Normal impact of the linear spring-dashpot, m_eff u'' + c u' + k u = 0, u(0) = 0,
// u'(0) = v0, omega0 = sqrt(k/m_eff), damping ratio zeta < 1.
//
// Unclipped law: the contact ends when u returns to 0, after t = pi/omega_d, with
// e = exp(-zeta pi / sqrt(1 - zeta^2)).
inline double restitution_unclipped(double zeta) { return std::exp(-zeta * M_PI / std::sqrt(1.0 - zeta * zeta)); }
inline double contact_time_unclipped(double zeta, double omega0) {
  return M_PI / (omega0 * std::sqrt(1.0 - zeta * zeta));
}

// No-tension law: the contact ends when the total force k u + c u' reaches 0 (u'' = 0),
// before u does (Schwager & Poeschel, Granular Matter 9, 465 (2007); the same "the contact
// ends when the force vanishes" argument as their Phys. Rev. E 78, 051304 (2008)). Solving
// u''(t_c) = 0 for the damped sine u = (v0/omega_d) exp(-zeta omega0 t) sin(omega_d t):
// omega_d t_c = pi - atan(2 zeta sqrt(1-zeta^2) / (1 - 2 zeta^2)) for zeta < 1/sqrt(2),
//              atan(2 zeta sqrt(1-zeta^2) / (2 zeta^2 - 1))       for zeta > 1/sqrt(2),
// and, since u'(t_c) = -v0 exp(-zeta omega0 t_c) there, e = exp(-zeta omega0 t_c).
inline double contact_time_clipped(double zeta, double omega0) {
  if (zeta >= 1.0) return 2.0 / omega0;  // critical damping: u = v0 t exp(-omega0 t), u'' = 0 at 2/omega0
  const double s = std::sqrt(1.0 - zeta * zeta);
  const double num = 2.0 * zeta * s;
  const double den = 1.0 - 2.0 * zeta * zeta;
  double phase;
  if (den > 0) phase = M_PI - std::atan(num / den);
  else if (den < 0) phase = std::atan(num / -den);
  else phase = M_PI / 2;
  return phase / (omega0 * s);
}
inline double restitution_clipped(double zeta) { return std::exp(-std::min(zeta, 1.0) * contact_time_clipped(zeta, 1.0)); }

}  // namespace closed_form
}  // namespace dem
