// World construction, control, the step's outer loop, energy bookkeeping and guards.
#include "dem/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "dem/geometry.hpp"

namespace dem {
namespace {

bool finite(double v) { return std::isfinite(v); }

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

}  // namespace

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::none: return "none";
    case StopReason::non_finite: return "non_finite";
    case StopReason::left_domain: return "left_domain";
    case StopReason::overlap: return "overlap";
    case StopReason::energy_growth: return "energy_growth";
  }
  return "unknown";
}

World::World(const WorldDef& def, MaterialTable materials) : def_(def), materials_(std::move(materials)) {
  if (!(def.xmax > def.xmin) || !(def.ymax > def.ymin) || !finite(def.xmin) || !finite(def.xmax) ||
      !finite(def.ymin) || !finite(def.ymax))
    bad("domain [" + fmt(def.xmin) + ", " + fmt(def.xmax) + "] x [" + fmt(def.ymin) + ", " + fmt(def.ymax) +
        "] m is empty or not finite");
  if (!finite(def.gx) || !finite(def.gy)) bad("gravity (" + fmt(def.gx) + ", " + fmt(def.gy) + ") is not finite");
  if (!(def.dt_safety > 0) || !finite(def.dt_safety))
    bad("dt_safety = " + fmt(def.dt_safety) + " must be > 0 (and <= 1 to be accepted)");
  if (!(def.dt >= 0) || !finite(def.dt)) bad("dt = " + fmt(def.dt) + " s must be >= 0 (0 = from dt_safety)");
  if (!(def.skin >= 0) || !finite(def.skin)) bad("skin = " + fmt(def.skin) + " m must be >= 0");
  if (!(def.bond_safety > 0 && def.bond_safety < 1)) bad("bond_safety = " + fmt(def.bond_safety) + " must be within (0, 1)");
  if (!(def.max_overlap_ratio > 0)) bad("max_overlap_ratio = " + fmt(def.max_overlap_ratio) + " must be > 0");
  if (materials_.size() == 0) bad("the material table is empty: add at least one material");
  belem_.push_back(0);
  bcap_.push_back(0);
}

int World::add_body(const BodyDef& def) {
  const int id = body_count();
  const std::string who = "body " + std::to_string(id);
  for (std::size_t k = 0; k < def.disks.size(); ++k) {
    const DiskDef& d = def.disks[k];
    if (!finite(d.x) || !finite(d.y)) bad(who + " disk " + std::to_string(k) + ": centre is not finite");
    if (!(d.r > 0) || !finite(d.r)) bad(who + " disk " + std::to_string(k) + ": radius " + fmt(d.r) + " m must be > 0");
    if (d.material < 0 || d.material >= materials_.size())
      bad(who + " disk " + std::to_string(k) + ": material " + std::to_string(d.material) + " is not in the table (0.." +
          std::to_string(materials_.size() - 1) + ")");
  }
  for (std::size_t k = 0; k < def.capsules.size(); ++k) {
    const CapsuleDef& c = def.capsules[k];
    if (!finite(c.ax) || !finite(c.ay) || !finite(c.bx) || !finite(c.by))
      bad(who + " capsule " + std::to_string(k) + ": end points are not finite");
    if (!(c.r >= 0) || !finite(c.r)) bad(who + " capsule " + std::to_string(k) + ": radius " + fmt(c.r) + " m must be >= 0");
    if (c.material < 0 || c.material >= materials_.size())
      bad(who + " capsule " + std::to_string(k) + ": material " + std::to_string(c.material) + " is not in the table");
  }
  if (!finite(def.vx) || !finite(def.vy) || !finite(def.omega)) bad(who + ": initial velocity is not finite");
  if (!finite(def.fx) || !finite(def.fy)) bad(who + ": body force is not finite");

  double mass = def.mass, inertia = def.inertia, cx = 0, cy = 0;
  if (mass > 0) {
    if ((def.fix & kFixOmega) == 0 && !(inertia > 0)) bad(who + ": a given mass needs a given inertia > 0 when rotation is free");
  } else if (!def.disks.empty()) {
    const double rho = materials_.material(def.disks[0].material).density;
    std::vector<Disk> disks;
    for (const DiskDef& d : def.disks) {
      if (materials_.material(d.material).density != rho)
        bad(who + ": its disks have different densities; a clump has one density");
      disks.push_back({d.x, d.y, d.r});
    }
    const MassProperties mp = union_mass_properties(disks, rho, def_.mass_model);
    mass = mp.mass;
    inertia = mp.inertia;
    cx = mp.cx;
    cy = mp.cy;
  } else if ((def.fix & kFixAll) != kFixAll) {
    bad(who + ": a body without disks needs mass and inertia, or all axes fixed");
  }
  if (def.cx && def.cy) {
    cx = *def.cx;
    cy = *def.cy;
  } else if (!(def.mass <= 0 && !def.disks.empty())) {
    // Reference point of a body whose mass was given: the mean of its shapes.
    double sx = 0, sy = 0;
    int n = 0;
    for (const DiskDef& d : def.disks) sx += d.x, sy += d.y, ++n;
    for (const CapsuleDef& c : def.capsules) sx += 0.5 * (c.ax + c.bx), sy += 0.5 * (c.ay + c.by), ++n;
    if (n > 0) cx = sx / n, cy = sy / n;
  }

  const double before = balance_started_ ? mechanical_energy_now() : 0.0;
  bx_.push_back(cx);
  by_.push_back(cy);
  ba_.push_back(0);
  bvx_.push_back(def.vx);
  bvy_.push_back(def.vy);
  bw_.push_back(def.omega);
  bforce_.push_back({});
  bm_.push_back(mass);
  bi_.push_back(inertia);
  binv_m_.push_back(mass > 0 ? 1.0 / mass : 0.0);
  binv_i_.push_back(inertia > 0 ? 1.0 / inertia : 0.0);
  // Constant body forces are stored only once some body has one.
  if (!bex_.empty() || def.fx != 0 || def.fy != 0) {
    bex_.resize(bx_.size() - 1, 0.0);
    bey_.resize(bx_.size() - 1, 0.0);
    bex_.push_back(def.fx);
    bey_.push_back(def.fy);
  }
  bfix_.push_back(def.fix);
  if (!bsub_.empty()) {  // a body added after the first bond starts unbonded
    bond_fx_.push_back(0);
    bond_fy_.push_back(0);
    bsub_.push_back(0);
  }
  if (!partner_begin_.empty()) partner_begin_.push_back(partner_begin_.back());
  for (const DiskDef& d : def.disks) {
    disk_.push_back({d.x, d.y, d.r, cx, cy, def.vx, def.vy, def.omega});
    ex_lx_.push_back(d.x - cx);
    ex_ly_.push_back(d.y - cy);
    ex_xref_.push_back(d.x);
    ex_yref_.push_back(d.y);
    ex_body_.push_back(static_cast<std::uint32_t>(id));
    ex_mat_.push_back(static_cast<std::uint16_t>(d.material));
  }
  for (const CapsuleDef& c : def.capsules) {
    cp_lax_.push_back(c.ax - cx);
    cp_lay_.push_back(c.ay - cy);
    cp_lbx_.push_back(c.bx - cx);
    cp_lby_.push_back(c.by - cy);
    cp_ax_.push_back(c.ax);
    cp_ay_.push_back(c.ay);
    cp_bx_.push_back(c.bx);
    cp_by_.push_back(c.by);
    cp_refx_.insert(cp_refx_.end(), {c.ax, c.bx});
    cp_refy_.insert(cp_refy_.end(), {c.ay, c.by});
    cp_r_.push_back(c.r);
    cp_body_.push_back(static_cast<std::uint32_t>(id));
    cp_mat_.push_back(static_cast<std::uint16_t>(c.material));
  }
  belem_.push_back(static_cast<std::uint32_t>(disk_.size()));
  bcap_.push_back(static_cast<std::uint32_t>(cp_r_.size()));
  // The contact list refers to elements by index, and new ones come last, so history stays
  // valid; the new body only needs a rebuild and a fresh force evaluation.
  need_rebuild_ = true;
  prepared_ = false;
  centred_chunk_.clear();  // until prepare() looks at the new body
  forces_valid_ = false;  // the new body's contacts need forces before the first kick
  if (balance_started_) energy_offset_ += mechanical_energy_now() - before;
  return id;
}

int World::add_wall(double ax, double ay, double bx, double by, int material, double vx, double vy) {
  BodyDef def;
  def.capsules.push_back({ax, ay, bx, by, 0.0, material});
  def.vx = vx;
  def.vy = vy;
  def.fix = kFixAll | kNoGravity;
  return add_body(def);
}

int World::add_bond(int body_a, int body_b, double stiffness, double damping_ratio) {
  const int n = body_count();
  if (body_a < 0 || body_a >= n || body_b < 0 || body_b >= n || body_a == body_b)
    bad("bond between bodies " + std::to_string(body_a) + " and " + std::to_string(body_b) +
        ": need two different bodies among 0.." + std::to_string(n - 1));
  if (!(stiffness > 0) || !finite(stiffness)) bad("bond stiffness = " + fmt(stiffness) + " N/m per m must be > 0");
  if (!(damping_ratio >= 0 && damping_ratio < 1)) bad("bond damping ratio = " + fmt(damping_ratio) + " must be within [0, 1)");
  const auto a = static_cast<std::size_t>(body_a), b = static_cast<std::size_t>(body_b);
  const double rest = std::hypot(bx_[b] - bx_[a], by_[b] - by_[a]);
  if (!(rest > 0)) bad("bond between bodies " + std::to_string(body_a) + " and " + std::to_string(body_b) + ": their reference points coincide");
  bond_a_.push_back(static_cast<std::uint32_t>(a));
  bond_b_.push_back(static_cast<std::uint32_t>(b));
  bond_k_.push_back(stiffness);
  bond_zeta_.push_back(damping_ratio);
  bond_c_.push_back(0.0);  // from the masses in compute_dt()
  bond_rest_.push_back(rest);
  index_bonds();
  need_rebuild_ = true;   // the two bodies' contact, if any, goes
  forces_valid_ = false;  // and with it its force; the bond's comes in
  prepared_ = false;      // substeps and dashpots follow from the bonds
  return bond_count() - 1;
}

void World::exclude_contact(int body_a, int body_b) {
  const int n = body_count();
  if (body_a < 0 || body_a >= n || body_b < 0 || body_b >= n || body_a == body_b)
    bad("contact exclusion between bodies " + std::to_string(body_a) + " and " + std::to_string(body_b) +
        ": need two different bodies among 0.." + std::to_string(n - 1));
  excl_a_.push_back(static_cast<std::uint32_t>(body_a));
  excl_b_.push_back(static_cast<std::uint32_t>(body_b));
  index_bonds();
  need_rebuild_ = true;
  forces_valid_ = false;  // their contact's force goes
  prepared_ = false;
}

void World::index_bonds() {
  const std::size_t nb = bx_.size();
  // Bodies added after the first bond join the per-body arrays unbonded; which bodies are
  // substepped and whether any bond has a dashpot follow from the bonds.
  if (!bond_a_.empty()) bond_fx_.resize(nb, 0.0), bond_fy_.resize(nb, 0.0), bsub_.assign(nb, 0);
  for (std::size_t k = 0; k < bond_a_.size(); ++k) bsub_[bond_a_[k]] = bsub_[bond_b_[k]] = 1;
  damped_bonds_ = std::any_of(bond_c_.begin(), bond_c_.end(), [](double c) { return c > 0; });
  sub_bodies_.clear();
  for (std::size_t b = 0; b < bsub_.size(); ++b)
    if (bsub_[b]) sub_bodies_.push_back(static_cast<std::uint32_t>(b));
  const bool none = bond_a_.empty() && excl_a_.empty();
  partner_begin_.assign(none ? 0 : nb + 1, 0);
  if (none) return partner_.clear();
  const auto each_pair = [&](auto&& f) {
    for (std::size_t k = 0; k < bond_a_.size(); ++k) f(bond_a_[k], bond_b_[k]);
    for (std::size_t k = 0; k < excl_a_.size(); ++k) f(excl_a_[k], excl_b_[k]);
  };
  each_pair([&](std::uint32_t a, std::uint32_t b) { ++partner_begin_[a + 1], ++partner_begin_[b + 1]; });
  for (std::size_t b = 0; b < nb; ++b) partner_begin_[b + 1] += partner_begin_[b];
  partner_.assign(partner_begin_.back(), 0);
  std::vector<std::uint32_t> fill(partner_begin_.begin(), partner_begin_.end() - 1);
  each_pair([&](std::uint32_t a, std::uint32_t b) { partner_[fill[a]++] = b, partner_[fill[b]++] = a; });
}

std::vector<double> World::bond_strains() const {
  std::vector<double> out;
  for (std::size_t k = 0; k < bond_a_.size(); ++k)
    out.push_back(std::hypot(bx_[bond_b_[k]] - bx_[bond_a_[k]], by_[bond_b_[k]] - by_[bond_a_[k]]) / bond_rest_[k] - 1.0);
  return out;
}

// Bond forces on every bonded body from the positions and velocities now, in bond order.
// Sets bond_elastic_.
void World::bond_forces() {
  std::fill(bond_fx_.begin(), bond_fx_.end(), 0.0);
  std::fill(bond_fy_.begin(), bond_fy_.end(), 0.0);
  double elastic = 0;
  for (std::size_t k = 0; k < bond_a_.size(); ++k) {
    const std::uint32_t a = bond_a_[k], b = bond_b_[k];
    const double dx = bx_[b] - bx_[a], dy = by_[b] - by_[a], d = std::hypot(dx, dy);
    const double nx = d > 0 ? dx / d : 1.0, ny = d > 0 ? dy / d : 0.0;
    const double stretch = d - bond_rest_[k];
    const double vn = (bvx_[b] - bvx_[a]) * nx + (bvy_[b] - bvy_[a]) * ny;  // rate of stretch
    const double f = bond_k_[k] * stretch + bond_c_[k] * vn;               // tension > 0 pulls a toward b
    bond_fx_[a] += f * nx, bond_fy_[a] += f * ny;
    bond_fx_[b] -= f * nx, bond_fy_[b] -= f * ny;
    elastic += 0.5 * bond_k_[k] * stretch * stretch;
  }
  bond_elastic_ = elastic;
}

// The bonded bodies' share of a step: half a kick of their slow forces (contacts, gravity,
// body forces) as in velocity Verlet, then substeps of velocity Verlet under the bond
// forces alone that carry them through the whole step; the second slow half-kick comes with
// everyone else's in finish_forces(). In body order on the calling thread, so any thread count
// gives the same bits.
void World::step_bonded(double& fixed_work) {
  const double h = 0.5 * dt_, gx = def_.gx, gy = def_.gy;
  const double ds = dt_ / substeps_, hs = 0.5 * ds;
  for (std::uint32_t b : sub_bodies_) {
    const std::uint8_t f = bfix_[b];
    const double gm = (f & kNoGravity) ? 0.0 : bm_[b];
    const ForceRecord& c = bforce_[b];
    const double fx = c.fx + gm * gx + (bex_.empty() ? 0.0 : bex_[b]);
    const double fy = c.fy + gm * gy + (bey_.empty() ? 0.0 : bey_[b]);
    if (f & kFixVx) fixed_work -= h * c.fx * bvx_[b]; else bvx_[b] += h * fx * binv_m_[b];
    if (f & kFixVy) fixed_work -= h * c.fy * bvy_[b]; else bvy_[b] += h * fy * binv_m_[b];
    if (f & kFixOmega) fixed_work -= h * c.tq * bw_[b]; else bw_[b] += h * c.tq * binv_i_[b];
  }
  const auto kick = [&] {
    for (std::uint32_t b : sub_bodies_) {
      const std::uint8_t f = bfix_[b];
      if (f & kFixVx) fixed_work -= hs * bond_fx_[b] * bvx_[b]; else bvx_[b] += hs * bond_fx_[b] * binv_m_[b];
      if (f & kFixVy) fixed_work -= hs * bond_fy_[b] * bvy_[b]; else bvy_[b] += hs * bond_fy_[b] * binv_m_[b];
    }
  };
  // What the dashpots took is what the substeps lost: the bonded bodies' kinetic energy plus
  // the bonds' elastic energy before less after, plus the work put in on prescribed axes
  // (exact bookkeeping; a quadrature of c v^2 misses it by the order of omega ds).
  const auto inner_energy = [&] {
    double e = bond_elastic_;
    for (std::uint32_t b : sub_bodies_) {
      if (!(bfix_[b] & kFixVx)) e += 0.5 * bm_[b] * bvx_[b] * bvx_[b];
      if (!(bfix_[b] & kFixVy)) e += 0.5 * bm_[b] * bvy_[b] * bvy_[b];
    }
    return e;
  };
  const double e_before = inner_energy(), work_before = fixed_work;
  for (int s = 0; s < substeps_; ++s) {
    kick();
    for (std::uint32_t b : sub_bodies_) {
      bx_[b] += ds * bvx_[b];
      by_[b] += ds * bvy_[b];
      ba_[b] += ds * bw_[b];
    }
    bond_forces();
    kick();
  }
  const double dissipated = damped_bonds_ ? e_before - inner_energy() + (fixed_work - work_before) : 0.0;
  energy_.dissipated_damping += dissipated;
}

namespace {
void check_body(int b, int n) {
  if (b < 0 || b >= n) bad("body " + std::to_string(b) + " does not exist (0.." + std::to_string(n - 1) + ")");
}
}  // namespace

void World::set_velocity(int body, double vx, double vy, double omega) {
  check_body(body, body_count());
  not_frozen(body, "set_velocity");
  if (!finite(vx) || !finite(vy) || !finite(omega)) bad("set_velocity: velocity is not finite");
  const auto b = static_cast<std::size_t>(body);
  // Prescribed axes hold no kinetic energy in the balance (their work is booked as input):
  // changing only those needs no rebase, which keeps per-step control of a tool cheap.
  const bool free_axis = (bfix_[b] & kFixAll) != kFixAll;
  const double before = free_axis ? mechanical_energy_now() : 0.0;
  bvx_[b] = vx;
  bvy_[b] = vy;
  bw_[b] = omega;
  if (free_axis) rebase_energy(before);
}

void World::damp_velocities(double keep) {
  if (!(keep >= 0 && keep <= 1)) bad("damp_velocities: keep = " + fmt(keep) + " must be within [0, 1]");
  const double lost = 1 - keep * keep;  // fraction of the kinetic energy removed
  double removed = 0;
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    const std::uint8_t f = bfix_[b];
    if (!(f & kFixVx)) removed += 0.5 * bm_[b] * bvx_[b] * bvx_[b] * lost, bvx_[b] *= keep;
    if (!(f & kFixVy)) removed += 0.5 * bm_[b] * bvy_[b] * bvy_[b] * lost, bvy_[b] *= keep;
    if (!(f & kFixOmega)) removed += 0.5 * bi_[b] * bw_[b] * bw_[b] * lost, bw_[b] *= keep;
  }
  energy_.kinetic_translational *= keep * keep;
  energy_.kinetic_rotational *= keep * keep;
  energy_.dissipated_damping += removed;
}

void World::damp_local(double alpha, int free_y_from) {
  if (!(alpha >= 0 && alpha < 1)) bad("damp_local: alpha = " + fmt(alpha) + " must be within [0, 1)");
  const std::size_t nb = bx_.size();
  if (free_y_from > static_cast<int>(nb))
    bad("damp_local: free_y_from = " + std::to_string(free_y_from) + " is beyond the " + std::to_string(nb) + " bodies");
  const std::size_t damp_y_to = free_y_from < 0 ? nb : static_cast<std::size_t>(free_y_from);
  double removed = 0, removed_r = 0;
  const auto reduce = [&](double& v, double f, double inv_m) {
    const double dv = alpha * std::fabs(f) * dt_ * inv_m;
    const double next = std::fabs(v) > dv ? v - std::copysign(dv, v) : 0.0;
    const double e = 0.5 * (v * v - next * next) / inv_m;
    v = next;
    return e;
  };
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    const std::uint8_t f = bfix_[b];
    const double gm = (f & kNoGravity) ? 0.0 : bm_[b];
    const double ex = bex_.empty() ? 0.0 : bex_[b], ey = bey_.empty() ? 0.0 : bey_[b];
    // A bonded body's bond force is left out: it swings at the substeps' frequency, and its
    // value at the step's end says nothing of how far the body is from balance (with it, the
    // membranes of a biaxial test froze where they were and the sample did not consolidate).
    const ForceRecord& c = bforce_[b];
    if (!(f & kFixVx)) removed += reduce(bvx_[b], c.fx + gm * def_.gx + ex, binv_m_[b]);
    if (!(f & kFixVy) && b < damp_y_to) removed += reduce(bvy_[b], c.fy + gm * def_.gy + ey, binv_m_[b]);
    if (!(f & kFixOmega)) removed_r += reduce(bw_[b], c.tq, 1.0 / bi_[b]);
  }
  energy_.kinetic_translational = std::max(0.0, energy_.kinetic_translational - removed);
  energy_.kinetic_rotational = std::max(0.0, energy_.kinetic_rotational - removed_r);
  energy_.dissipated_damping += removed + removed_r;
}

int World::add_material(const MaterialDef& m) {
  const int id = materials_.add(m);
  need_rebuild_ = true;  // the pair index of every contact changes with the table size
  prepared_ = false;     // and a stiffer material may shorten the critical step
  return id;
}

void World::set_body_forces(std::span<const double> fx, std::span<const double> fy) {
  if (fx.size() != bx_.size() || fy.size() != bx_.size())
    bad("set_body_forces: " + std::to_string(fx.size()) + " and " + std::to_string(fy.size()) + " values for " +
        std::to_string(bx_.size()) + " bodies");
  for (std::size_t b = 0; b < fx.size(); ++b)
    if (!finite(fx[b]) || !finite(fy[b])) bad("set_body_forces: the force on body " + std::to_string(b) + " is not finite");
  const double before = mechanical_energy_now();
  bex_.assign(fx.begin(), fx.end());
  bey_.assign(fy.begin(), fy.end());
  rebase_energy(before);
}

void World::set_fix(int body, std::uint8_t fix) {
  check_body(body, body_count());
  not_frozen(body, "set_fix");
  if (fix & kFrozen) bad("set_fix: kFrozen is set by freeze(), which also takes the body's contacts out");
  const auto b = static_cast<std::size_t>(body);
  if ((fix & kFixAll) != kFixAll && !(bm_[b] > 0)) bad("body " + std::to_string(body) + " has no mass: it cannot be freed");
  if ((fix & kFixOmega) == 0 && !(bi_[b] > 0)) bad("body " + std::to_string(body) + " has no inertia: rotation stays fixed");
  const double before = mechanical_energy_now();
  bfix_[b] = fix;
  rebase_energy(before);
  need_rebuild_ = true;  // effective masses of its contacts change
  prepared_ = false;     // and so may the critical step
}

void World::not_frozen(int body, const char* what) const {
  // A frozen body moving would pass through the frozen bodies it has no contacts with.
  if (bfix_[static_cast<std::size_t>(body)] & kFrozen)
    bad(std::string(what) + ": body " + std::to_string(body) + " is frozen (thaw it first)");
}

void World::freeze(std::span<const int> bodies) { set_frozen(bodies, true); }
void World::thaw(std::span<const int> bodies) { set_frozen(bodies, false); }

void World::set_frozen(std::span<const int> bodies, bool frozen) {
  if (bodies.empty()) return;
  for (int body : bodies) {
    check_body(body, body_count());
    const auto b = static_cast<std::size_t>(body);
    if (!frozen && !(bfix_[b] & kFrozen)) bad("thaw: body " + std::to_string(body) + " is not frozen");
    if (!frozen && !(bm_[b] > 0 && bi_[b] > 0)) bad("thaw: body " + std::to_string(body) + " has no mass or inertia to move with");
    if (frozen && std::any_of(servos_.begin(), servos_.end(), [b](const auto& s) { return s.first == b; }))
      bad("freeze: body " + std::to_string(body) + " is driven by a servo, which would move it: clear_servo first");
  }
  const double before = mechanical_energy_now();
  for (int body : bodies) {
    const auto b = static_cast<std::size_t>(body);
    bfix_[b] = frozen ? static_cast<std::uint8_t>(kFixAll | kNoGravity | kFrozen) : std::uint8_t{0};
    bvx_[b] = bvy_[b] = bw_[b] = 0;
    // What the first step at rest would do to a coordinate of -0 (x + dt 0 is +0), which the
    // step no longer does for a frozen body that it skips.
    if (frozen) bx_[b] += 0.0, by_[b] += 0.0, ba_[b] += 0.0;
  }
  if (frozen) {
    // A body frozen before its first step still has its elements where add_body put them,
    // which can be an ulp from where placing puts them (X + R l), and a step that skips it
    // would leave them there. Placed now: in a world that has stepped this rewrites the same
    // values.
    bool in_domain = true;
    int bad_element = -1;
    update_positions(in_domain, bad_element, false);
  }
  rebase_energy(before);
  need_rebuild_ = true;   // pairs of frozen bodies leave the list, or come back to it
  forces_valid_ = false;  // and with them their forces, before the next kick
  prepared_ = false;
}

void World::set_body_force(int body, double fx, double fy) {
  check_body(body, body_count());
  if (!finite(fx) || !finite(fy)) bad("set_body_force: force is not finite");
  const double before = mechanical_energy_now();
  if (bex_.empty()) bex_.assign(bx_.size(), 0.0), bey_.assign(bx_.size(), 0.0);
  bex_[static_cast<std::size_t>(body)] = fx;
  bey_[static_cast<std::size_t>(body)] = fy;
  rebase_energy(before);
}

void World::set_servo(int body, const ServoDef& s) {
  check_body(body, body_count());
  not_frozen(body, "set_servo");
  const auto b = static_cast<std::size_t>(body);
  const std::uint8_t need = s.axis == 0 ? kFixVx : kFixVy;
  if (s.axis != 0 && s.axis != 1) bad("servo axis " + std::to_string(s.axis) + " must be 0 (x) or 1 (y)");
  if ((bfix_[b] & need) == 0) bad("servo on body " + std::to_string(body) + ": its velocity on that axis must be fixed");
  if (!finite(s.target) || !finite(s.gain) || !(s.max_speed > 0)) bad("servo: target, gain and max_speed > 0 must be finite");
  for (auto& [body_id, def] : servos_)
    if (body_id == b) {
      def = s;
      return;
    }
  servos_.push_back({static_cast<std::uint32_t>(b), s});
  std::sort(servos_.begin(), servos_.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
}

void World::clear_servo(int body) {
  check_body(body, body_count());
  std::erase_if(servos_, [body](const auto& s) { return s.first == static_cast<std::uint32_t>(body); });
}

void World::set_gravity(double gx, double gy) {
  if (!finite(gx) || !finite(gy)) bad("gravity (" + fmt(gx) + ", " + fmt(gy) + ") is not finite");
  const double before = mechanical_energy_now();
  def_.gx = gx;
  def_.gy = gy;
  rebase_energy(before);
}

void World::scale_bodies(double f) {
  if (!(f > 0) || !finite(f)) bad("scale factor " + fmt(f) + " must be > 0");
  const double before = balance_started_ ? mechanical_energy_now() : 0.0;
  const bool sphere = def_.mass_model == MassModel::sphere;
  const double fm = sphere ? f * f * f : f * f, fi = fm * f * f;
  double rmax = 0;
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    if ((bfix_[b] & kFixAll) == kFixAll || belem_[b] == belem_[b + 1]) continue;
    for (std::uint32_t e = belem_[b]; e < belem_[b + 1]; ++e) {
      disk_[e].r *= f;
      ex_lx_[e] *= f;
      ex_ly_[e] *= f;
      rmax = std::max(rmax, disk_[e].r);
    }
    for (std::uint32_t c = bcap_[b]; c < bcap_[b + 1]; ++c) {
      cp_lax_[c] *= f, cp_lay_[c] *= f, cp_lbx_[c] *= f, cp_lby_[c] *= f, cp_r_[c] *= f;
      rmax = std::max(rmax, cp_r_[c] + std::max(std::hypot(cp_lax_[c], cp_lay_[c]), std::hypot(cp_lbx_[c], cp_lby_[c])));
    }
    bm_[b] *= fm;
    bi_[b] *= fi;
    binv_m_[b] = bm_[b] > 0 ? 1.0 / bm_[b] : 0.0;
    binv_i_[b] = bi_[b] > 0 ? 1.0 / bi_[b] : 0.0;
  }
  // Offsets grew too: place the elements now so the next step sees the new shapes.
  bool in_domain = true;
  int bad_element = -1;
  update_positions(in_domain, bad_element, false);
  if (f > 1) growth_ += (1.0 - 1.0 / f) * rmax;  // the largest disk grew by this much
  if (balance_started_) energy_offset_ += mechanical_energy_now() - before;
  if (f < 1) prepared_ = false;  // lighter bodies: the critical step shrinks
  refresh_effective_masses();
}

void World::scale_inertia(double f, int first_body) {
  if (!(f > 0) || !finite(f)) bad("inertia scale " + fmt(f) + " must be > 0");
  check_body(first_body, body_count());
  const double before = mechanical_energy_now();
  for (auto b = static_cast<std::size_t>(first_body); b < bx_.size(); ++b) {
    bm_[b] *= f;
    bi_[b] *= f;
    binv_m_[b] = bm_[b] > 0 ? 1.0 / bm_[b] : 0.0;
    binv_i_[b] = bi_[b] > 0 ? 1.0 / bi_[b] : 0.0;
  }
  rebase_energy(before);
  refresh_effective_masses();
  prepared_ = false;
}

std::size_t World::memory_bytes() const {
  std::size_t n = 0;
  const auto add = [&n](const auto&... v) { ((n += v.capacity() * sizeof(typename std::decay_t<decltype(v)>::value_type)), ...); };
  add(bx_, by_, ba_, bvx_, bvy_, bw_, bforce_, bm_, bi_, binv_m_, binv_i_, bex_, bey_, bfix_, belem_, bcap_, servos_);
  add(disk_, ex_lx_, ex_ly_, ex_xref_, ex_yref_, ex_body_, ex_mat_, centred_chunk_);
  add(cp_lax_, cp_lay_, cp_lbx_, cp_lby_, cp_ax_, cp_ay_, cp_bx_, cp_by_, cp_refx_, cp_refy_, cp_r_, cp_body_, cp_mat_);
  add(ct_a_, ct_b_, ct_pair_, ct_sqrt_meff_, ct_spring_, ct_roll_, ct_out_, ct_defer_, defer_base_, defer_body_, defer_begin_,
      defer_slot_, slot_);
  add(old_a_, old_b_, count_, old_spring_, old_roll_, cell_start_, cell_items_, partial_, pair_consts_);
  add(bond_a_, bond_b_, bond_k_, bond_zeta_, bond_c_, bond_rest_, bond_fx_, bond_fy_, bsub_, sub_bodies_, excl_a_, excl_b_,
      partner_begin_, partner_);
  return n + sizeof(*this);
}

void World::set_skin(double skin) {
  if (!(skin >= 0) || !finite(skin)) bad("skin = " + fmt(skin) + " m must be >= 0");
  def_.skin = skin;
  if (skin == 0) skin_ = skin_cap_ = 0;  // the next rebuild chooses them
  prepared_ = false;
}

void World::set_dt_safety(double safety) {
  if (!(safety > 0 && safety <= 1)) bad("dt_safety = " + fmt(safety) + " must be within (0, 1]");
  def_.dt = 0;
  def_.dt_safety = safety;
  prepared_ = false;
}

void World::skip_frozen_runs(bool on) {
  skip_frozen_runs_ = on;
  any_frozen_ = on && any_body_frozen();
}

bool World::any_body_frozen() const {
  return std::any_of(bfix_.begin(), bfix_.end(), [](std::uint8_t f) { return (f & kFrozen) != 0; });
}

void World::set_energy_guard(bool on) {
  if (on && !def_.check_energy && balance_started_) {
    // Start the balance afresh: whatever happened while it was off is not counted.
    energy_.dissipated_damping = energy_.dissipated_friction = energy_.work_input = 0;
    energy_offset_ = mechanical_energy_now();
    energy_min_ = 0;
  }
  def_.check_energy = on;
}

void World::rebase_energy(double before) {
  if (balance_started_) energy_offset_ += mechanical_energy_now() - before;
}

void World::compute_dt() {
  dt_crit_ = critical_step();
  dt_ = chosen_step(dt_crit_);
  // Bonds: dashpots from the masses, and the substeps. A body held by bonds of total
  // stiffness K has its fastest mode below omega = sqrt(2 K / m) (Gershgorin's bound; equal
  // for the zigzag mode of a chain of equal masses); velocity Verlet is stable below
  // omega ds = 2, narrowed by sqrt(1 + zeta^2) - zeta for the dashpot, and the substep is
  // bond_safety of that.
  substeps_ = 1;
  damped_bonds_ = false;
  if (bond_a_.empty()) return;
  std::vector<double> ksum(bx_.size(), 0.0), zmax(bx_.size(), 0.0);
  for (std::size_t k = 0; k < bond_a_.size(); ++k) {
    const std::uint32_t a = bond_a_[k], b = bond_b_[k];
    const double inv = binv_m_[a] + binv_m_[b];
    bond_c_[k] = inv > 0 ? damping_coefficient(bond_zeta_[k], 1.0 / inv, bond_k_[k]) : 0.0;
    damped_bonds_ |= bond_c_[k] > 0;
    for (std::uint32_t q : {a, b}) ksum[q] += bond_k_[k], zmax[q] = std::max(zmax[q], bond_zeta_[k]);
  }
  double crit = std::numeric_limits<double>::infinity();
  for (std::uint32_t b : sub_bodies_)
    if (binv_m_[b] > 0 && ksum[b] > 0)
      crit = std::min(crit, 2.0 * (std::sqrt(1.0 + zmax[b] * zmax[b]) - zmax[b]) * std::sqrt(bm_[b] / (2.0 * ksum[b])));
  const double sub = def_.bond_safety * crit;
  if (std::isfinite(sub) && sub < dt_) substeps_ = static_cast<int>(std::ceil(dt_ / sub));
}

double World::critical_step() const {
  // sqrt(m/k) per free translational axis and sqrt(I/(k_s L^2)) for free rotation, with k the
  // stiffest contact the body's shapes can make and L its largest lever arm, times
  // sqrt(1 + zeta^2) - zeta for the largest damping ratio zeta of those contacts: the dashpot
  // sees the half-step velocity, and that explicit treatment narrows velocity Verlet's
  // stability limit omega dt < 2 by this factor (0.52 at zeta = 0.7). Without it, dense
  // packings at zeta_t = 0.7 chatter at safety 0.2.
  const int nm = materials_.size();
  std::vector<double> kmax(static_cast<std::size_t>(nm), 0.0), ksmax(static_cast<std::size_t>(nm), 0.0),
      zmax(static_cast<std::size_t>(nm), 0.0);
  for (int a = 0; a < nm; ++a)
    for (int b = 0; b < nm; ++b) {
      const PairParams& p = materials_.pair(a, b);
      kmax[a] = std::max({kmax[a], p.kn, p.ks});
      ksmax[a] = std::max(ksmax[a], p.ks);
      zmax[a] = std::max({zmax[a], p.zeta_n, p.zeta_t});
    }
  double crit = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    std::uint8_t f = bfix_[b];
    if ((f & kFrozen) && bm_[b] > 0 && bi_[b] > 0) f = 0;  // a frozen body may thaw: it keeps its say
    if ((f & kFixAll) == kFixAll) continue;
    double k = 0, ks = 0, lever = 0, zeta = 0;
    for (std::uint32_t e = belem_[b]; e < belem_[b + 1]; ++e) {
      k = std::max(k, kmax[ex_mat_[e]]);
      ks = std::max(ks, ksmax[ex_mat_[e]]);
      zeta = std::max(zeta, zmax[ex_mat_[e]]);
      lever = std::max(lever, std::hypot(ex_lx_[e], ex_ly_[e]) + disk_[e].r);
    }
    for (std::uint32_t c = bcap_[b]; c < bcap_[b + 1]; ++c) {
      k = std::max(k, kmax[cp_mat_[c]]);
      ks = std::max(ks, ksmax[cp_mat_[c]]);
      zeta = std::max(zeta, zmax[cp_mat_[c]]);
      lever = std::max({lever, std::hypot(cp_lax_[c], cp_lay_[c]) + cp_r_[c], std::hypot(cp_lbx_[c], cp_lby_[c]) + cp_r_[c]});
    }
    if (k <= 0) continue;
    const double damped = std::sqrt(1.0 + zeta * zeta) - zeta;
    if ((f & (kFixVx | kFixVy)) != (kFixVx | kFixVy)) crit = std::min(crit, damped * std::sqrt(bm_[b] / k));
    if ((f & kFixOmega) == 0 && ks > 0 && lever > 0)
      crit = std::min(crit, damped * std::sqrt(bi_[b] / (ks * lever * lever)));
  }
  return crit;
}

double World::chosen_step(double crit) const {
  if (def_.dt > 0) {
    if (def_.dt > crit && !def_.allow_unstable_dt)
      bad("time step " + fmt(def_.dt) + " s is above the critical step " + fmt(crit) + " s (" +
          fmt(def_.dt / crit) + " x); use at most " + fmt(crit) + " s, or dt_safety <= 1");
    return def_.dt;
  }
  if (def_.dt_safety > 1.0 && !def_.allow_unstable_dt)
    bad("dt_safety = " + fmt(def_.dt_safety) + " asks for a step above the critical step " + fmt(crit) +
        " s; allowed: 0 < dt_safety <= 1 (default 0.2)");
  if (!std::isfinite(crit)) bad("no free body with contacts: set dt explicitly");
  return def_.dt_safety * crit;
}

double World::critical_dt() const { return prepared_ ? dt_crit_ : critical_step(); }

double World::dt() const { return prepared_ ? dt_ : chosen_step(critical_step()); }

double World::mechanical_energy_now() const {
  double ke = 0, pe = 0;
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    const std::uint8_t f = bfix_[b];
    const double gm = (f & kNoGravity) ? 0.0 : bm_[b];
    const double ex = bex_.empty() ? 0.0 : bex_[b], ey = bey_.empty() ? 0.0 : bey_[b];
    if (!(f & kFixVx)) ke += 0.5 * bm_[b] * bvx_[b] * bvx_[b], pe -= (gm * def_.gx + ex) * bx_[b];
    if (!(f & kFixVy)) ke += 0.5 * bm_[b] * bvy_[b] * bvy_[b], pe -= (gm * def_.gy + ey) * by_[b];
    if (!(f & kFixOmega)) ke += 0.5 * bi_[b] * bw_[b] * bw_[b];
  }
  return ke + pe + energy_.elastic;
}

void World::prepare() {
  if (prepared_) return;
  index_bonds();
  compute_dt();
  if (def_.skin > 0) skin_ = skin_cap_ = def_.skin;  // else rebuild() chooses them (automatic_skin)
  shrink_storage();
  index_centred_chunks();
  skip_frozen_runs(skip_frozen_runs_);
  rolling_on_ = false;
  for (const PairParams& p : materials_.pairs()) rolling_on_ |= p.rolling != RollingModel::none && p.rolling_friction > 0;
  const bool first = !balance_started_;
  need_rebuild_ = true;
  rebuild();
  if (!forces_valid_) {
    // Contacts and bonds that came or went since the last step change the elastic energy
    // without work: the balance is rebased over them.
    const double before = balance_started_ ? mechanical_energy_now() : 0.0;
    if (!bond_a_.empty()) bond_forces();
    write_body_fields();  // velocities may have been set since the elements were placed
    compute_forces(false);
    finish_forces(false);
    rebase_energy(before);
  }
  prepared_ = true;
  const double e = mechanical_energy_now();
  if (first) {
    balance_started_ = true;
    energy_offset_ = e;
    // Energy scale for the growth guard when nothing moves yet: the weight of everything
    // over the domain height.
    double m = 0;
    for (double v : bm_) m += v;
    energy_floor_ = 1e-9 * (m * std::hypot(def_.gx, def_.gy) * (def_.ymax - def_.ymin) + 1e-300) +
                    1e-6 * std::fabs(e - energy_.elastic);
  }
}

void World::index_centred_chunks() {
  const std::size_t nb = bx_.size();
  centred_chunk_.assign(chunk_count(nb), 0);
  for (std::size_t c = 0; c < centred_chunk_.size(); ++c) {
    const std::size_t b0 = c * kChunk, b1 = std::min(nb, b0 + kChunk);
    bool all = belem_[b1] - belem_[b0] == b1 - b0;
    for (std::size_t b = b0; b < b1 && all; ++b) {
      const std::uint32_t e = belem_[b];
      all = belem_[b + 1] == e + 1 && ex_lx_[e] == 0.0 && ex_ly_[e] == 0.0;
    }
    centred_chunk_[c] = all;
  }
}

void World::shrink_storage() {
  // Bodies arrive one by one; give back what vector growth over-reserved.
  for (auto* v : {&bx_, &by_, &ba_, &bvx_, &bvy_, &bw_, &bm_, &bi_, &binv_m_, &binv_i_, &bex_, &bey_,
                  &ex_lx_, &ex_ly_, &ex_xref_, &ex_yref_})
    v->shrink_to_fit();
  for (auto* v : {&belem_, &bcap_, &ex_body_}) v->shrink_to_fit();
  bforce_.shrink_to_fit();
  bfix_.shrink_to_fit();
  ex_mat_.shrink_to_fit();
  disk_.shrink_to_fit();
}

double World::energy_residual() const {
  return energy_.mechanical() + energy_.dissipated_damping + energy_.dissipated_friction - energy_.work_input -
         energy_offset_;
}

Status World::trip(StopReason r, std::string msg) {
  status_ = {r, std::move(msg)};
  return status_;
}

Status World::step() {
  if (!status_.ok()) return status_;
  prepare();
  for (const auto& [b, s] : servos_) {
    const double measured = s.axis == 0 ? bforce_[b].fx : bforce_[b].fy;
    const double v = std::clamp(s.gain * (s.target - measured), -s.max_speed, s.max_speed);
    (s.axis == 0 ? bvx_[b] : bvy_[b]) = v;
  }
  double work = 0;
  bool ok = true;
  if (!sub_bodies_.empty()) step_bonded(work);
  integrate_first_half(work, ok);
  if (!ok) return trip(StopReason::non_finite, "a body's position or velocity is not finite at step " +
                                                   std::to_string(counters_.steps + 1));
  bool in_domain = true;
  int bad_element = -1;
  const Moved moved = update_positions(in_domain, bad_element, true);
  if (!in_domain) {
    const auto e = static_cast<std::size_t>(bad_element);
    return trip(StopReason::left_domain, "element " + std::to_string(bad_element) + " of body " +
                                             std::to_string(ex_body_[e]) + " left the domain at (" + fmt(disk_[e].x) +
                                             ", " + fmt(disk_[e].y) + ") m at t = " + fmt(time_) + " s");
  }
  // A disk-disk gap closes by at most both disks' displacement and growth, a disk-capsule gap
  // by the disk's and the capsule's.
  if (need_rebuild_ || moved.element + growth_ > 0.5 * skin_ || moved.element + moved.capsule + growth_ > skin_cap_)
    rebuild();
  compute_forces(true);
  finish_forces(true);
  reduce_second_half(work, ok);
  energy_.work_input += work;
  time_ += dt_;
  ++counters_.steps;
  if (!ok) return trip(StopReason::non_finite, "a force or velocity is not finite at step " + std::to_string(counters_.steps));
  if (counters_.max_overlap_ratio > def_.max_overlap_ratio)
    return trip(StopReason::overlap, "overlap reached " + fmt(counters_.max_overlap_ratio) +
                                         " of the smaller radius (limit " + fmt(def_.max_overlap_ratio) + ") at t = " +
                                         fmt(time_) + " s: the contacts are too soft or the impact too fast");
  if (def_.check_energy) {
    // Contacts only dissipate, so the mechanical energy less the work put in can only fall.
    // The guard compares it with the lowest value it has had: an unstable step makes it
    // climb again, by the order of the kinetic and elastic energy it creates. (Dissipation
    // is left out: its estimate is first order in dt, and it grows along with a blow-up.)
    const double q = energy_.mechanical() - energy_.work_input - energy_offset_;
    energy_min_ = std::min(energy_min_, q);
    const double scale = energy_.kinetic_translational + energy_.kinetic_rotational + energy_.elastic + energy_floor_;
    if (q - energy_min_ > def_.energy_tolerance * scale)
      return trip(StopReason::energy_growth,
                  "energy grew by " + fmt(q - energy_min_) + " J/m without external work (" +
                      fmt((q - energy_min_) / scale) + " of the kinetic and elastic energy, limit " +
                      fmt(def_.energy_tolerance) + ") at t = " + fmt(time_) + " s: the time step " + fmt(dt_) +
                      " s is unstable");
  }
  return status_;
}

Status World::run(std::int64_t steps) {
  for (std::int64_t s = 0; s < steps; ++s) {
    Status st = step();
    if (!st.ok()) return st;
  }
  return status_;
}

BodyArrays World::body_arrays() {
  return {bx_.data(),  by_.data(),  ba_.data(), bvx_.data(), bvy_.data(), bw_.data(),
          bforce_.data(), bm_.data(), bi_.data(), binv_m_.data(),
          binv_i_.data(), bex_.empty() ? nullptr : bex_.data(), bey_.empty() ? nullptr : bey_.data(), bfix_.data(),
          bsub_.empty() ? nullptr : bsub_.data(), any_frozen_};
}

void World::integrate_first_half(double& fixed_work, bool& finite_ok) {
  const std::size_t nb = bx_.size();
  partial_.resize(std::max(partial_.size(), chunk_count(nb)));
  const BodyArrays B = body_arrays();
  const StepConsts k{0.5 * dt_, dt_, def_.gx, def_.gy};
  for_chunks(exec(), nb, [&](std::size_t chunk, std::size_t b0, std::size_t b1) {
    HalfKickSums s;
    first_half_kick_drift(B, k, b0, b1, s);
    partial_[chunk].work = s.work;
    partial_[chunk].finite = s.finite;
    partial_[chunk].skipped = s.skipped;
    place_elements(chunk, b0, b1, true);  // while the bodies are in cache
  });
  forces_cleared_ = true;
  for (std::size_t c = 0; c < chunk_count(nb); ++c) {
    fixed_work += partial_[c].work;
    finite_ok &= partial_[c].finite;
    frozen_skipped_ += partial_[c].skipped;
  }
}

void World::place_elements(std::size_t chunk, std::size_t b0, std::size_t b1, bool in_step) {
  const Domain box{def_.xmin, def_.xmax, def_.ymin, def_.ymax};
  const std::uint32_t e_first = belem_[b0], e_last = belem_[b1];
  BodyArrays B = body_arrays();
  B.any_frozen = in_step && any_frozen_;
  const PlaceCheck c = chunk < centred_chunk_.size() && centred_chunk_[chunk]
                           ? place_centred(B, disk_.data(), b0, b1, e_first, ex_xref_.data(), ex_yref_.data(), box)
                           : place_rotated(B, disk_.data(), b0, b1,
                                           {belem_.data(), ex_body_.data(), ex_lx_.data(), ex_ly_.data(), ex_xref_.data(),
                                            ex_yref_.data()},
                                           box);
  int bad = -1;
  if (c.any_out)
    for (std::uint32_t e = e_first; e < e_last && bad < 0; ++e) {
      const double x = disk_[e].x, y = disk_[e].y;
      if (!(x >= box.xmin && x <= box.xmax && y >= box.ymin && y <= box.ymax)) bad = static_cast<int>(e);
    }
  partial_[chunk].max_disp2 = c.max_disp2;
  partial_[chunk].bad = bad;
}

void World::write_body_fields() {
  for (std::size_t b = 0; b < bx_.size(); ++b)
    for (std::uint32_t e = belem_[b]; e < belem_[b + 1]; ++e) {
      DiskRecord& d = disk_[e];
      d.bx = bx_[b], d.by = by_[b], d.vx = bvx_[b], d.vy = bvy_[b], d.w = bw_[b];
    }
}

World::Moved World::update_positions(bool& in_domain, int& bad_element, bool bodies_placed) {
  const std::size_t nb = bx_.size();
  partial_.resize(std::max(partial_.size(), chunk_count(nb)));
  if (!bodies_placed)
    for_chunks(exec(), nb, [&](std::size_t chunk, std::size_t b0, std::size_t b1) { place_elements(chunk, b0, b1, false); });
  double disp2 = 0, cap2 = 0;
  for (std::size_t c = 0; c < chunk_count(nb); ++c) {
    disp2 = std::max(disp2, partial_[c].max_disp2);
    if (partial_[c].bad >= 0 && in_domain) in_domain = false, bad_element = partial_[c].bad;
  }
  // Capsules are few: update them in order.
  for (std::size_t k = 0; k < cp_r_.size(); ++k) {
    const std::size_t b = cp_body_[k];
    const double c = std::cos(ba_[b]), s = std::sin(ba_[b]);
    cp_ax_[k] = bx_[b] + c * cp_lax_[k] - s * cp_lay_[k];
    cp_ay_[k] = by_[b] + s * cp_lax_[k] + c * cp_lay_[k];
    cp_bx_[k] = bx_[b] + c * cp_lbx_[k] - s * cp_lby_[k];
    cp_by_[k] = by_[b] + s * cp_lbx_[k] + c * cp_lby_[k];
    // A point of a segment moves by its ends' displacements interpolated: no more than the larger.
    const double da = std::pow(cp_ax_[k] - cp_refx_[2 * k], 2) + std::pow(cp_ay_[k] - cp_refy_[2 * k], 2);
    const double db = std::pow(cp_bx_[k] - cp_refx_[2 * k + 1], 2) + std::pow(cp_by_[k] - cp_refy_[2 * k + 1], 2);
    cap2 = std::max({cap2, da, db});
  }
  return {std::sqrt(disp2), std::sqrt(cap2)};
}

void World::kick_second_half(std::size_t chunk, std::size_t b0, std::size_t b1) {
  HalfKickSums s;
  second_half_kick(body_arrays(), {0.5 * dt_, dt_, def_.gx, def_.gy}, b0, b1, s);
  Partial& p = partial_[chunk];
  p.work = s.work;
  p.ke_t = s.ke_t;
  p.ke_r = s.ke_r;
  p.pe = s.pe;
  p.finite = s.finite;
}

void World::reduce_second_half(double& fixed_work, bool& finite_ok) {
  energy_.kinetic_translational = energy_.kinetic_rotational = energy_.potential = 0;
  for (std::size_t c = 0; c < chunk_count(bx_.size()); ++c) {
    const Partial& p = partial_[c];
    fixed_work += p.work;
    energy_.kinetic_translational += p.ke_t;
    energy_.kinetic_rotational += p.ke_r;
    energy_.potential += p.pe;
    finite_ok &= p.finite;
  }
}

}  // namespace dem
