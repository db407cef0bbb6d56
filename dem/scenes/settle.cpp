#include "dem/scenes/settle.hpp"

#include <cmath>
#include <stdexcept>

namespace dem::scenes {
namespace {

bool free_body(const World& w, std::size_t b) { return (w.body_fix(static_cast<int>(b)) & kFixAll) != kFixAll; }

}  // namespace

double kinetic_ratio(const World& w) {
  const Energy& e = w.energy();
  const double ke = e.kinetic_translational + e.kinetic_rotational;
  double rsum = 0;
  const auto r = w.element_r();
  for (std::size_t e = 0; e < r.size(); ++e) rsum += r[e];
  const double d = w.element_count() > 0 ? 2.0 * rsum / w.element_count() : 0.0;
  const double g = std::hypot(w.def().gx, w.def().gy);
  double lift = 0;
  const auto m = w.body_mass();
  for (std::size_t b = 0; b < m.size(); ++b)
    if (free_body(w, b) && !(w.body_fix(static_cast<int>(b)) & kNoGravity)) lift += m[b] * g * d;
  const double scale = lift > 0 ? lift : e.elastic;
  return scale > 0 ? ke / scale : (ke > 0 ? INFINITY : 0.0);
}

double unbalanced_force_ratio(const World& w) {
  double contact = 0;
  std::size_t n_contacts = 0;
  for (const World::ContactView& c : w.touching_contacts()) contact += std::hypot(c.fx, c.fy), ++n_contacts;
  const auto fx = w.body_fx(), fy = w.body_fy();
  const auto m = w.body_mass();
  const auto ex = w.body_force_x(), ey = w.body_force_y();  // empty when none was set
  double net = 0;
  std::size_t n_bodies = 0;
  for (std::size_t b = 0; b < m.size(); ++b) {
    if (!free_body(w, b)) continue;
    const bool weighed = !(w.body_fix(static_cast<int>(b)) & kNoGravity);
    const double gx = weighed ? w.def().gx : 0.0, gy = weighed ? w.def().gy : 0.0;
    const double bx = ex.empty() ? 0.0 : ex[b], by = ey.empty() ? 0.0 : ey[b];
    net += std::hypot(fx[b] + m[b] * gx + bx, fy[b] + m[b] * gy + by);
    ++n_bodies;
  }
  if (n_bodies == 0) return 0.0;
  if (n_contacts == 0) return net > 0 ? INFINITY : 0.0;
  return (net / static_cast<double>(n_bodies)) / (contact / static_cast<double>(n_contacts));
}

SettleResult settle(World& w, const SettleCriteria& c, const std::function<void(const SettleResult&)>& on_check,
                    const std::function<void(World&, std::int64_t)>& before_step) {
  if (!(c.kinetic_ratio > 0) || !(c.unbalanced_ratio > 0) || c.check_every < 1 || c.max_steps < 0 ||
      !(c.local_damping >= 0 && c.local_damping < 1))
    throw std::invalid_argument("settle: kinetic_ratio and unbalanced_ratio must be > 0, check_every >= 1, local_damping within [0, 1)");
  SettleResult r;
  double ke_prev = 0, ke_peak = 0;
  bool damping_on = c.damp_from_start;
  const auto ke_now = [&] { return w.energy().kinetic_translational + w.energy().kinetic_rotational; };
  while (r.steps < c.max_steps) {
    if (before_step) before_step(w, r.steps);
    if (!w.step().ok()) throw std::runtime_error("settling stopped: " + w.status().message);
    ++r.steps;
    // The criteria are read before any quench, on the state the dynamics produced.
    if (r.steps % c.check_every == 0) {
      r.kinetic_ratio = kinetic_ratio(w);
      r.unbalanced_ratio = unbalanced_force_ratio(w);
      r.settled = r.kinetic_ratio < c.kinetic_ratio && r.unbalanced_ratio < c.unbalanced_ratio;
      if (on_check) on_check(r);
      if (r.settled) return r;
    }
    const double ke = ke_now();
    // Grains that fall or spread first finish that with the contact damping alone: stopping
    // everything at each kinetic-energy peak would restart a collapse from rest again and
    // again. Kinetic damping starts once the energy has fallen to a tenth of its peak.
    ke_peak = std::max(ke_peak, ke);
    if (!damping_on && ke < 0.1 * ke_peak) damping_on = true;
    if (c.local_damping > 0 && damping_on) w.damp_local(c.local_damping);
    if (c.kinetic_damping && damping_on && ke < ke_prev) {
      w.quench();
      ++r.quenches;
      ke_prev = 0;
    } else {
      ke_prev = ke;
    }
  }
  r.kinetic_ratio = kinetic_ratio(w);
  r.unbalanced_ratio = unbalanced_force_ratio(w);
  return r;
}

}  // namespace dem::scenes
