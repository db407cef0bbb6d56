// Validation scenes with closed-form answers (see validation.hpp).
#include "dem/scenes/validation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "dem/contact_law.hpp"
#include "dem/quadrature.hpp"
#include "dem/random.hpp"
#include "dem/world.hpp"

namespace dem::scenes {
namespace {

constexpr double kG = 9.81;  // m/s^2

MaterialDef boundary_copy(MaterialDef m, const char* name) {
  m.name = name;
  m.boundary = true;
  return m;
}

}  // namespace

bool Check::pass() const { return std::isfinite(measured) && std::fabs(measured - expected) <= tolerance; }

MaterialDef table2_material() {
  MaterialDef m;
  m.name = "regolith (Table 2)";
  m.density = 2770;
  m.kn = 5e7;
  m.ks = 5e7;
  m.friction = 0.18;
  m.damping_ratio = 0.7;
  m.damping_ratio_t = 0.7;
  return m;
}

ImpactResult normal_impact(double zeta, bool against_wall, double steps_per_contact) {
  MaterialDef grain = table2_material();
  grain.friction = 0;
  grain.damping_ratio = grain.damping_ratio_t = zeta;
  MaterialTable mats;
  mats.add(grain);
  mats.add(boundary_copy(grain, "wall"));
  const double r = 0.5e-3, v0 = 0.1, gap = 0.05e-3;  // m, m/s, m
  const double m = grain.density * M_PI * r * r;
  const double m_eff = against_wall ? m : 0.5 * m;
  const double omega0 = std::sqrt(grain.kn / m_eff);
  ImpactResult out;
  out.expected_contact_time = closed_form::contact_time_clipped(zeta, omega0);
  out.expected_restitution = closed_form::restitution_clipped(zeta);
  out.textbook_restitution = closed_form::restitution_unclipped(zeta);
  WorldDef def;
  def.gx = def.gy = 0;
  def.xmin = def.ymin = -0.01;
  def.xmax = def.ymax = 0.01;
  def.dt = out.expected_contact_time / steps_per_contact;
  World w(def, mats);
  int a = -1, b = -1;
  if (against_wall) {
    w.add_wall(0, -0.005, 0, 0.005, 1);
    BodyDef d;
    d.disks.push_back({-(r + gap), 0, r, 0});
    d.vx = v0;
    a = w.add_body(d);
  } else {
    BodyDef d;
    d.disks.push_back({-(r + 0.5 * gap), 0, r, 0});
    d.vx = v0;
    a = w.add_body(d);
    d.disks[0].x = r + 0.5 * gap;
    d.vx = -v0;
    b = w.add_body(d);
  }
  out.dt = w.dt();
  const auto rel_v = [&] { return w.body_vx()[a] - (b >= 0 ? w.body_vx()[b] : 0.0); };
  const double v_before = rel_v();
  std::int64_t force_steps = 0;
  bool started = false;
  for (int s = 0; s < 100000; ++s) {
    if (!w.step().ok()) throw std::runtime_error("impact scene stopped: " + w.status().message);
    const bool loaded = w.body_fx()[a] != 0.0;
    if (loaded) started = true, ++force_steps;
    if (started && !loaded) break;
  }
  // A force evaluated at step k acts over the half steps on either side of it, so the
  // loaded steps times dt is the contact time to within one step.
  out.contact_time = static_cast<double>(force_steps) * out.dt;
  out.restitution = -rel_v() / v_before;
  return out;
}

GasResult energy_gas(int n, std::int64_t steps, std::uint64_t seed, double dt_safety, Executor* ex) {
  MaterialDef grain = table2_material();
  grain.friction = 0;
  grain.damping_ratio = grain.damping_ratio_t = 0;
  MaterialTable mats;
  mats.add(grain);
  mats.add(boundary_copy(grain, "wall"));
  Random rng(seed);
  // Radii as in the beds (0.25-1.0 mm): the smallest disk sets the step, so most collisions
  // are resolved with more steps than the 0.25 mm pairs.
  const double rmin = 0.25e-3, rmax = 1.0e-3;
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const double pitch = 4.0 * rmax;  // area fraction about 0.09
  const double L = side * pitch;
  WorldDef def;
  def.gx = def.gy = 0;
  def.xmin = def.ymin = -0.01;
  def.xmax = def.ymax = L + 0.01;
  def.dt_safety = dt_safety;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(0, 0, L, 0, 1);
  w.add_wall(L, 0, L, L, 1);
  w.add_wall(L, L, 0, L, 1);
  w.add_wall(0, L, 0, 0, 1);
  for (int k = 0; k < n; ++k) {
    BodyDef d;
    const double x = (k % side + 0.5) * pitch, y = (k / side + 0.5) * pitch;
    d.disks.push_back({x, y, rng.uniform(rmin, rmax), 0});
    d.vx = rng.uniform(-0.2, 0.2);
    d.vy = rng.uniform(-0.2, 0.2);
    w.add_body(d);
  }
  GasResult out;
  w.step();  // the grid start has no contact
  out.initial_energy = w.energy().mechanical();
  for (std::int64_t s = 1; s < steps; ++s) {
    if (!w.step().ok()) throw std::runtime_error("gas scene stopped: " + w.status().message);
    const double rel = std::fabs(w.energy().mechanical() - out.initial_energy) / out.initial_energy;
    out.max_relative_fluctuation = std::max(out.max_relative_fluctuation, rel);
    out.contact_steps += w.counters().touching;
    if (w.counters().touching == 0) {
      out.max_relative_drift = std::max(out.max_relative_drift, rel);
      ++out.contact_free_steps;
    }
  }
  out.steps = steps;
  return out;
}

MomentumResult isolated_cluster(int n, std::int64_t steps, std::uint64_t seed) {
  MaterialDef grain = table2_material();
  grain.friction = 0.5;
  MaterialTable mats;
  mats.add(grain);
  Random rng(seed);
  WorldDef def;
  def.gx = def.gy = 0;
  def.xmin = def.ymin = -0.1;
  def.xmax = def.ymax = 0.1;
  World w(def, mats);
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const double pitch = 2.6e-3;
  for (int k = 0; k < n; ++k) {
    const double x = (k % side - 0.5 * (side - 1)) * pitch, y = (k / side - 0.5 * (side - 1)) * pitch;
    BodyDef d;
    const double r = rng.uniform(0.5e-3, 0.8e-3);
    d.disks.push_back({x, y, r, 0});
    if (k % 3 == 0) d.disks.push_back({x + 0.5 * r, y + 0.3 * r, 0.6 * r, 0});  // some clumps
    // Converge on the centre with a random swirl so that contacts slide and roll.
    d.vx = -x * 40 + rng.uniform(-0.05, 0.05);
    d.vy = -y * 40 + rng.uniform(-0.05, 0.05);
    d.omega = rng.uniform(-50, 50);
    w.add_body(d);
  }
  const auto momenta = [&] {
    std::array<double, 5> m{};  // px, py, L, scale p, scale L
    for (int b = 0; b < w.body_count(); ++b) {
      const double mass = w.body_mass()[b], vx = w.body_vx()[b], vy = w.body_vy()[b];
      const double lz = mass * (w.body_x()[b] * vy - w.body_y()[b] * vx) + w.body_inertia()[b] * w.body_omega()[b];
      m[0] += mass * vx;
      m[1] += mass * vy;
      m[2] += lz;
      m[3] += mass * std::hypot(vx, vy);
      m[4] += std::fabs(lz);
    }
    return m;
  };
  const auto m0 = momenta();
  MomentumResult out;
  for (std::int64_t s = 0; s < steps; ++s) {
    if (!w.step().ok()) throw std::runtime_error("cluster scene stopped: " + w.status().message);
    out.contacts_seen += w.counters().touching;
  }
  const auto m1 = momenta();
  out.linear_relative = std::hypot(m1[0] - m0[0], m1[1] - m0[1]) / m0[3];
  out.angular_relative = std::fabs(m1[2] - m0[2]) / m0[4];
  return out;
}

namespace {

// A body on a horizontal floor with gravity tilted by alpha, so "down the slope" is +x.
// Returns the mean acceleration along +x between t_begin and t_end.
InclineResult slope_run(const BodyDef& body, const MaterialTable& mats, double alpha, MassModel model, double t_begin,
                        double t_end) {
  WorldDef def;
  def.gx = kG * std::sin(alpha);
  def.gy = -kG * std::cos(alpha);
  def.mass_model = model;
  def.xmin = -0.05;
  def.xmax = 0.25;
  def.ymin = -0.01;
  def.ymax = 0.02;
  World w(def, mats);
  w.add_wall(-0.05, 0, 0.25, 0, 1);
  const int b = w.add_body(body);
  double v0 = 0, x0 = 0;
  bool begun = false;
  while (w.time() < t_end) {
    if (!w.step().ok()) throw std::runtime_error("incline scene stopped: " + w.status().message);
    if (!begun && w.time() >= t_begin) begun = true, v0 = w.body_vx()[b], x0 = w.body_x()[b];
  }
  InclineResult out;
  out.acceleration = (w.body_vx()[b] - v0) / (w.time() - t_begin);
  out.travel = w.body_x()[b] - x0;
  return out;
}

}  // namespace

InclineResult block_on_incline(double tan_alpha, double mu) {
  MaterialDef grain = table2_material();
  grain.friction = mu;
  MaterialTable mats;
  mats.add(grain);
  mats.add(boundary_copy(grain, "floor"));
  const double r = 1e-3;
  BodyDef block;
  // Three disks in a row, overlapping by half a radius, resting on the floor.
  for (double x : {-1.5 * r, 0.0, 1.5 * r}) block.disks.push_back({x, r, r, 0});
  const double alpha = std::atan(tan_alpha);
  InclineResult out = slope_run(block, mats, alpha, MassModel::disk, 0.01, 0.05);
  out.expected_acceleration = tan_alpha > mu ? kG * (std::sin(alpha) - mu * std::cos(alpha)) : 0.0;
  return out;
}

InclineResult disk_rolling(double alpha_deg, MassModel model) {
  MaterialDef grain = table2_material();
  grain.friction = 1.0;
  MaterialTable mats;
  mats.add(grain);
  mats.add(boundary_copy(grain, "floor"));
  const double r = 1e-3, alpha = alpha_deg * M_PI / 180;
  BodyDef disk;
  disk.disks.push_back({0, r, r, 0});
  InclineResult out = slope_run(disk, mats, alpha, model, 0.01, 0.05);
  // a = g sin(alpha) / (1 + I/(m r^2)): I/(m r^2) = 1/2 for a disk, 2/5 for a sphere.
  const double k = model == MassModel::disk ? 0.5 : 0.4;
  out.expected_acceleration = kG * std::sin(alpha) / (1 + k);
  return out;
}

double union_polar_by_sweep(const std::vector<Disk>& disks, double cx, double cy) {
  // Breakpoints: every disk's x-extent and every pairwise intersection abscissa; between
  // them the chords are smooth, and the substitution x = a + (b-a)(1-cos t)/2 removes the
  // square-root behaviour at the ends of each panel.
  std::vector<double> xs;
  for (const Disk& d : disks) xs.push_back(d.x - d.r), xs.push_back(d.x + d.r);
  for (std::size_t i = 0; i < disks.size(); ++i)
    for (std::size_t j = i + 1; j < disks.size(); ++j) {
      const Disk &p = disks[i], &q = disks[j];
      const double dx = q.x - p.x, dy = q.y - p.y, d = std::hypot(dx, dy);
      if (d >= p.r + q.r || d <= std::fabs(p.r - q.r)) continue;
      const double a = (p.r * p.r - q.r * q.r + d * d) / (2 * d), h = std::sqrt(std::max(0.0, p.r * p.r - a * a));
      const double mx = p.x + a * dx / d;
      xs.push_back(mx + h * dy / d);
      xs.push_back(mx - h * dy / d);
    }
  std::sort(xs.begin(), xs.end());
  const std::vector<std::pair<double, double>> g = gauss_legendre(48);
  double polar = 0;
  std::vector<std::pair<double, double>> iv;
  for (std::size_t k = 0; k + 1 < xs.size(); ++k) {
    const double a = xs[k], b = xs[k + 1];
    if (b - a <= 0) continue;
    for (const auto& [node, weight] : g) {
      const double t = 0.5 * M_PI * (node + 1);
      const double x = a + 0.5 * (b - a) * (1 - std::cos(t));
      const double jac = 0.5 * (b - a) * std::sin(t) * 0.5 * M_PI;
      iv.clear();
      for (const Disk& d : disks) {
        const double h2 = d.r * d.r - (x - d.x) * (x - d.x);
        if (h2 > 0) iv.push_back({d.y - std::sqrt(h2), d.y + std::sqrt(h2)});
      }
      std::sort(iv.begin(), iv.end());
      // Merge the chords and integrate (x-cx)^2 + (y-cy)^2 over their union in y.
      double f = 0, lo = 0, hi = 0;
      bool open = false;
      auto close = [&] {
        const double l = hi - lo, y3 = (std::pow(hi - cy, 3) - std::pow(lo - cy, 3)) / 3;
        f += (x - cx) * (x - cx) * l + y3;
      };
      for (const auto& [y0, y1] : iv) {
        if (!open) lo = y0, hi = y1, open = true;
        else if (y0 <= hi) hi = std::max(hi, y1);
        else close(), lo = y0, hi = y1;
      }
      if (open) close();
      polar += weight * jac * f;
    }
  }
  return polar;
}

ClumpResult two_disk_clump(double r1, double r2, double d, double density) {
  const std::vector<Disk> disks = {{0, 0, r1}, {d, 0, r2}};
  const MassProperties mp = union_mass_properties(disks, density, MassModel::disk);
  ClumpResult out;
  out.area = mp.mass / density;
  // Union = A1 + A2 - lens, lens = r1^2 acos(d1/r1) - d1 sqrt(r1^2 - d1^2) + (same for 2).
  const double d1 = (d * d + r1 * r1 - r2 * r2) / (2 * d), d2 = d - d1;
  const double lens = r1 * r1 * std::acos(d1 / r1) - d1 * std::sqrt(r1 * r1 - d1 * d1) + r2 * r2 * std::acos(d2 / r2) -
                      d2 * std::sqrt(r2 * r2 - d2 * d2);
  out.expected_area = M_PI * (r1 * r1 + r2 * r2) - lens;
  out.inertia = mp.inertia;
  out.expected_inertia = density * union_polar_by_sweep(disks, mp.cx, mp.cy);
  return out;
}

PileResult pile(int n, double rmin, double rmax, std::uint64_t seed, double ke_ratio, std::int64_t max_steps,
                Executor* ex) {
  const MaterialDef grain = table2_material();
  MaterialTable mats;
  mats.add(grain);
  mats.add(boundary_copy(grain, "wall"));
  Random rng(seed);
  std::vector<double> radii(static_cast<std::size_t>(n));
  double area = 0;
  for (double& r : radii) r = rng.uniform(rmin, rmax), area += M_PI * r * r;
  std::sort(radii.rbegin(), radii.rend());  // largest first packs the column densest
  const double width = std::sqrt(area / 0.83);
  double height = area / (0.5 * width);
  // Random sequential placement in the column, on a grid of cells 2 rmax wide.
  const double cell = 2 * rmax;
  const int ncx = static_cast<int>(std::ceil(width / cell)) + 1;
  std::vector<std::vector<int>> grid;
  std::vector<double> xs, ys;
  const auto fits = [&](double x, double y, double r) {
    const int cx = static_cast<int>(x / cell), cy = static_cast<int>(y / cell);
    for (int gy = std::max(0, cy - 1); gy <= cy + 1; ++gy)
      for (int gx = std::max(0, cx - 1); gx <= std::min(ncx - 1, cx + 1); ++gx) {
        const std::size_t g = static_cast<std::size_t>(gy * ncx + gx);
        if (g >= grid.size()) continue;
        for (int k : grid[g]) {
          const double dx = xs[static_cast<std::size_t>(k)] - x, dy = ys[static_cast<std::size_t>(k)] - y;
          const double rr = radii[static_cast<std::size_t>(k)] + r;
          if (dx * dx + dy * dy < rr * rr) return false;
        }
      }
    return true;
  };
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const double r = radii[k];
    double x = 0, y = 0;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 0 && attempt % 2000 == 0) height *= 1.05;
      x = rng.uniform(r, width - r);
      y = rng.uniform(r, height - r);
      if (fits(x, y, r)) break;
    }
    const std::size_t g = static_cast<std::size_t>(static_cast<int>(y / cell) * ncx + static_cast<int>(x / cell));
    if (g >= grid.size()) grid.resize(g + 1);
    grid[g].push_back(static_cast<int>(k));
    xs.push_back(x);
    ys.push_back(y);
  }
  WorldDef def;
  def.xmin = -5 * rmax;
  def.xmax = width + 5 * rmax;
  def.ymin = -5 * rmax;
  def.ymax = height + 10 * rmax;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(0, 0, width, 0, 1);
  w.add_wall(0, 0, 0, height + 5 * rmax, 1);
  w.add_wall(width, 0, width, height + 5 * rmax, 1);
  for (std::size_t k = 0; k < radii.size(); ++k) {
    BodyDef d;
    d.disks.push_back({xs[k], ys[k], radii[k], 0});
    w.add_body(d);
  }
  w.prepare();
  const double pe0 = -[&] {
    double s = 0;
    for (int b = 3; b < w.body_count(); ++b) s += w.body_mass()[b] * kG * w.body_y()[b];
    return -s;
  }();
  const double t_fall = std::sqrt(2 * height / kG);
  PileResult out;
  while (out.steps < max_steps) {
    if (!w.run(500).ok()) throw std::runtime_error("pile scene stopped: " + w.status().message);
    out.steps += 500;
    double pe = 0;
    for (int b = 3; b < w.body_count(); ++b) pe += w.body_mass()[b] * kG * w.body_y()[b];
    const double released = pe0 - pe;
    const double ke = w.energy().kinetic_translational + w.energy().kinetic_rotational;
    out.ke_ratio = released > 0 ? ke / released : 1.0;
    if (w.time() > t_fall && out.ke_ratio < ke_ratio) {
      out.settled = true;
      break;
    }
  }
  out.simulated_time = w.time();
  // Bulk window: away from the walls and below the free surface by several diameters.
  std::vector<double> tops;
  for (int e = 0; e < w.element_count(); ++e) tops.push_back(w.element_y()[e] + w.element_r()[e]);
  std::sort(tops.begin(), tops.end());
  const double surface = tops[static_cast<std::size_t>(0.98 * static_cast<double>(tops.size()))];
  const double x0 = 5 * rmax, x1 = width - 5 * rmax, y0 = 5 * rmax, y1 = surface - 8 * rmax;
  double filled = 0;
  for (int e = 0; e < w.element_count(); ++e) {
    const double x = w.element_x()[e], y = w.element_y()[e], r = w.element_r()[e];
    if (x >= x0 && x < x1 && y >= y0 && y < y1) filled += M_PI * r * r;
  }
  out.packing_fraction = filled / ((x1 - x0) * (y1 - y0));
  std::vector<int> z(static_cast<std::size_t>(w.element_count()), 0);
  for (const auto& c : w.touching_contacts()) {
    ++z[static_cast<std::size_t>(c.element)];
    if (!c.capsule) ++z[static_cast<std::size_t>(c.other)];
  }
  double zsum = 0;
  int kept = 0;
  for (int v : z)
    if (v >= 2) zsum += v, ++kept;
  out.coordination = kept ? zsum / kept : 0;
  out.rattler_fraction = 1.0 - static_cast<double>(kept) / static_cast<double>(z.size());
  return out;
}

std::vector<Check> validate_all(Executor* ex) {
  std::vector<Check> out;
  char name[96];
  for (bool wall : {false, true})
    for (double zeta : {0.0, 0.1, 0.3, 0.7}) {
      const ImpactResult r = normal_impact(zeta, wall);
      std::snprintf(name, sizeof name, "1 impact %s zeta=%.1f", wall ? "disk-wall" : "disk-disk", zeta);
      char note[96];
      std::snprintf(note, sizeof note, "no-tension law; textbook (unclipped) e = %.4f", r.textbook_restitution);
      // Tolerances: velocity Verlet with the dashpot at the half-step velocity is first
      // order in dt/t_c for damped contacts; 200 steps per contact keep it under 1 %.
      out.push_back({name, "restitution", "-", r.restitution, r.expected_restitution,
                     0.01 * r.expected_restitution + 1e-6, note});
      out.push_back({name, "contact time", "s", r.contact_time, r.expected_contact_time, 2.0 * r.dt, "+-2 steps"});
    }
  {
    const GasResult g = energy_gas(500, 100000, 7, 0.2, ex);
    char note[96];
    std::snprintf(note, sizeof note, "between collisions; in-collision swing %.1e", g.max_relative_fluctuation);
    out.push_back({"2 gas 500 disks, 1e5 steps", "energy drift", "-", g.max_relative_drift, 0.0, 1e-4, note});
    const MomentumResult m = isolated_cluster(60, 20000, 11);
    out.push_back({"2 isolated cluster", "linear momentum change", "-", m.linear_relative, 0.0, 1e-12, "relative"});
    out.push_back({"2 isolated cluster", "angular momentum change", "-", m.angular_relative, 0.0, 1e-12, "relative"});
  }
  {
    const double mu = 0.18;
    const InclineResult stick = block_on_incline(0.8 * mu, mu);
    out.push_back({"3 clump on incline, tan a = 0.8 mu", "acceleration", "m/s^2", stick.acceleration, 0.0,
                   0.001 * kG, "sticks"});
    const InclineResult slide = block_on_incline(1.5 * mu, mu);
    out.push_back({"3 clump on incline, tan a = 1.5 mu", "acceleration", "m/s^2", slide.acceleration,
                   slide.expected_acceleration, 0.01 * slide.expected_acceleration, "g (sin a - mu cos a), 1 %"});
  }
  for (MassModel model : {MassModel::disk, MassModel::sphere}) {
    const InclineResult roll = disk_rolling(20.0, model);
    out.push_back({model == MassModel::disk ? "4 disk rolling, 20 deg (disk mass)" : "4 disk rolling, 20 deg (sphere mass)",
                   "acceleration", "m/s^2", roll.acceleration, roll.expected_acceleration,
                   0.01 * roll.expected_acceleration, model == MassModel::disk ? "(2/3) g sin a, 1 %" : "(5/7) g sin a, 1 %"});
  }
  {
    const ClumpResult c = two_disk_clump(1e-3, 0.7e-3, 1.1e-3, 2770);
    out.push_back({"5 two-disk clump", "area", "m^2", c.area, c.expected_area, 1e-4 * c.expected_area, "lens formula"});
    out.push_back({"5 two-disk clump", "inertia", "kg m^2/m", c.inertia, c.expected_inertia, 1e-4 * c.expected_inertia,
                   "sweep integration"});
  }
  {
    const PileResult p = pile(2000, 0.25e-3, 1.0e-3, 3, 1e-8, 2000000, ex);
    out.push_back({"7 pile of 2000 disks", "kinetic / released energy", "-", p.ke_ratio, 0.0, 1e-8,
                   p.settled ? "settled" : "did not settle"});
    out.push_back({"7 pile of 2000 disks", "packing fraction", "-", p.packing_fraction, 0.83, 0.03,
                   "dense random disk packings 0.80-0.86"});
    out.push_back({"7 pile of 2000 disks", "coordination number", "-", p.coordination, 3.5, 0.5,
                   "rattlers excluded, expected 3-4"});
  }
  return out;
}

}  // namespace dem::scenes
