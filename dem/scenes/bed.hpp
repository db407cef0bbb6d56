// The terrain bed (PAPER.md §2.1): grains drawn from a grain-size distribution, packed by
// radius expansion of stiff frictionless disks in a closed bin, turned into clumps of the
// shape templates, then settled under the real contact parameters and gravity.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dem/electrostatics.hpp"
#include "dem/executor.hpp"
#include "dem/material.hpp"
#include "dem/scenes/grains.hpp"
#include "dem/scenes/packing.hpp"
#include "dem/scenes/settle.hpp"
#include "dem/world.hpp"

namespace dem::scenes {

enum class ShapeModel : std::uint8_t {
  clump,  // each grain a clump of one of the shape templates
  disk,   // each grain one disk of the same equivalent diameter (give the material rolling resistance)
};

struct BedSpec {
  double length = 0.3;    // bin length, m
  double depth = 0.05;    // height the packed grains fill before settling, m
  double headroom = 0.3;  // free domain above the bin (room for a wheel), m
  Gsd gsd = Gsd::li2010_scaled();
  std::vector<ShapeTemplate> shapes = builtin_shapes();  // each grain takes one at random
  ShapeModel shape_model = ShapeModel::clump;
  double size_scale = 1.0;  // multiplies every diameter (coarser grains, fewer elements)
  // Size grading with depth: the diameter multiplier at the surface and at the bottom of
  // the bin, linear in between (PAPER.md: fine near the surface, coarse below).
  double grading_surface = 1.0;
  double grading_bottom = 1.0;
  MaterialDef grain = default_grain();
  MaterialDef wall = default_wall();
  MassModel mass_model = MassModel::disk;
  double gravity = 9.81;  // m/s^2 while the bed forms and settles
  ChargeSpec charge;      // photoelectric charging while it settles (none by default)
  // Step 2-3: the envelope disks grow to this area fraction of the bin, stiff and
  // frictionless, with the walls ten times stiffer.
  double pack_fraction = 0.82;
  double pack_kn = 1e8;  // N/m per m (PAPER.md: 1.0e8)
  int growth_steps = 20000;
  SettleCriteria settle = unlimited_settle();  // max_steps 0 = settle_budget()
  double dt_safety = 0.2;
  std::uint64_t seed = 1;
  // A bed of given grains (another code's, or the disks of `regolith bench --export-bed`):
  // when set, generate_bed settles these in the bin instead of drawing and packing new ones.
  // Set it with given_bed_spec(), which also sizes the bin and the GSD from them.
  std::shared_ptr<const std::vector<GivenDisk>> given;

  static MaterialDef default_grain();  // PAPER.md Table 2
  static SettleCriteria unlimited_settle() {
    SettleCriteria c;
    c.max_steps = 0;
    return c;
  }
  static MaterialDef default_wall();   // the grain's values, as a boundary material
};

// Throws std::invalid_argument naming the field and the allowed range.
void validate(const BedSpec& spec);

// Canonical text of everything that shapes the bed, and its hash (16 hex digits, with the
// engine's physics version): equal keys mean equal beds, bit for bit.
std::string bed_canonical(const BedSpec& spec);
std::string bed_key(const BedSpec& spec);

struct BedStats {
  int grains = 0;
  int elements = 0;
  double surface_y = 0;         // mean height of the top of the grains over the bin, m
  double packing_fraction = 0;  // grain area below the surface over the bin area below it, -
  double coordination = 0;      // grain-grain contacts per grain (a clump pair counts once), -
  double gsd_ks = 0;            // Kolmogorov-Smirnov distance, mass-weighted, to the GSD (sizes over their grading multiplier), -
  double dt = 0;                // s
  std::int64_t pack_steps = 0;
  std::int64_t settle_steps = 0;
  double kinetic_ratio = 0;     // at the end of settling, -
  double unbalanced_ratio = 0;  // at the end of settling, -
  bool settled = false;
  double charge_ratio_max = 0;   // electrostatic over gravitational force, largest grain value, -
  double charge_ratio_mean = 0;  // ... mean over the grains, -
};

// Why a bed did not settle, with its figures and what to change ("the bed did not settle in N
// steps: kinetic ratio ... (limit ...), ...").
std::string not_settled_message(const BedStats& stats, const BedSpec& spec);

struct Bed {
  std::string key;
  BedStats stats;
  std::vector<std::uint8_t> world;  // World::save() of the settled bed
  // The walls are bodies 0 (floor), 1 (left), 2 (right); the grains follow.
  static constexpr int kFloor = 0, kLeft = 1, kRight = 2, kFirstGrain = 3;

  std::vector<std::uint8_t> save() const;
  // Throws std::runtime_error when the bytes are not a bed.
  static Bed load(std::span<const std::uint8_t> bytes);
};

// The spec of a bed of given disks (x, y, radius in m; disks sharing a body id are one rigid
// clump): the grains are moved so that their bounding box starts at (0, 0), where the floor
// and the left wall go; the right wall stands at the box's right side. length and depth become
// the box's; gsd the grains' own (equivalent diameters by mass, 5 % steps); shape_model clump
// if any grain has more than one disk. The rest (materials, mass model, gravity, headroom,
// settling, dt_safety) is base's. Throws std::invalid_argument naming a bad disk.
BedSpec given_bed_spec(std::vector<GivenDisk> disks, BedSpec base);

// progress(phase, fraction done) is called now and then ("pack", "settle").
using BedProgress = std::function<void(const char* phase, double fraction)>;
Bed generate_bed(const BedSpec& spec, Executor* ex = nullptr, const BedProgress& progress = {});

// Steps a bed may take to settle when settle.max_steps is 0: twenty times the time a grain
// needs to fall through the bin depth, sqrt(2 depth / g) (400,000 steps without gravity).
std::int64_t settle_budget(const BedSpec& spec, double gravity, double dt);

// Mean height of the top of the elements of bodies first..end over columns of width `column`.
double surface_height(const World& w, int first_body, double x0, double x1, double column);

}  // namespace dem::scenes
