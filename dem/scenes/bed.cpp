// Bed generation, PAPER.md §2.1 steps 1-5 (see bed.hpp), plus its key, statistics and bytes.
#include "dem/scenes/bed.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "dem/text.hpp"

#include "dem/geometry.hpp"
#include "dem/hash.hpp"
#include "dem/random.hpp"
#include "dem/scenes/charging.hpp"

namespace dem::scenes {
namespace {

// A bin only a few grains across packs badly whatever the fraction: say so.
std::string few_grains_hint(const BedSpec& spec) {
  const double d = spec.gsd.dmax() * spec.size_scale * std::max(spec.grading_surface, spec.grading_bottom);
  const double across = std::min(spec.length, spec.depth) / d;
  return across < 10 ? ", or make the bin larger: it is only " + num(across) + " of its largest grains across" : std::string();
}

constexpr double kPi = std::numbers::pi;

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("bed: " + what);
}

// One grain before it exists: where the radius expansion starts it and what it becomes.
struct Seed {
  double x = 0, y = 0;   // m
  double envelope = 0;   // final envelope radius, m
  double diameter = 0;   // equivalent diameter, m
  double grading = 1;    // size multiplier at its depth, -
  double area = 0;       // union area, m^2
  double angle = 0;      // rad
  std::size_t shape = 0;
};

// Room around the bin inside the domain: five of the largest grain diameters.
double domain_margin(const BedSpec& spec) {
  return 5 * spec.gsd.dmax() * spec.size_scale * std::max(spec.grading_surface, spec.grading_bottom);
}


// Steps 1: sizes from the GSD (by mass), graded with depth, and random sequential
// placement at a reduced size f0 that leaves room to move.
std::vector<Seed> draw_grains(const BedSpec& spec, const std::vector<ShapeFigures>& figs, double f0, Random& rng) {
  const int k_mass = spec.mass_model == MassModel::sphere ? 3 : 2;
  const double g_min = std::min(spec.grading_surface, spec.grading_bottom);
  const auto grading = [&](double y) { return spec.grading_bottom + (spec.grading_surface - spec.grading_bottom) * y / spec.depth; };
  double env_max = 0;
  for (const ShapeFigures& f : figs) env_max = std::max(env_max, 0.5 * spec.gsd.dmax() / f.equivalent_radius);
  env_max *= spec.size_scale * std::max(spec.grading_surface, spec.grading_bottom);
  const double cell = 2 * env_max * f0;
  const int ncx = static_cast<int>(spec.length / cell) + 1, ncy = static_cast<int>(spec.depth / cell) + 1;
  std::vector<std::vector<std::uint32_t>> grid(static_cast<std::size_t>(ncx) * static_cast<std::size_t>(ncy));
  // Sizes first, largest placed first (random placement saturates early when a large
  // grain comes late). Over the depth distribution below, the mean squared multiplier is
  // grading_bottom x grading_surface, which sets how many grains fill the target area.
  struct Draw {
    double d0;
    std::size_t shape;
    double angle;
  };
  std::vector<Draw> draws;
  const double target = spec.pack_fraction * spec.length * spec.depth;
  const double mean_g2 = spec.grading_bottom * spec.grading_surface;
  for (double expected = 0; expected < target;) {
    Draw d;
    d.shape = spec.shape_model == ShapeModel::clump ? static_cast<std::size_t>(rng.next() % figs.size()) : 0;
    d.d0 = spec.gsd.sample(rng, k_mass) * spec.size_scale;
    d.angle = rng.uniform(0, 2 * kPi);
    const double env = 0.5 * d.d0 / figs[d.shape].equivalent_radius;
    expected += kPi * env * env * mean_g2;
    draws.push_back(d);
  }
  std::stable_sort(draws.begin(), draws.end(), [&](const Draw& a, const Draw& b) {
    return a.d0 / figs[a.shape].equivalent_radius > b.d0 / figs[b.shape].equivalent_radius;
  });
  std::vector<Seed> out;
  double area = 0;
  for (const Draw& d : draws) {
    Seed s;
    s.shape = d.shape;
    s.angle = d.angle;
    const double d0 = d.d0;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 200000)
        throw std::runtime_error("bed: no room left for grain " + std::to_string(out.size() + 1) +
                                 " in the random placement (area fraction " + num(area / (spec.length * spec.depth) * f0 * f0) +
                                 " placed); lower pack_fraction (now " + num(spec.pack_fraction) + ")" + few_grains_hint(spec));
      // Depth drawn with weight 1/grading^2, so that the grain area per unit depth is uniform.
      double y;
      do y = rng.uniform(0, spec.depth); while (rng.uniform() >= std::pow(g_min / grading(y), 2));
      s.grading = grading(y);
      s.diameter = d0 * s.grading;
      s.envelope = 0.5 * s.diameter / figs[s.shape].equivalent_radius;
      const double r = s.envelope * f0;
      if (2 * r >= spec.length || 2 * r >= spec.depth)
        throw std::invalid_argument("bed: a grain " + num(2 * s.envelope) + " m across does not fit the " + num(spec.length) + " x " +
                                    num(spec.depth) + " m bin: make the bin longer and deeper than its grains, or size_scale smaller");
      const double x = rng.uniform(r, spec.length - r);
      if (y < r || y > spec.depth - r) continue;  // clear of the floor and the lid
      const int cx = std::min(ncx - 1, static_cast<int>(x / cell)), cy = std::min(ncy - 1, static_cast<int>(y / cell));
      bool free = true;
      for (int gy = std::max(0, cy - 1); free && gy <= std::min(ncy - 1, cy + 1); ++gy)
        for (int gx = std::max(0, cx - 1); free && gx <= std::min(ncx - 1, cx + 1); ++gx)
          for (std::uint32_t q : grid[static_cast<std::size_t>(gy * ncx + gx)]) {
            const Seed& o = out[q];
            const double rr = r + o.envelope * f0;
            if ((o.x - x) * (o.x - x) + (o.y - y) * (o.y - y) < rr * rr) { free = false; break; }
          }
      if (!free) continue;
      grid[static_cast<std::size_t>(cy * ncx + cx)].push_back(static_cast<std::uint32_t>(out.size()));
      s.x = x;
      s.y = y;
      break;
    }
    s.area = figs[s.shape].area * s.envelope * s.envelope;
    area += kPi * s.envelope * s.envelope;
    out.push_back(s);
  }
  return out;
}

// Steps 2-3: stiff frictionless envelope disks grow in the closed bin, without gravity,
// until they have their full size, and relax to equilibrium. Returns the steps taken.
constexpr double kPackDtSafety = 0.2;  // the packing's own step, as a fraction of its critical one

std::int64_t pack(const BedSpec& spec, std::vector<Seed>& g, double f0, Executor* ex, const BedProgress& progress, double& height) {
  MaterialDef soft = spec.grain;
  soft.name = "packing";
  soft.kn = soft.ks = spec.pack_kn;
  soft.friction = 0;
  soft.damping_ratio = 0.7;
  soft.damping_ratio_t = 0;
  soft.rolling = RollingModel::none;
  MaterialDef wall = soft;
  wall.name = "packing wall";
  wall.kn = wall.ks = 10 * spec.pack_kn;
  wall.boundary = true;
  MaterialTable mats;
  mats.add(soft);
  mats.add(wall);
  WorldDef def;
  const double margin = domain_margin(spec);
  def.xmin = -margin, def.xmax = spec.length + margin, def.ymin = -margin, def.ymax = 2 * spec.depth + margin;
  def.gx = def.gy = 0;
  def.mass_model = spec.mass_model;
  // The packing is geometry, not the soil's physics: it grows and drags the grains per step,
  // so it runs at the default step whatever dt_safety the soil is given (at a smaller step
  // the same number of growth steps would grow the grains faster than they can rearrange).
  def.dt_safety = kPackDtSafety;
  def.check_energy = false;  // growth puts in elastic energy that is not work
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(0, 0, spec.length, 0, 1);
  w.add_wall(0, 0, 0, 2 * spec.depth, 1);
  w.add_wall(spec.length, 0, spec.length, 2 * spec.depth, 1);
  // The lid holds a small pressure (mean overlap about 2e-4 of the radius, sigma = kn delta / 2)
  // and rises when the grains push harder: a narrow bin or a blocky GSD jams below
  // pack_fraction, and the bed is then a little deeper instead of overlapped.
  const int lid = w.add_wall(0, spec.depth, spec.length, spec.depth, 1);
  const double lid_force = 0.5 * spec.pack_kn * 2e-4 * spec.length;  // N/m
  double rmin = INFINITY;
  for (const Seed& s : g) {
    BodyDef b;
    b.disks.push_back({s.x, s.y, s.envelope * f0, 0});
    w.add_body(b);
    rmin = std::min(rmin, s.envelope * f0);
  }
  // Servo gain below the stability limit of the lid on its contacts: a speed v changes the
  // force by about k_lid v dt per step, k_lid = (contacts along the lid) x wall stiffness.
  ServoDef servo;
  servo.axis = 1;
  servo.target = lid_force;
  servo.max_speed = 0.5;  // m/s: closing speeds up to this keep overlaps below 1 % (omega R ~ 100 m/s)
  const double k_lid = spec.length / (2 * rmin) * wall.kn;
  servo.gain = -0.5 / (k_lid * w.dt());
  w.set_servo(lid, servo);
  const double per_step = std::pow(1.0 / f0, 1.0 / spec.growth_steps);
  double f = f0;
  std::int64_t steps = 0;
  const std::int64_t limit = 10 * static_cast<std::int64_t>(spec.growth_steps);
  while (f < 1.0) {
    if (steps >= limit)
      throw std::runtime_error("bed: the radius expansion jammed at " + num(f) + " of the full grain size; lower pack_fraction (now " +
                               num(spec.pack_fraction) + ")" + few_grains_hint(spec));
    // Growth pauses while some overlap exceeds 2 % of the smaller radius, so that a jam
    // is relieved by the lid rising instead of by overlaps building up.
    if (w.counters().max_overlap_ratio < 0.02) {
      const double s = std::min(per_step, 1.0 / f);
      w.scale_bodies(s);
      f = s == 1.0 / f ? 1.0 : f * s;
    }
    if (!w.step().ok()) throw std::runtime_error("bed: packing stopped: " + w.status().message);
    ++steps;
    // Background drag: with few contacts, contact damping alone lets the growth fling the
    // grains about; 1 % per step relaxes the packing without freezing it.
    w.damp_velocities(0.999);
    if (progress && steps % 500 == 0) progress("pack", std::log(f / f0) / std::log(1.0 / f0));
  }
  // Below jamming, "equilibrium" is a packing without overlaps: relax until the largest
  // overlap is below 0.1 % of the smaller radius. Overlap left over would be released as
  // a burst when the real parameters come on.
  const std::int64_t relax_limit = std::max(20000, spec.growth_steps);
  for (std::int64_t k = 0; k < relax_limit && w.counters().max_overlap_ratio > 1e-3; ++k, ++steps) {
    if (!w.step().ok()) throw std::runtime_error("bed: packing stopped: " + w.status().message);
    w.damp_velocities(0.999);
  }
  if (w.counters().max_overlap_ratio > 0.01)
    throw std::runtime_error("bed: the packing did not relax (largest overlap " + num(w.counters().max_overlap_ratio) +
                             " of the smaller radius); lower pack_fraction (now " + num(spec.pack_fraction) + ")");
  const auto bx = w.body_x(), by = w.body_y();
  for (std::size_t k = 0; k < g.size(); ++k) g[k].x = bx[k + 4], g[k].y = by[k + 4];
  height = std::max(spec.depth, by[static_cast<std::size_t>(lid)]);
  return steps;
}

// Grain-grain contacts per grain, a pair of clumps counted once however many disks touch.
double coordination(const World& w, int first_grain) {
  const auto body = w.element_body();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (const World::ContactView& c : w.touching_contacts()) {
    if (c.capsule) continue;
    std::uint32_t a = body[static_cast<std::size_t>(c.element)], b = body[static_cast<std::size_t>(c.other)];
    if (static_cast<int>(a) < first_grain || static_cast<int>(b) < first_grain) continue;
    pairs.push_back({std::min(a, b), std::max(a, b)});
  }
  std::sort(pairs.begin(), pairs.end());
  const auto n = static_cast<double>(std::unique(pairs.begin(), pairs.end()) - pairs.begin());
  const int grains = w.body_count() - first_grain;
  return grains > 0 ? 2.0 * n / grains : 0.0;
}

// A small little-endian writer and reader for the bed header.
struct Bytes {
  std::vector<std::uint8_t> b;
  template <class T>
  void pod(T v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof v);
  }
};
struct Reader {
  std::span<const std::uint8_t> b;
  std::size_t at = 0;
  template <class T>
  T pod() {
    if (at + sizeof(T) > b.size()) throw std::runtime_error("bed bytes are truncated");
    T v;
    std::memcpy(&v, b.data() + at, sizeof v);
    at += sizeof v;
    return v;
  }
};
constexpr char kMagic[8] = {'R', 'G', 'B', 'E', 'D', '0', '0', '1'};

}  // namespace

MaterialDef BedSpec::default_grain() {
  MaterialDef m;
  m.name = "regolith (Table 2)";
  return m;  // MaterialDef's defaults are PAPER.md Table 2
}

MaterialDef BedSpec::default_wall() {
  MaterialDef m = default_grain();
  m.name = "bin wall";
  m.boundary = true;
  return m;
}

void validate(const BedSpec& s) {
  const auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  need(pos(s.length), "length = " + num(s.length) + " m must be > 0");
  need(pos(s.depth), "depth = " + num(s.depth) + " m must be > 0");
  need(std::isfinite(s.headroom) && s.headroom >= 0, "headroom = " + num(s.headroom) + " m must be >= 0");
  need(pos(s.size_scale), "size_scale = " + num(s.size_scale) + " must be > 0");
  need(pos(s.grading_surface), "grading_surface = " + num(s.grading_surface) + " must be > 0");
  need(pos(s.grading_bottom), "grading_bottom = " + num(s.grading_bottom) + " must be > 0");
  need(std::isfinite(s.gravity) && s.gravity >= 0, "gravity = " + num(s.gravity) + " m/s^2 must be >= 0");
  need(s.pack_fraction >= 0.3 && s.pack_fraction <= 0.88, "pack_fraction = " + num(s.pack_fraction) + " must be within 0.3-0.88");
  need(pos(s.pack_kn), "pack_kn = " + num(s.pack_kn) + " N/m must be > 0");
  need(s.growth_steps >= 10, "growth_steps = " + std::to_string(s.growth_steps) + " must be >= 10");
  need(s.dt_safety > 0 && s.dt_safety <= 1, "dt_safety = " + num(s.dt_safety) + " must be within (0, 1]");
  if (s.shape_model == ShapeModel::clump) {
    need(!s.shapes.empty(), "the clump shape model needs at least one shape template");
    for (const ShapeTemplate& t : s.shapes) validate(t);
  }
  dem::validate(s.grain);
  dem::validate(s.wall);
  dem::validate(s.charge);
  need(s.wall.boundary, "the wall material must be a boundary material");
}

std::string bed_canonical(const BedSpec& s) {
  std::ostringstream o;
  o << std::setprecision(17);
  o << "physics=" << kPhysicsVersion << ";length=" << s.length << ";depth=" << s.depth << ";headroom=" << s.headroom;
  o << ";gsd=";
  for (const GsdPoint& p : s.gsd.points()) o << p.diameter << ':' << p.passing << ',';
  o << ";shape_model=" << (s.shape_model == ShapeModel::clump ? "clump" : "disk");
  if (s.shape_model == ShapeModel::clump) {
    o << ";shapes=";
    for (const ShapeTemplate& t : s.shapes) {
      o << t.centre << '[';
      for (const Lobe& l : t.lobes) o << l.angle_deg << ':' << l.distance << ':' << l.radius << ',';
      o << ']';
    }
  }
  o << ";size_scale=" << s.size_scale << ";grading=" << s.grading_surface << ':' << s.grading_bottom;
  for (const MaterialDef* m : {&s.grain, &s.wall})
    o << ";material=" << m->density << ':' << m->kn << ':' << m->ks << ':' << m->friction << ':' << m->damping_ratio << ':'
      << m->damping_ratio_t << ':' << static_cast<int>(m->rolling) << ':' << m->rolling_friction << ':'
      << m->rolling_stiffness_coeff << ':' << m->boundary;
  o << ";mass_model=" << (s.mass_model == MassModel::disk ? "disk" : "sphere") << ";gravity=" << s.gravity;
  o << ";pack=" << s.pack_fraction << ':' << s.pack_kn << ':' << s.growth_steps;
  o << ";settle=" << s.settle.kinetic_ratio << ':' << s.settle.unbalanced_ratio << ':' << s.settle.max_steps << ':'
    << s.settle.check_every << ':' << s.settle.kinetic_damping << ':' << s.settle.local_damping;
  if (s.charge.enabled())
    o << ";charge=" << s.charge.scale << ':' << s.charge.field << ':' << s.charge.subsolar_angle_deg << ':' << s.charge.photon_ev
      << ':' << s.charge.work_function_ev << ':' << s.charge.coulomb << ':' << s.charge.debye_length << ':' << s.charge.cutoff;
  o << ";dt_safety=" << s.dt_safety << ";seed=" << s.seed;
  if (s.given) {
    // The given grains themselves, to the bit, in their order.
    std::uint64_t h = fnv1a64({});
    for (const GivenDisk& d : *s.given)
      h = fnv1a64({reinterpret_cast<const std::uint8_t*>(&d), sizeof d}, h);
    o << ";given=" << s.given->size() << ':' << std::hex << h << std::dec;
  }
  // Beds whose packing step differed from their dt_safety before the packing got its own
  // step are new beds: their key changes; beds at the default step are the same to the bit.
  if (s.dt_safety != kPackDtSafety) o << ";pack_dt_safety=" << kPackDtSafety;
  return o.str();
}

std::string not_settled_message(const BedStats& st, const BedSpec& spec) {
  std::string m = "the bed did not settle in " + std::to_string(st.settle_steps) + " steps: kinetic ratio " + num(st.kinetic_ratio) +
                  " (limit " + num(spec.settle.kinetic_ratio) + "), unbalanced-force ratio " + num(st.unbalanced_ratio) + " (limit " +
                  num(spec.settle.unbalanced_ratio) + ")";
  if (spec.dt_safety > 0.5)
    m += "; dt_safety = " + num(spec.dt_safety) + " is close to the critical step, where the grains keep rattling (0.2 is the default)";
  else
    m += "; raise max_settle_steps, or the ratios";
  return m;
}

std::string bed_key(const BedSpec& spec) {
  const std::string c = bed_canonical(spec);
  const std::uint64_t h = fnv1a64({reinterpret_cast<const std::uint8_t*>(c.data()), c.size()});
  std::ostringstream o;
  o << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

std::int64_t settle_budget(const BedSpec& spec, double gravity, double dt) {
  if (spec.settle.max_steps > 0) return spec.settle.max_steps;
  if (!(gravity > 0) || !(dt > 0)) return 400000;
  return static_cast<std::int64_t>(20.0 * std::sqrt(2.0 * spec.depth / gravity) / dt) + 10000;
}

double surface_height(const World& w, int first_body, double x0, double x1, double column) {
  const int nc = std::max(1, static_cast<int>((x1 - x0) / column));
  std::vector<double> top(static_cast<std::size_t>(nc), -INFINITY);
  const auto ex = w.element_x(), ey = w.element_y(), er = w.element_r();
  const auto body = w.element_body();
  for (std::size_t e = 0; e < ex.size(); ++e) {
    if (static_cast<int>(body[e]) < first_body || ex[e] < x0 || ex[e] >= x1) continue;
    const auto c = std::min(nc - 1, static_cast<int>((ex[e] - x0) / (x1 - x0) * nc));
    top[static_cast<std::size_t>(c)] = std::max(top[static_cast<std::size_t>(c)], ey[e] + er[e]);
  }
  double sum = 0;
  int n = 0;
  for (double t : top)
    if (std::isfinite(t)) sum += t, ++n;
  return n > 0 ? sum / n : 0.0;
}

namespace {

// Steps 4-5 for grains in place (bodies in Morton order, union area `grain_area`): the bin's
// floor and side walls up to `top`, the real parameters and gravity, and settling. Fills the
// bed's stats but the GSD match; surface heights are taken over columns of width `column`.
World settle_in_bin(const BedSpec& spec, double top, const std::vector<BodyDef>& grains, double grain_area, double column,
                    Executor* ex, const BedProgress& progress, BedStats& st) {
  MaterialTable mats;
  mats.add(spec.grain);
  mats.add(spec.wall);
  WorldDef def;
  const double margin = domain_margin(spec);
  def.xmin = -margin, def.xmax = spec.length + margin, def.ymin = -margin, def.ymax = top + margin;
  def.gx = 0;
  def.gy = -spec.gravity;
  def.mass_model = spec.mass_model;
  def.dt_safety = spec.dt_safety;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(0, 0, spec.length, 0, 1);
  w.add_wall(0, 0, 0, top, 1);
  w.add_wall(spec.length, 0, spec.length, top, 1);
  int elements = 0;
  for (const BodyDef& b : grains) {
    elements += static_cast<int>(b.disks.size());
    w.add_body(b);
  }
  std::optional<ChargeForces> charge;
  if (spec.charge.enabled()) {
    charge.emplace(w, Bed::kFirstGrain, spec.charge, spec.grain.density);
    charge->apply(w);
    st.charge_ratio_max = charge->ratio_max(spec.gravity);
    st.charge_ratio_mean = charge->ratio_mean(spec.gravity);
  }
  std::function<void(World&, std::int64_t)> follow;
  if (charge && charge->moves_with_grains())
    follow = [&](World& world, std::int64_t step) {
      if (step % kChargeUpdate == 0) charge->apply(world);
    };
  SettleCriteria criteria = spec.settle;
  criteria.max_steps = settle_budget(spec, spec.gravity, w.dt());
  SettleResult r;
  try {
    r = settle(
        w, criteria,
        [&](const SettleResult& now) {
          if (progress) progress("settle", static_cast<double>(now.steps) / static_cast<double>(criteria.max_steps));
        },
        follow);
  } catch (const std::runtime_error& e) {
    if (!charge || w.status().reason != StopReason::left_domain) throw;
    // Charged grains that leave the bin were lifted: say by how much the charges outweigh gravity.
    throw std::runtime_error(std::string(e.what()) + ": the charges lift grains (electrostatic force up to " +
                             num(charge->ratio_max(spec.gravity)) + " x their weight" +
                             (spec.charge.coulomb ? ", the grains' mutual repulsion included" : "") + "); lower charge_scale (now " +
                             num(spec.charge.scale) + ")");
  }
  st.grains = static_cast<int>(grains.size());
  st.elements = elements;
  st.settle_steps = r.steps;
  st.settled = r.settled;
  st.kinetic_ratio = r.kinetic_ratio;
  st.unbalanced_ratio = r.unbalanced_ratio;
  st.dt = w.dt();
  st.surface_y = surface_height(w, Bed::kFirstGrain, 0, spec.length, column);
  st.packing_fraction = st.surface_y > 0 ? grain_area / (spec.length * st.surface_y) : 0.0;
  st.coordination = coordination(w, Bed::kFirstGrain);
  return w;
}

// The disks of a body, for the union's area and mass.
std::vector<Disk> disks_of(const BodyDef& b) {
  std::vector<Disk> d;
  for (const DiskDef& e : b.disks) d.push_back({e.x, e.y, e.r});
  return d;
}

// A bed of given grains (spec.given, placed by given_bed_spec): settled in the bin as it is.
Bed settle_given(const BedSpec& spec, Executor* ex, const BedProgress& progress) {
  std::vector<BodyDef> grains = bodies_of(*spec.given);
  std::vector<double> dia;
  double rmax = 0, total = 0;
  for (const BodyDef& b : grains) {
    for (const DiskDef& e : b.disks) rmax = std::max(rmax, e.r);
    const double a = union_area_moments(disks_of(b)).area;
    dia.push_back(2 * std::sqrt(a / std::numbers::pi));
    total += a;
  }
  const std::vector<std::size_t> order = morton_order(grains.size(), 2 * rmax, [&](std::size_t k) {
    return std::pair{grains[k].disks[0].x, grains[k].disks[0].y};
  });
  std::vector<BodyDef> placed;
  for (std::size_t k : order) placed.push_back(std::move(grains[k]));
  Bed bed;
  bed.key = bed_key(spec);
  const double column = *std::max_element(dia.begin(), dia.end());  // the largest grain
  const World w = settle_in_bin(spec, spec.depth + spec.headroom, placed, total, column, ex, progress, bed.stats);
  const auto bm = w.body_mass();
  std::vector<double> d_sorted, mass;
  for (std::size_t q = 0; q < order.size(); ++q) {
    d_sorted.push_back(dia[order[q]]);
    mass.push_back(bm[q + Bed::kFirstGrain]);
  }
  bed.stats.gsd_ks = ks_distance(spec.gsd, d_sorted, mass);
  bed.world = w.save();
  return bed;
}

}  // namespace

BedSpec given_bed_spec(std::vector<GivenDisk> disks, BedSpec base) {
  const DiskBox box = bounding_box(disks);
  for (GivenDisk& d : disks) d.x -= box.x0, d.y -= box.y0;
  base.length = box.x1 - box.x0;
  base.depth = box.y1 - box.y0;
  // The grains' equivalent diameters by mass, every 5 %: the wheel takes its d50 from here.
  const std::vector<BodyDef> grains = bodies_of(disks);
  std::vector<std::pair<double, double>> dm;  // equivalent diameter, mass
  double total = 0;
  bool clumps = false;
  for (const BodyDef& b : grains) {
    const std::vector<Disk> d = disks_of(b);
    clumps |= d.size() > 1;
    const double a = union_area_moments(d).area;
    const double m = union_mass_properties(d, base.grain.density, base.mass_model).mass;
    dm.push_back({2 * std::sqrt(a / std::numbers::pi), m});
    total += m;
  }
  std::sort(dm.begin(), dm.end());
  std::vector<GsdPoint> pts{{dm.front().first * (1 - 1e-9), 0}};  // 0 % just below the smallest grain
  double passing = 0;
  std::size_t k = 0;
  for (int step = 1; step <= 20; ++step) {
    const double p = 5.0 * step;
    while (k + 1 < dm.size() && 100 * (passing + dm[k].second) / total < p) passing += dm[k++].second;
    const double d = step == 20 ? dm.back().first : dm[k].first;
    if (d > pts.back().diameter) pts.push_back({d, p});
    else pts.back().passing = p;  // the same diameter reaches further up the curve
  }
  pts.back().passing = 100;
  base.gsd = Gsd(pts);
  base.size_scale = base.grading_surface = base.grading_bottom = 1;
  base.shape_model = clumps ? ShapeModel::clump : ShapeModel::disk;
  base.given = std::make_shared<const std::vector<GivenDisk>>(std::move(disks));
  return base;
}

Bed generate_bed(const BedSpec& spec, Executor* ex, const BedProgress& progress) {
  validate(spec);
  if (spec.given) return settle_given(spec, ex, progress);
  std::vector<ShapeTemplate> shapes = spec.shape_model == ShapeModel::clump ? spec.shapes : std::vector<ShapeTemplate>{disk_shape()};
  std::vector<ShapeFigures> figs;
  for (const ShapeTemplate& t : shapes) figs.push_back(shape_figures(t));
  Random rng(spec.seed);
  const double f0 = std::sqrt(0.4 / spec.pack_fraction);
  std::vector<Seed> g = draw_grains(spec, figs, f0, rng);
  Bed bed;
  bed.key = bed_key(spec);
  double packed = spec.depth;  // the lid's final height, m
  bed.stats.pack_steps = pack(spec, g, f0, ex, progress, packed);

  // Steps 4-5: each envelope becomes a grain of its template (centre disk R0 and angular
  // disks inside the envelope), under the real parameters and gravity, with the lid gone.
  double env_max = 0, area = 0;
  for (const Seed& s : g) env_max = std::max(env_max, s.envelope), area += s.area;
  // Body kFirstGrain + q is grain order[q].
  const std::vector<std::size_t> order = morton_order(g.size(), 2 * env_max, [&](std::size_t k) { return std::pair{g[k].x, g[k].y}; });
  std::vector<BodyDef> grains;
  for (std::size_t k : order) {
    const Seed& s = g[k];
    BodyDef& b = grains.emplace_back();
    for (const Disk& d : shape_disks(shapes[s.shape], s.envelope, s.x, s.y, s.angle)) b.disks.push_back({d.x, d.y, d.r, 0});
  }
  const World w = settle_in_bin(spec, packed + spec.headroom, grains, area, 2 * env_max, ex, progress, bed.stats);
  // GSD match on the sizes before grading: diameter and mass divided by the multiplier
  // (mass by its k-th power), so a graded bed is checked against the curve it was drawn from.
  const int k_mass = spec.mass_model == MassModel::sphere ? 3 : 2;
  std::vector<double> dia, mass;
  const auto bm = w.body_mass();
  for (std::size_t q = 0; q < order.size(); ++q) {
    const Seed& s = g[order[q]];
    dia.push_back(s.diameter / s.grading / spec.size_scale);
    mass.push_back(bm[q + Bed::kFirstGrain] / std::pow(s.grading, k_mass));
  }
  bed.stats.gsd_ks = ks_distance(spec.gsd, dia, mass);
  bed.world = w.save();
  return bed;
}

std::vector<std::uint8_t> Bed::save() const {
  Bytes o;
  o.b.insert(o.b.end(), kMagic, kMagic + 8);
  o.pod<std::uint64_t>(key.size());
  o.b.insert(o.b.end(), key.begin(), key.end());
  o.pod<std::int32_t>(stats.grains);
  o.pod<std::int32_t>(stats.elements);
  for (double v : {stats.surface_y, stats.packing_fraction, stats.coordination, stats.gsd_ks, stats.dt, stats.kinetic_ratio,
                   stats.unbalanced_ratio, stats.charge_ratio_max, stats.charge_ratio_mean})
    o.pod(v);
  o.pod<std::int64_t>(stats.pack_steps);
  o.pod<std::int64_t>(stats.settle_steps);
  o.pod<std::uint8_t>(stats.settled);
  o.pod<std::uint64_t>(world.size());
  o.b.insert(o.b.end(), world.begin(), world.end());
  return o.b;
}

Bed Bed::load(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0) throw std::runtime_error("not a regolith bed (bad magic)");
  Reader r{bytes, 8};
  Bed b;
  const auto n = r.pod<std::uint64_t>();
  if (n > 64 || r.at + n > bytes.size()) throw std::runtime_error("bed bytes are corrupt (key length)");
  b.key.assign(reinterpret_cast<const char*>(bytes.data() + r.at), n);
  r.at += n;
  b.stats.grains = r.pod<std::int32_t>();
  b.stats.elements = r.pod<std::int32_t>();
  for (double* v : {&b.stats.surface_y, &b.stats.packing_fraction, &b.stats.coordination, &b.stats.gsd_ks, &b.stats.dt,
                    &b.stats.kinetic_ratio, &b.stats.unbalanced_ratio, &b.stats.charge_ratio_max, &b.stats.charge_ratio_mean})
    *v = r.pod<double>();
  b.stats.pack_steps = r.pod<std::int64_t>();
  b.stats.settle_steps = r.pod<std::int64_t>();
  b.stats.settled = r.pod<std::uint8_t>() != 0;
  const auto w = r.pod<std::uint64_t>();
  if (r.at + w != bytes.size()) throw std::runtime_error("bed bytes are corrupt (world length)");
  b.world.assign(bytes.begin() + static_cast<std::ptrdiff_t>(r.at), bytes.end());
  World::load(b.world);  // validates the world bytes now rather than at first use
  return b;
}

}  // namespace dem::scenes
