// Dense bed generation by radius expansion (see packing.hpp).
#include "dem/scenes/packing.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <vector>

#include "dem/geometry.hpp"
#include "dem/random.hpp"
#include "dem/scenes/validation.hpp"

namespace dem::scenes {

namespace {
// Material 0 the grains, 1 the walls: the grains' law, used as it is against any grain.
MaterialTable grain_and_wall(const MaterialDef& grain) {
  MaterialDef wall = grain;
  wall.name = "wall";
  wall.boundary = true;
  MaterialTable mats;
  mats.add(grain);
  mats.add(wall);
  return mats;
}
}  // namespace

World make_dense_bed(const DenseBedSpec& spec, Executor* ex) {
  if (spec.elements < 1) throw std::invalid_argument("dense bed: elements = " + std::to_string(spec.elements) + " must be >= 1");
  if (!(spec.rmin > 0) || !(spec.rmax >= spec.rmin))
    throw std::invalid_argument("dense bed: need 0 < rmin <= rmax");
  const MaterialTable mats = grain_and_wall(spec.table2 ? table2_material() : spec.material);
  Random rng(spec.seed);
  const int per = spec.clumps ? 3 : 1;
  const int grains = (spec.elements + per - 1) / per;
  std::vector<double> radii(static_cast<std::size_t>(grains));
  double area = 0;
  for (double& r : radii) r = rng.uniform(spec.rmin, spec.rmax), area += M_PI * r * r;
  std::sort(radii.rbegin(), radii.rend());
  // Clumps fill about 70 % of their envelope and interlock: their envelopes grow to a lower
  // fraction, or the lobes are driven deep into each other.
  const double target = spec.clumps ? std::min(spec.packing, 0.7) : spec.packing;
  const double height = std::sqrt(area / target / spec.aspect), width = spec.aspect * height;
  // Random sequential placement at a reduced size that leaves room (area fraction 0.45).
  const double f0 = std::sqrt(0.45 / target);
  const double cell = 2 * spec.rmax * f0;
  const int ncx = static_cast<int>(width / cell) + 1, ncy = static_cast<int>(height / cell) + 1;
  std::vector<std::vector<int>> grid(static_cast<std::size_t>(ncx * ncy));
  std::vector<double> xs, ys;
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const double r = radii[k] * f0;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 100000) throw std::runtime_error("dense bed: could not place grain " + std::to_string(k));
      const double x = rng.uniform(r, width - r), y = rng.uniform(r, height - r);
      const int cx = std::min(ncx - 1, static_cast<int>(x / cell)), cy = std::min(ncy - 1, static_cast<int>(y / cell));
      bool free = true;
      for (int gy = std::max(0, cy - 1); free && gy <= std::min(ncy - 1, cy + 1); ++gy)
        for (int gx = std::max(0, cx - 1); free && gx <= std::min(ncx - 1, cx + 1); ++gx)
          for (int q : grid[static_cast<std::size_t>(gy * ncx + gx)]) {
            const double dx = xs[static_cast<std::size_t>(q)] - x, dy = ys[static_cast<std::size_t>(q)] - y;
            const double rr = r + radii[static_cast<std::size_t>(q)] * f0;
            if (dx * dx + dy * dy < rr * rr) { free = false; break; }
          }
      if (!free) continue;
      grid[static_cast<std::size_t>(cy * ncx + cx)].push_back(static_cast<int>(k));
      xs.push_back(x);
      ys.push_back(y);
      break;
    }
  }
  WorldDef def;
  def.gy = -spec.gravity;
  def.xmin = -5 * spec.rmax;
  def.xmax = width + 5 * spec.rmax;
  def.ymin = -5 * spec.rmax;
  def.ymax = 2 * height + 10 * spec.rmax;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(0, 0, width, 0, 1);
  w.add_wall(0, 0, 0, 1.5 * height, 1);
  w.add_wall(width, 0, width, 1.5 * height, 1);
  const int lid = w.add_wall(0, height, width, height, 1);
  // Bodies in Morton (Z-curve) order of their cells, so that neighbours in space are
  // neighbours in memory and each thread's share of the bed is one compact region.
  std::vector<std::size_t> order(radii.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  const auto morton = [&](std::size_t k) {
    return morton_key(static_cast<std::uint32_t>(xs[k] / (2 * spec.rmax)), static_cast<std::uint32_t>(ys[k] / (2 * spec.rmax)));
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return morton(a) < morton(b); });
  int placed = 0;
  for (std::size_t k : order) {
    BodyDef d;
    const double r = radii[k] * f0;
    if (spec.clumps) {
      // A centre disk and two lobes 120 degrees apart inside the envelope (PAPER.md §2.1
      // step 4 applied before the growth, so the clumps pack as clumps).
      const double a = rng.uniform(0, 2 * M_PI);
      d.disks.push_back({xs[k], ys[k], 0.7 * r, 0});
      for (double t : {a, a + 2 * M_PI / 3})
        d.disks.push_back({xs[k] + 0.5 * r * std::cos(t), ys[k] + 0.5 * r * std::sin(t), 0.45 * r, 0});
      while (placed + static_cast<int>(d.disks.size()) > spec.elements) d.disks.pop_back();
    } else {
      d.disks.push_back({xs[k], ys[k], r, 0});
    }
    placed += static_cast<int>(d.disks.size());
    w.add_body(d);
  }
  const double step_factor = std::pow(1.0 / f0, 1.0 / spec.growth_steps);
  w.set_energy_guard(false);  // growth is not work: it would read as energy from nowhere
  // Disks grow to the target fraction. Clumps keep growing (past the target if need be,
  // the box pushing back) until they jam: three contacts per grain, the isostatic count.
  const double grains_n = static_cast<double>(radii.size());
  const int steps = spec.clumps ? 3 * spec.growth_steps : spec.growth_steps;
  for (int s = 0; s < steps; ++s) {
    const bool jammed = spec.clumps && 2.0 * static_cast<double>(w.counters().touching) / grains_n >= 3.0;
    if (!jammed) w.scale_bodies(step_factor);
    if (!w.step().ok()) throw std::runtime_error("dense bed: growth stopped: " + w.status().message);
  }
  // Lift the lid clear of the grains, then let the bed settle under gravity alone.
  w.set_velocity(lid, 0, 0.5, 0);
  for (int s = 0; s < 200 && w.status().ok(); ++s) w.step();
  w.set_velocity(lid, 0, 0, 0);
  w.set_energy_guard(true);
  if (!w.run(spec.settle_steps).ok()) throw std::runtime_error("dense bed: settling stopped: " + w.status().message);
  return w;
}

World bed_from_disks(const std::vector<GivenDisk>& disks, const GivenBedSpec& spec, Executor* ex) {
  if (disks.empty()) throw std::invalid_argument("given bed: no disks");
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY, rmax = 0;
  for (std::size_t k = 0; k < disks.size(); ++k) {
    const GivenDisk& d = disks[k];
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !(d.r > 0) || !std::isfinite(d.r))
      throw std::invalid_argument("given bed: disk " + std::to_string(k + 1) + " (x " + std::to_string(d.x) + ", y " +
                                  std::to_string(d.y) + ", radius " + std::to_string(d.r) + ") needs finite coordinates and a radius > 0");
    x0 = std::min(x0, d.x - d.r), x1 = std::max(x1, d.x + d.r);
    y0 = std::min(y0, d.y - d.r), y1 = std::max(y1, d.y + d.r);
    rmax = std::max(rmax, d.r);
  }
  validate(spec.material);
  const MaterialTable mats = grain_and_wall(spec.material);
  const double height = y1 - y0;
  WorldDef def;
  def.gy = -spec.gravity;
  def.dt = spec.dt;
  def.xmin = x0 - 5 * rmax;
  def.xmax = x1 + 5 * rmax;
  def.ymin = y0 - 5 * rmax;
  def.ymax = y1 + height + 10 * rmax;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(x0, y0, x1, y0, 1);
  w.add_wall(x0, y0, x0, y1 + 0.5 * height, 1);
  w.add_wall(x1, y0, x1, y1 + 0.5 * height, 1);
  // Bodies: one per id (in the order ids first appear) or per disk without one.
  std::vector<BodyDef> bodies;
  std::map<std::int64_t, std::size_t> of_id;
  for (const GivenDisk& d : disks) {
    std::size_t b = bodies.size();
    if (d.body >= 0) {
      const auto [it, fresh] = of_id.emplace(d.body, bodies.size());
      b = it->second;
      if (!fresh) {
        bodies[b].disks.push_back({d.x, d.y, d.r, 0});
        continue;
      }
    }
    bodies.emplace_back().disks.push_back({d.x, d.y, d.r, 0});
  }
  // Morton order of the first disk of each body, so neighbours in space are neighbours in memory.
  const double cell = 2 * rmax;
  const auto morton = [&](const BodyDef& b) {
    return morton_key(static_cast<std::uint32_t>((b.disks[0].x - x0) / cell), static_cast<std::uint32_t>((b.disks[0].y - y0) / cell));
  };
  std::vector<std::size_t> order(bodies.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return morton(bodies[a]) < morton(bodies[b]); });
  for (std::size_t k : order) w.add_body(bodies[k]);
  return w;
}

std::vector<GivenDisk> bed_disks(const World& w) {
  std::vector<GivenDisk> out;
  const auto x = w.element_x(), y = w.element_y(), r = w.element_r();
  const auto body = w.element_body();
  std::map<std::uint32_t, std::int64_t> ids;
  for (std::size_t e = 0; e < x.size(); ++e) {
    const auto [it, fresh] = ids.emplace(body[e], static_cast<std::int64_t>(ids.size()));
    out.push_back({x[e], y[e], r[e], it->second});
  }
  return out;
}

}  // namespace dem::scenes
