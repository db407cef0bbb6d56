// Dense bed generation by radius expansion (see packing.hpp).
#include "dem/scenes/packing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <vector>

#include "dem/geometry.hpp"
#include "dem/random.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/scenes/settle.hpp"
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

// The box a bed stands in: walls along its floor (y0) and sides (x0, x1), the sides rising half
// its height above its top (y1).
using Box = DiskBox;

// The grains of disks (bodies by id, Morton order) in a box of walls of the grains' material.
World walled_bed(const std::vector<GivenDisk>& disks, const GivenBedSpec& spec, const Box& box, Executor* ex) {
  double rmax = 0;
  for (const GivenDisk& d : disks) rmax = std::max(rmax, d.r);
  validate(spec.material);
  const MaterialTable mats = grain_and_wall(spec.material);
  const double height = box.y1 - box.y0;
  WorldDef def;
  def.gy = -spec.gravity;
  def.dt = spec.dt;
  def.xmin = box.x0 - 5 * rmax;
  def.xmax = box.x1 + 5 * rmax;
  def.ymin = box.y0 - 5 * rmax;
  def.ymax = box.y1 + height + 10 * rmax;
  World w(def, mats);
  w.set_executor(ex);
  w.add_wall(box.x0, box.y0, box.x1, box.y0, 1);
  w.add_wall(box.x0, box.y0, box.x0, box.y1 + 0.5 * height, 1);
  w.add_wall(box.x1, box.y0, box.x1, box.y1 + 0.5 * height, 1);
  const std::vector<BodyDef> bodies = bodies_of(disks);
  // Morton order of the first disk of each body, so neighbours in space are neighbours in memory.
  const std::vector<std::size_t> order = morton_order(bodies.size(), 2 * rmax, [&](std::size_t k) {
    return std::pair{bodies[k].disks[0].x - box.x0, bodies[k].disks[0].y - box.y0};
  });
  for (std::size_t k : order) w.add_body(bodies[k]);
  return w;
}

// Sequential deposition (Visscher and Bolsterli 1972, in 2D): each disk in turn is dropped at a
// random x, falls straight down onto the pile, and rolls over what it lands on until it rests
// on the floor, against a side wall, or on two disks on either side of its centre. No two disks
// overlap and every one is supported, so the bed needs only the small compression its weight
// causes to come to rest -- where a bed grown by radius expansion stores its growth as overlaps
// of a few per cent of a radius and, released, keeps grains flying for longer than any run on it.
class Deposition {
 public:
  Deposition(double width, double rmax) : width_(width), cell_(2 * rmax), rmax_(rmax), ncx_(static_cast<int>(width / cell_) + 1) {}

  const std::vector<GivenDisk>& disks() const { return disks_; }

  // Drops a disk of radius r at x (r <= x <= width - r) and returns where it rests.
  GivenDisk drop(double x, double r) {
    double y = INFINITY;
    int from = -1;  // the disk it rolled off, which the fall must not land on again
    for (int moves = 0;; ++moves) {
      if (moves > 10000) throw std::runtime_error("dense bed: a disk found no rest after 10,000 moves");
      const auto [landing, on] = fall(x, y, r, from);
      y = landing;
      if (on < 0) break;  // on the floor
      // Roll over disk `on` (and whatever it rolls onto) towards the side its centre is on.
      const Roll roll = roll_over(on, x, y, r);
      x = roll.x, y = roll.y;
      if (roll.rests) break;
      from = roll.left_disk;  // rolled off its equator: falls from there
    }
    add({x, y, r, -1});
    return disks_.back();
  }

 private:
  struct Roll {
    double x, y;
    bool rests;
    int left_disk;
  };

  // The highest point at or below y where a disk of radius r falling at x first touches a disk
  // (its index) or the floor (-1).
  std::pair<double, int> fall(double x, double y, double r, int skip) const {
    double best = r;  // the floor
    int on = -1;
    const int c0 = std::max(0, col(x - r - rmax_)), c1 = std::min(ncx_ - 1, col(x + r + rmax_));
    for (int c = c0; c <= c1; ++c)
      for (int row = static_cast<int>(rows_) - 1; row >= 0; --row) {
        if ((row + 1) * cell_ + rmax_ + r < best) break;  // nothing in or below this cell is higher
        for (int q : cells_[static_cast<std::size_t>(row * ncx_ + c)]) {
          const GivenDisk& d = disks_[static_cast<std::size_t>(q)];
          const double reach = d.r + r, dx = x - d.x;
          if (q == skip || std::abs(dx) >= reach) continue;
          const double top = d.y + std::sqrt(reach * reach - dx * dx);
          if (top > best && top <= y) best = top, on = q;
        }
      }
    return {best, on};
  }

  // Rolls a disk of radius r at (x, y), touching disk a, downhill over a. It stops at the first
  // thing it meets: another disk on the far side of its centre from a (rests), one on the same
  // side (rolls on over that one), the floor or a side wall (rests), or a's equator (falls).
  Roll roll_over(int a, double x, double y, double r) {
    for (int moves = 0; moves < 10000; ++moves) {
      const GivenDisk& A = disks_[static_cast<std::size_t>(a)];
      const double R = A.r + r;
      double t = std::atan2(y - A.y, x - A.x);  // angle of the centre seen from a
      const bool right = x >= A.x;              // rolls towards +x (t falls to 0) or -x (t rises to pi)
      const double end = right ? 0.0 : M_PI;
      // How far (in angle) the centre can go before each obstacle; the nearest wins.
      double reach = std::abs(end - t);
      int hit = -1;  // -1 equator, -2 floor, -3 wall, >= 0 a disk
      const auto consider = [&](double angle, int what) {
        const double along = right ? t - angle : angle - t;
        if (along > 1e-9 && along < reach) reach = along, hit = what;
      };
      // The same angle on the turn the roll moves through: the turn below t going right, above
      // t going left.
      const auto on_the_way = [&](double u) {
        if (right) {
          while (u > t + 1e-9) u -= 2 * M_PI;
          while (u < t - 2 * M_PI + 1e-9) u += 2 * M_PI;
        } else {
          while (u < t - 1e-9) u += 2 * M_PI;
          while (u > t + 2 * M_PI - 1e-9) u -= 2 * M_PI;
        }
        return u;
      };
      if (A.y < r) consider(std::asin(std::clamp((r - A.y) / R, -1.0, 1.0)) * (right ? 1.0 : -1.0) + (right ? 0.0 : M_PI), -2);
      const double wall = right ? width_ - r : r;
      if (std::abs(wall - A.x) < R) {
        const double c = std::acos(std::clamp((wall - A.x) / R, -1.0, 1.0));  // in [0, pi]
        consider(c, -3);
      }
      const int c0 = std::max(0, col(A.x - R - rmax_ - r)), c1 = std::min(ncx_ - 1, col(A.x + R + rmax_ + r));
      const int r0 = std::max(0, row_of(A.y - R - rmax_ - r)), r1 = std::min(static_cast<int>(rows_) - 1, row_of(A.y + R + rmax_ + r));
      for (int row = r0; row <= r1; ++row)
        for (int c = c0; c <= c1; ++c)
          for (int q : cells_[static_cast<std::size_t>(row * ncx_ + c)]) {
            if (q == a) continue;
            const GivenDisk& B = disks_[static_cast<std::size_t>(q)];
            // Where the circle of centres around a meets the circle of touching around b.
            const double S = B.r + r, dx = B.x - A.x, dy = B.y - A.y, d = std::hypot(dx, dy);
            if (d >= R + S || d <= std::abs(R - S)) continue;
            const double base = std::atan2(dy, dx), half = std::acos(std::clamp((R * R + d * d - S * S) / (2 * R * d), -1.0, 1.0));
            for (double angle : {base + half, base - half}) consider(on_the_way(angle), q);
          }
      const double angle = right ? t - reach : t + reach;
      x = A.x + R * std::cos(angle), y = A.y + R * std::sin(angle);
      if (hit == -1) return {x, y, false, a};
      if (hit < 0) return {std::clamp(x, r, width_ - r), std::max(y, r), true, -1};
      const double bx = disks_[static_cast<std::size_t>(hit)].x;
      if ((right && bx > x) || (!right && bx < x)) return {x, y, true, -1};  // a on one side, b on the other
      a = hit;  // b on the same side: roll on over b
    }
    throw std::runtime_error("dense bed: a disk kept rolling for 10,000 moves");
  }

  int col(double x) const { return static_cast<int>(std::floor(x / cell_)); }
  int row_of(double y) const { return static_cast<int>(std::floor(y / cell_)); }
  void add(const GivenDisk& d) {
    const int row = std::max(0, row_of(d.y));
    while (static_cast<int>(rows_) <= row) cells_.resize(++rows_ * static_cast<std::size_t>(ncx_));
    cells_[static_cast<std::size_t>(row * ncx_ + std::clamp(col(d.x), 0, ncx_ - 1))].push_back(static_cast<int>(disks_.size()));
    disks_.push_back(d);
  }

  double width_, cell_, rmax_;
  int ncx_;
  std::size_t rows_ = 0;
  std::vector<std::vector<int>> cells_;
  std::vector<GivenDisk> disks_;
};

// The pile, loose where friction is low, collapses into its packing (at 0.8 of the critical
// step: nobody measures this motion, and it lasts as long in model time whatever the step),
// then comes to rest at the world's own step (a long step's dashpot lag alone leaves an
// unbalanced-force ratio of about 3 %). On 10,000 disks: 74,000 long steps, then 1,000 short;
// on 2,000: 81,000 long steps.
void settle_pile(World& bed, std::int64_t max_steps) {
  SettleCriteria collapse;
  collapse.max_steps = max_steps;
  collapse.unbalanced_ratio = std::numeric_limits<double>::max();  // the kinetic energy alone
  bed.set_dt_safety(0.8);
  settle(bed, collapse);
  SettleCriteria rest;
  rest.max_steps = max_steps;
  rest.damp_from_start = true;
  bed.set_dt_safety(WorldDef{}.dt_safety);
  settle(bed, rest);
}

// Disks deposited in the order drawn and settled. Settling takes longer the taller the pile (a
// pile of 100,000 disks four times as wide as high had not settled after 22 minutes on two
// cores; ten settled tiles of 10,000 settle again in 5 minutes), so a bed of more than
// kTileDisks is copies of one settled tile side by side, the last giving up its highest disks
// to make the count, settled once more where they meet.
constexpr int kTileDisks = 10000;
constexpr int kClumpSettleSteps = 3000;  // clump beds settle this long at most (they do not come to rest)

World deposited_bed(const DenseBedSpec& spec, const GivenBedSpec& given, Random& rng, Executor* ex) {
  const int tiles = (spec.elements + kTileDisks - 1) / kTileDisks;
  const int per = (spec.elements + tiles - 1) / tiles;
  std::vector<double> radii(static_cast<std::size_t>(per));
  double area = 0;
  for (double& r : radii) r = rng.uniform(spec.rmin, spec.rmax), area += M_PI * r * r;
  const double width = spec.aspect * std::sqrt(area / spec.packing / spec.aspect);
  Deposition pile(width, spec.rmax);
  double top = 0;
  for (double r : radii) top = std::max(top, pile.drop(rng.uniform(r, width - r), r).y + r);
  World tile = walled_bed(pile.disks(), given, {0, 0, width, top}, ex);
  settle_pile(tile, spec.settle_steps);
  if (tiles == 1) return tile;
  const std::vector<GivenDisk> one = bed_disks(tile);
  std::vector<std::size_t> highest(one.size());
  for (std::size_t k = 0; k < highest.size(); ++k) highest[k] = k;
  std::stable_sort(highest.begin(), highest.end(), [&](std::size_t a, std::size_t b) { return one[a].y > one[b].y; });
  std::vector<bool> left_out(one.size(), false);
  for (int k = 0; k < tiles * per - spec.elements; ++k) left_out[highest[static_cast<std::size_t>(k)]] = true;
  std::vector<GivenDisk> all;
  for (int t = 0; t < tiles; ++t)
    for (std::size_t k = 0; k < one.size(); ++k)
      if (t < tiles - 1 || !left_out[k]) all.push_back({one[k].x + t * width, one[k].y, one[k].r, -1});
  World bed = walled_bed(all, given, {0, 0, tiles * width, top}, ex);
  settle_pile(bed, spec.settle_steps);
  return bed;
}

// 3-disk clumps at rest (spec.at_rest): the bed scene's procedure (PAPER.md §2.1: random
// placement, radius expansion of stiff frictionless envelopes in a closed bin, the clumps, and
// settling to its criteria) on one tile of at most kTileDisks elements; a larger bed is copies
// of the tile side by side, settled again where they meet. The count is what the bin holds,
// near spec.elements.
World settled_clump_bed(const DenseBedSpec& spec, const GivenBedSpec& given, Executor* ex) {
  const int tiles = (spec.elements + kTileDisks - 1) / kTileDisks;
  const double per = static_cast<double>(spec.elements) / tiles;
  BedSpec b;
  b.shape_model = ShapeModel::clump;
  b.shapes = {{"3-disk", 0.7, {{0, 0.5, 0.45}, {120, 0.5, 0.45}}}};  // the old bench clump's shape
  const double dmin = 2 * spec.rmin, dmax = 2 * spec.rmax;
  b.gsd = Gsd::uniform(dmin, dmax);  // equivalent diameters, uniform by mass
  // A bin of twice the grains' area holds them (measured: 2,382 grains of this shape in a
  // 0.15 x 0.05 m bin); by mass uniform in d, a grain's mean area is pi/4 dmin dmax.
  const double area = 2.0 * (per / 3) * M_PI / 4 * dmin * dmax;
  b.depth = std::sqrt(area / spec.aspect);
  b.length = spec.aspect * b.depth;
  b.headroom = 0.5 * b.depth;
  b.grain = given.material;
  b.wall = given.material;
  b.wall.name = "wall";
  b.wall.boundary = true;
  b.gravity = given.gravity;
  b.seed = spec.seed;
  const Bed tile = generate_bed(b, ex);
  if (!tile.stats.settled) throw std::runtime_error("dense bed: " + not_settled_message(tile.stats, b));
  World w = World::load(tile.world);
  w.set_executor(ex);
  if (tiles == 1) return w;
  const std::vector<GivenDisk> one = bed_disks(w);
  const std::int64_t ids = one.empty() ? 0 : one.back().body + 1;
  std::vector<GivenDisk> all;
  for (int t = 0; t < tiles; ++t)
    for (const GivenDisk& d : one) all.push_back({d.x + t * b.length, d.y, d.r, d.body + t * ids});
  World bed = bed_from_disks(all, given, ex);
  settle_pile(bed, spec.settle_steps);
  return bed;
}

}  // namespace

World make_dense_bed(const DenseBedSpec& spec, Executor* ex) {
  if (spec.elements < 1) throw std::invalid_argument("dense bed: elements = " + std::to_string(spec.elements) + " must be >= 1");
  if (!(spec.rmin > 0) || !(spec.rmax >= spec.rmin))
    throw std::invalid_argument("dense bed: need 0 < rmin <= rmax");
  GivenBedSpec given;
  given.material = spec.table2 ? table2_material() : spec.material;
  given.gravity = spec.gravity;
  Random rng(spec.seed);
  if (!spec.clumps) return deposited_bed(spec, given, rng, ex);
  if (spec.at_rest) return settled_clump_bed(spec, given, ex);
  const MaterialTable mats = grain_and_wall(given.material);
  const int per = spec.clumps ? 3 : 1;
  const int grains = (spec.elements + per - 1) / per;
  std::vector<double> radii(static_cast<std::size_t>(grains));
  double area = 0;
  for (double& r : radii) r = rng.uniform(spec.rmin, spec.rmax), area += M_PI * r * r;
  // Clumps fill about 70 % of their envelope and interlock: their envelopes grow to a lower
  // fraction, or the lobes are driven deep into each other.
  const double target = spec.clumps ? std::min(spec.packing, 0.7) : spec.packing;
  const double height = std::sqrt(area / target / spec.aspect), width = spec.aspect * height;
  std::sort(radii.rbegin(), radii.rend());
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
  const std::vector<std::size_t> order = morton_order(radii.size(), 2 * spec.rmax, [&](std::size_t k) { return std::pair{xs[k], ys[k]}; });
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
  if (!w.run(std::min(spec.settle_steps, kClumpSettleSteps)).ok())
    throw std::runtime_error("dense bed: settling stopped: " + w.status().message);
  return w;
}

DiskBox bounding_box(const std::vector<GivenDisk>& disks) {
  if (disks.empty()) throw std::invalid_argument("given bed: no disks");
  DiskBox box{INFINITY, INFINITY, -INFINITY, -INFINITY};
  for (std::size_t k = 0; k < disks.size(); ++k) {
    const GivenDisk& d = disks[k];
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !(d.r > 0) || !std::isfinite(d.r))
      throw std::invalid_argument("given bed: disk " + std::to_string(k + 1) + " (x " + std::to_string(d.x) + ", y " +
                                  std::to_string(d.y) + ", radius " + std::to_string(d.r) + ") needs finite coordinates and a radius > 0");
    box.x0 = std::min(box.x0, d.x - d.r), box.x1 = std::max(box.x1, d.x + d.r);
    box.y0 = std::min(box.y0, d.y - d.r), box.y1 = std::max(box.y1, d.y + d.r);
  }
  return box;
}

std::vector<BodyDef> bodies_of(const std::vector<GivenDisk>& disks) {
  std::vector<BodyDef> bodies;
  std::map<std::int64_t, std::size_t> of_id;
  for (const GivenDisk& d : disks) {
    if (d.body >= 0) {
      const auto [it, fresh] = of_id.emplace(d.body, bodies.size());
      if (!fresh) {
        bodies[it->second].disks.push_back({d.x, d.y, d.r, 0});
        continue;
      }
    }
    bodies.emplace_back().disks.push_back({d.x, d.y, d.r, 0});
  }
  return bodies;
}

World bed_from_disks(const std::vector<GivenDisk>& disks, const GivenBedSpec& spec, Executor* ex) {
  return walled_bed(disks, spec, bounding_box(disks), ex);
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
