// The biaxial test (see biaxial.hpp).
#include "dem/scenes/biaxial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "dem/hash.hpp"
#include "dem/mass_properties.hpp"
#include "dem/text.hpp"

namespace dem::scenes {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("biaxial: " + what);
}

// Steps between updates of the membranes' and the top platen's loads, and between checks.
constexpr int kUpdateEvery = 10;
constexpr int kCheckEvery = 200;
constexpr double kSmoothStrain = 0.01;  // running-mean window of the curve, axial strain
constexpr double kRampStrain = 0.002;   // the bottom platen reaches its speed over this axial strain
constexpr double kConsolidationDamping = 0.7;  // World::damp_local while consolidating
// Part of every test's key: raised with any change to this file that changes results, so a
// store does not hand back tests run by older code.
constexpr int kSceneVersion = 2;

class Rig {
 public:
  Rig(const BiaxialSpec& spec, const Bed& sample, const BedSpec& bed_spec, Executor* ex)
      : spec_(spec), world_(make_world(spec, bed_spec)) {
    world_.set_executor(ex);
    const World src = World::load(sample.world);
    const auto sb = src.element_body();
    const auto sx = src.element_x(), sy = src.element_y(), sr = src.element_r();
    // Grains first, in the bed's order, then the platens and the membranes.
    // The mould is filled higher than H0 and struck off: grains whose centre lies above H0 go.
    double top = 0, area = 0;
    const auto by = src.body_y();
    std::vector<std::vector<int>> of(static_cast<std::size_t>(src.body_count()));
    for (int e = 0; e < src.element_count(); ++e) of[sb[e]].push_back(e);
    for (int b = Bed::kFirstGrain; b < src.body_count(); ++b) {
      if (by[static_cast<std::size_t>(b)] > spec.height) continue;
      BodyDef d;
      std::vector<Disk> disks;
      for (int e : of[static_cast<std::size_t>(b)]) {
        d.disks.push_back({sx[e], sy[e], sr[e], 0});
        disks.push_back({sx[e], sy[e], sr[e]});
        top = std::max(top, sy[e] + sr[e]);
      }
      area += union_mass_properties(disks, 1.0, MassModel::disk).mass;
      world_.add_body(d);
      elements_ += static_cast<int>(d.disks.size());
      ++grains_;
    }
    if (top < 0.9 * spec.height)
      throw std::runtime_error("biaxial: the settled sample is " + num(top) + " m high, short of the mould's " + num(spec.height) +
                               " m: fill the mould higher (BedSpec depth)");
    grain_area_ = area;
    const double w = spec.width, reach = 0.5 * w;
    bottom_ = world_.add_wall(-reach, 0, w + reach, 0, 1);
    {
      // The top platen consolidates the sample as a dead load sigma3 W on a free vertical
      // axis (a servo on a prescribed platen is held back by the dashpots of the contacts it
      // drives: |gain| c < 1); it is held still for the shearing.
      BodyDef d;
      d.capsules.push_back({-reach, top, w + reach, top, 0.0, 1});
      d.mass = std::max(0.1 * area * bed_spec.grain.density, 1e-9);  // a tenth of the sample: it follows it quickly
      d.inertia = 1;
      d.fix = kFixVx | kFixOmega | kNoGravity;
      top_ = world_.add_body(d);
    }
    const double rb = spec.membrane.radius;
    // n = H / Rb for the sample's height H (H0 once struck off): neighbours overlap by half
    // and every other disk touches, so the chain straightens without pushing itself apart.
    const int n = spec.membrane_disks > 0 ? spec.membrane_disks : std::max(4, static_cast<int>(std::floor(top / rb)));
    spacing_ = top / n;
    const int extra = static_cast<int>(std::ceil(0.2 * n));
    for (double side : {1.0, -1.0}) {
      Membrane m = add_membrane(world_, side > 0 ? -rb : w + rb, (0.5 - extra) * spacing_, n + 2 * extra, spacing_, side,
                                spec.membrane, 2);
      for (int id : m.bodies) world_.exclude_contact(id, bottom_), world_.exclude_contact(id, top_);
      membranes_.push_back(std::move(m));
    }
    membrane_disks_ = n;
    fx_.assign(static_cast<std::size_t>(world_.body_count()), 0.0);
    fy_.assign(fx_.size(), 0.0);
    const double rho = bed_spec.grain.density;
    d50_ = bed_spec.gsd.diameter_at(0.5) * bed_spec.size_scale;
    strain_rate_ = spec.strain_rate > 0 ? spec.strain_rate : spec.inertial_number / (d50_ * std::sqrt(rho / spec.sigma3));
    update_confinement();
    world_.prepare();
  }

  World& world() { return world_; }
  // The membranes' disks are the last bodies. Local damping leaves their vertical speed alone:
  // each disk's brake grows with the grains pushing on it, and together the brakes held a
  // membrane where it was while the grains dragged it. It then carried a share of the
  // platens' load, so the bottom platen read more than the top one: 13 % in one sample of 60
  // clumps, which did not consolidate in 100,000 steps, and 11 % in the calibration's
  // elongated clumps. Across, the damping stays: the membranes settle against the grains.
  int first_membrane_body() const { return membranes_.front().bodies.front(); }
  double y_bottom() const { return world_.body_y()[static_cast<std::size_t>(bottom_)]; }
  double y_top() const { return world_.body_y()[static_cast<std::size_t>(top_)]; }
  double top_force() const { return world_.body_fy()[static_cast<std::size_t>(top_)]; }
  double bottom_force() const { return -world_.body_fy()[static_cast<std::size_t>(bottom_)]; }

  // Mean distance between the membranes' inner faces over the disks facing the sample, m.
  double width() const {
    const double y0 = y_bottom(), y1 = y_top(), rb = spec_.membrane.radius;
    double mean[2] = {0, 0};
    for (int s = 0; s < 2; ++s) {
      int n = 0;
      for (int b : membranes_[static_cast<std::size_t>(s)].bodies) {
        const double y = world_.body_y()[static_cast<std::size_t>(b)];
        if (y < y0 || y > y1) continue;
        mean[s] += world_.body_x()[static_cast<std::size_t>(b)];
        ++n;
      }
      if (n == 0) throw std::runtime_error("biaxial: no membrane disk faces the sample any more");
      mean[s] /= n;
    }
    return mean[1] - mean[0] - 2 * rb;
  }

  void update_confinement() {
    for (const Membrane& m : membranes_) confining_forces(world_, m, spec_.sigma3, y_bottom(), y_top(), fx_);
    fy_[static_cast<std::size_t>(top_)] = -spec_.sigma3 * width();
    world_.set_body_forces(fx_, fy_);
  }

  // Nothing holds a chain on a frictionless sample where it is while it is sheared: the disk
  // of each membrane nearest the sample's mid-height then keeps to it (half the bottom
  // platen's speed), free across. (Free while consolidating: the membranes carry no load.)
  void pin_middles() {
    const double mid_y = 0.5 * (y_bottom() + y_top());
    for (const Membrane& m : membranes_) {
      int best = m.bodies.front();
      for (int b : m.bodies)
        if (std::fabs(world_.body_y()[static_cast<std::size_t>(b)] - mid_y) <
            std::fabs(world_.body_y()[static_cast<std::size_t>(best)] - mid_y))
          best = b;
      world_.set_fix(best, kFixVy);
      middles_.push_back(best);
    }
  }

  void follow_middle(double vy) {
    for (int mid : middles_) {
      const auto b = static_cast<std::size_t>(mid);
      world_.set_velocity(mid, world_.body_vx()[b], vy, world_.body_omega()[b]);
    }
  }

  void step_or_throw(const char* phase) {
    if (!world_.step().ok())
      throw std::runtime_error(std::string("biaxial test stopped while it ") + phase + ": " + world_.status().message);
  }

  const BiaxialSpec& spec_;
  World world_;
  std::vector<Membrane> membranes_;
  std::vector<int> middles_;  // each membrane's disk held at mid-height while shearing
  std::vector<double> fx_, fy_;
  int bottom_ = -1, top_ = -1, grains_ = 0, elements_ = 0, membrane_disks_ = 0;
  double spacing_ = 0, grain_area_ = 0, d50_ = 0, strain_rate_ = 0;

 private:
  static World make_world(const BiaxialSpec& spec, const BedSpec& bed_spec) {
    MaterialTable mats;
    mats.add(bed_spec.grain);
    MaterialDef platen = bed_spec.grain;
    platen.name = "platen";
    platen.kn = platen.ks = spec.platen_kn;
    platen.friction = 0;
    platen.rolling = RollingModel::none;
    platen.boundary = true;
    mats.add(platen);
    MaterialDef mem;
    mem.name = "membrane";
    mem.density = spec.membrane.density;
    mem.kn = spec.membrane.kn;
    mem.ks = spec.membrane.ks;
    mem.friction = spec.membrane.friction;
    mem.damping_ratio = mem.damping_ratio_t = spec.membrane.damping_ratio;
    mats.add(mem);
    // The membranes pass the platens without touching them (World::exclude_contact); a zero
    // pair keeps that pair's stiffness out of the critical step too.
    mats.set_pair(1, 2, PairParams{});
    WorldDef def;
    def.xmin = -spec.width;
    def.xmax = 2 * spec.width;
    def.ymin = -0.5 * spec.height;
    def.ymax = 1.5 * spec.height;
    def.gx = def.gy = 0;
    def.mass_model = bed_spec.mass_model;
    def.dt_safety = bed_spec.dt_safety;
    return World(def, mats);
  }
};

}  // namespace

Membrane add_membrane(World& w, double x, double y_first, int count, double spacing, double side, const MembraneDef& def,
                      int material) {
  need(count >= 2 && spacing > 0, "a membrane needs two or more disks a positive distance apart");
  Membrane m;
  m.side = side;
  m.spacing = spacing;
  for (int k = 0; k < count; ++k) {
    BodyDef d;
    d.disks.push_back({x, y_first + k * spacing, def.radius, material});
    const int id = w.add_body(d);
    if (!m.bodies.empty()) w.add_bond(m.bodies.back(), id, def.bond_stiffness, def.bond_damping);
    m.bodies.push_back(id);
  }
  return m;
}

void confining_forces(const World& w, const Membrane& m, double sigma3, double y0, double y1, std::vector<double>& fx) {
  const auto by = w.body_y();
  const std::size_t n = m.bodies.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double y = by[static_cast<std::size_t>(m.bodies[k])];
    const double lo = k > 0 ? 0.5 * (y + by[static_cast<std::size_t>(m.bodies[k - 1])]) : y - 0.5 * m.spacing;
    const double hi = k + 1 < n ? 0.5 * (y + by[static_cast<std::size_t>(m.bodies[k + 1])]) : y + 0.5 * m.spacing;
    const double h = std::max(0.0, std::min(hi, y1) - std::max(lo, y0));
    fx[static_cast<std::size_t>(m.bodies[k])] = m.side * sigma3 * h;
  }
}

void validate(const BiaxialSpec& s) {
  need(s.width > 0 && s.width <= 1, "width = " + num(s.width) + " m must be within (0, 1]");
  need(s.height > 0 && s.height <= 2, "height = " + num(s.height) + " m must be within (0, 2]");
  need(s.sigma3 > 0 && s.sigma3 <= 1e8, "sigma3 = " + num(s.sigma3) + " Pa must be within (0, 1e8]");
  const MembraneDef& m = s.membrane;
  need(m.radius > 0 && m.radius < 0.1 * s.height, "membrane radius = " + num(m.radius) + " m must be > 0 and below a tenth of the height");
  need(m.density > 0, "membrane density = " + num(m.density) + " kg/m^3 must be > 0");
  need(m.kn > 0 && m.ks > 0, "membrane kn and ks must be > 0");
  need(m.friction >= 0, "membrane friction = " + num(m.friction) + " must be >= 0");
  need(m.damping_ratio >= 0 && m.damping_ratio < 1, "membrane damping ratio must be within [0, 1)");
  need(m.bond_stiffness > 0, "bond stiffness = " + num(m.bond_stiffness) + " N/m must be > 0");
  need(m.bond_damping >= 0 && m.bond_damping < 1, "bond damping ratio must be within [0, 1)");
  need(s.membrane_disks == 0 || s.membrane_disks >= 4, "membrane_disks = " + std::to_string(s.membrane_disks) + " must be 0 (H0 / Rb) or >= 4");
  need(s.platen_kn > 0, "platen_kn = " + num(s.platen_kn) + " N/m per m must be > 0");
  need(s.inertial_number > 0 && s.inertial_number <= 0.1,
       "inertial_number = " + num(s.inertial_number) + " must be within (0, 0.1] (quasi-static below 1e-3)");
  need(s.strain_rate >= 0, "strain_rate = " + num(s.strain_rate) + " 1/s must be >= 0 (0 = from the inertial number)");
  need(s.max_strain > 0 && s.max_strain <= 0.4, "max_strain = " + num(s.max_strain) + " must be within (0, 0.4]");
  need(s.consolidation_tolerance > 0 && s.consolidation_tolerance <= 0.2,
       "consolidation_tolerance = " + num(s.consolidation_tolerance) + " must be within (0, 0.2]");
  need(s.max_consolidation_strain > 0 && s.max_consolidation_strain < 0.5, "max_consolidation_strain must be within (0, 0.5)");
  need(s.series_points >= 10, "series_points = " + std::to_string(s.series_points) + " must be >= 10");
}

std::string biaxial_canonical(const BiaxialSpec& s, const BedSpec& bed) {
  std::ostringstream o;
  o << std::setprecision(17);
  const MembraneDef& m = s.membrane;
  o << "biaxial=" << kSceneVersion << ";width=" << s.width << ";height=" << s.height << ";sigma3=" << s.sigma3 << ";membrane=" << m.radius << ':'
    << m.density << ':' << m.kn << ':' << m.ks << ':' << m.friction << ':' << m.damping_ratio << ':' << m.bond_stiffness << ':'
    << m.bond_damping << ";membrane_disks=" << s.membrane_disks << ";platen_kn=" << s.platen_kn << ";rate=" << s.inertial_number
    << ':' << s.strain_rate << ";max_strain=" << s.max_strain << ";consolidation=" << s.consolidation_tolerance << ':'
    << s.max_consolidation_strain << ";series=" << s.series_points << ";bed={" << bed_canonical(bed) << '}';
  return o.str();
}

std::string biaxial_key(const BiaxialSpec& spec, const BedSpec& bed) {
  const std::string c = biaxial_canonical(spec, bed);
  const std::uint64_t h = fnv1a64({reinterpret_cast<const std::uint8_t*>(c.data()), c.size()});
  std::ostringstream o;
  o << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

BedSpec biaxial_sample_spec(const BiaxialSpec& spec, BedSpec bed) {
  bed.length = spec.width;
  // Clumps settle to about 0.7 of the height their envelopes were packed to: fill to 1.5 H0
  // and strike off at H0.
  bed.depth = 1.5 * spec.height;
  bed.headroom = 0.1 * spec.height;
  bed.grading_surface = bed.grading_bottom = 1.0;
  bed.charge = ChargeSpec{};
  return bed;
}

std::string series_csv(const BiaxialResult& r, bool header) {
  std::string csv = header ? "axial_strain,deviator_Pa,volumetric_strain,bottom_stress_Pa,width_m,height_m\n" : "";
  for (const BiaxialSample& p : r.series) {
    char line[240];
    std::snprintf(line, sizeof line, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", p.axial_strain, p.deviator, p.volumetric_strain,
                  p.bottom_stress, p.width, p.height);
    csv += line;
  }
  return csv;
}

void analyse_curve(BiaxialResult& r) {
  const auto& s = r.series;
  if (s.empty()) return;
  // A sample tens of grains across reads a ragged curve (force chains building and
  // buckling): the peak and E50 are read off its running mean over 1 % of axial strain,
  // the window narrowed near the start so that it stays centred.
  std::vector<double> q(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    const double e = s[k].axial_strain, half = std::min(0.5 * kSmoothStrain, std::max(0.0, e - s.front().axial_strain));
    double sum = 0;
    int n = 0;
    for (const BiaxialSample& p : s)
      if (std::fabs(p.axial_strain - e) <= half) sum += p.deviator, ++n;
    q[k] = n > 0 ? sum / n : s[k].deviator;
  }
  std::size_t peak = 0;
  for (std::size_t k = 1; k < s.size(); ++k)
    if (q[k] > q[peak]) peak = k;
  r.peak_deviator = q[peak];
  r.strain_at_peak = s[peak].axial_strain;
  r.friction_angle = r.peak_deviator > 0 ? std::asin(r.peak_deviator / (r.peak_deviator + 2 * r.sigma3)) * kDeg : 0.0;
  // E50: the first crossing of half the peak, interpolated.
  const double half = 0.5 * r.peak_deviator;
  r.e50 = std::numeric_limits<double>::quiet_NaN();  // when the curve starts above half its peak
  for (std::size_t k = 1; k <= peak; ++k)
    if (q[k] >= half && q[k - 1] < half) {
      const double f = (half - q[k - 1]) / (q[k] - q[k - 1]);
      const double e = s[k - 1].axial_strain + f * (s[k].axial_strain - s[k - 1].axial_strain);
      if (e > 0) r.e50 = half / e;
      break;
    }
  // Dilatancy: the slope of eps_v over eps_a around the peak.
  const double a = 0.5 * r.strain_at_peak, b = 1.5 * r.strain_at_peak;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (const BiaxialSample& p : s)
    if (p.axial_strain >= a && p.axial_strain <= b) {
      sx += p.axial_strain, sy += p.volumetric_strain, sxx += p.axial_strain * p.axial_strain;
      sxy += p.axial_strain * p.volumetric_strain, ++n;
    }
  const double den = n * sxx - sx * sx;
  r.dilatancy_angle = std::numeric_limits<double>::quiet_NaN();  // too few points around the peak
  if (n >= 3 && den > 0) {
    const double slope = (n * sxy - sx * sy) / den;
    r.dilatancy_angle = std::asin(std::clamp(-slope / (2 - slope), -1.0, 1.0)) * kDeg;
  }
}

BiaxialResult run_biaxial_test(const BiaxialSpec& spec, const Bed& sample, const BedSpec& bed_spec, Executor* ex,
                               const std::function<void(const char*, double)>& progress) {
  validate(spec);
  Rig rig(spec, sample, bed_spec, ex);
  World& w = rig.world();
  BiaxialResult r;
  r.sigma3 = spec.sigma3;
  r.grains = rig.grains_;
  r.elements = rig.elements_;
  r.membrane_disks = rig.membrane_disks_;
  r.d50 = rig.d50_;
  r.strain_rate = rig.strain_rate_;

  // Isotropic consolidation: the membranes push with sigma3 and the top platen with sigma3
  // times the current width, under local damping, until both platens read that within the
  // tolerance, and each other within half of it, at three checks in a row. (Free to slide, the
  // membranes carry no load at rest, so the two platens meet; while the grains still move
  // they read apart, and each can pass within the tolerance of sigma3 on its own.)
  const double h0 = rig.y_top() - rig.y_bottom();
  // Budget: as many steps as the shearing will take, and 100,000 at least. A sample that creeps
  // on past it goes on to shearing when both platens are within five times the tolerance (the
  // result says how close it came), and stops otherwise.
  const std::int64_t budget = std::max<std::int64_t>(
      100000, static_cast<std::int64_t>(spec.max_strain / (rig.strain_rate_ * w.dt())));
  double sum_top = 0, sum_bottom = 0;  // over the checks in a row that met the tolerance
  int good = 0;
  std::int64_t steps = 0;
  double err = 1;
  while (good < 3) {
    for (int k = 0; k < kCheckEvery; ++k, ++steps) {
      if (steps % kUpdateEvery == 0) rig.update_confinement();
      rig.step_or_throw("consolidated");
      w.damp_local(kConsolidationDamping, rig.first_membrane_body());
    }
    const double target = spec.sigma3 * rig.width();
    const double err_top = std::fabs(rig.top_force() / target - 1), err_bottom = std::fabs(rig.bottom_force() / target - 1);
    err = std::max(err_top, err_bottom);
    const double apart = std::fabs(rig.top_force() - rig.bottom_force()) / target;
    good = err < spec.consolidation_tolerance && apart < 0.5 * spec.consolidation_tolerance ? good + 1 : 0;
    if (good <= 1) sum_top = sum_bottom = 0;
    sum_top += rig.top_force(), sum_bottom += rig.bottom_force();
    if (steps >= budget && good < 3) {
      if (err < 5 * spec.consolidation_tolerance) break;
      throw std::runtime_error("biaxial: the sample did not consolidate to sigma3 = " + num(spec.sigma3) + " Pa in " +
                               std::to_string(steps) + " steps: the platens read " + num(err) +
                               " off it (tolerance " + num(spec.consolidation_tolerance) + ")");
    }
    const double shortening = 1 - (rig.y_top() - rig.y_bottom()) / h0;
    if (shortening > spec.max_consolidation_strain)
      throw std::runtime_error("biaxial: the sample shortened by " + num(shortening) + " under sigma3 = " + num(spec.sigma3) +
                               " Pa without reaching it (limit max_consolidation_strain = " + num(spec.max_consolidation_strain) +
                               "): the sample is too loose or the membranes let grains through");
    if (progress) progress("consolidate", std::min(1.0, shortening / spec.max_consolidation_strain));
  }
  r.consolidation_steps = steps;
  r.consolidation_error = err;
  r.consolidation_mismatch = std::fabs(sum_top - sum_bottom) / sum_top;
  w.set_fix(rig.top_, kFixAll | kNoGravity);
  w.set_velocity(rig.top_, 0, 0, 0);

  // Shearing: the bottom platen moves up at the chosen rate, the top one holds.
  const double hc = rig.y_top() - rig.y_bottom(), wc = rig.width(), yb0 = rig.y_bottom();
  r.height = hc;
  r.width = wc;
  r.void_ratio = hc * wc / rig.grain_area_ - 1;
  r.platen_speed = rig.strain_rate_ * hc;
  r.inertial_number = rig.strain_rate_ * rig.d50_ * std::sqrt(bed_spec.grain.density / spec.sigma3);
  rig.pin_middles();
  w.prepare();  // the held platen and pinned disks: the step of the shearing
  r.dt = w.dt();
  r.substeps = w.substeps();
  // The platen speeds up over the first kRampStrain of the shearing: a sudden start would
  // read the sample's inertia as a peak.
  const auto total = static_cast<std::int64_t>(std::ceil(spec.max_strain * hc / (r.platen_speed * w.dt())));
  const std::int64_t every = std::max<std::int64_t>(1, total / spec.series_points);
  double speed = -1;
  for (std::int64_t s = 0; s <= total; ++s) {
    const double strain = (rig.y_bottom() - yb0) / hc;
    const double v = r.platen_speed * std::clamp(0.1 + 0.9 * strain / kRampStrain, 0.1, 1.0);
    if (v != speed) {
      speed = v;
      w.set_velocity(rig.bottom_, 0, v, 0);
      rig.follow_middle(0.5 * v);
    }
    if (s % every == 0 || s == total || strain >= spec.max_strain) {
      const double width = rig.width(), height = rig.y_top() - rig.y_bottom();
      BiaxialSample p;
      p.axial_strain = strain;
      p.deviator = rig.top_force() / width - spec.sigma3;
      p.volumetric_strain = 1 - height * width / (hc * wc);
      p.bottom_stress = rig.bottom_force() / width;
      p.width = width;
      p.height = height;
      r.series.push_back(p);
      r.overlap_max = std::max(r.overlap_max, w.counters().max_overlap_ratio);
      if (progress) progress("shear", strain / spec.max_strain);
    }
    if (s == total || strain >= spec.max_strain) {
      r.shear_steps = s;
      break;
    }
    if (s % kUpdateEvery == 0) rig.update_confinement();
    rig.step_or_throw("sheared");
  }
  // The two platens agree once quasi-static: compare their means over the last tenth.
  const std::size_t n = r.series.size(), from = n - std::max<std::size_t>(1, n / 10);
  double top = 0, bottom = 0;
  for (std::size_t k = from; k < n; ++k) top += r.series[k].deviator + spec.sigma3, bottom += r.series[k].bottom_stress;
  r.platen_mismatch = std::fabs(top - bottom) / top;
  analyse_curve(r);
  return r;
}

}  // namespace dem::scenes
