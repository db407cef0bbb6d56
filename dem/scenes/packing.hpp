// Dense beds for the benchmark and for scenes that need a quick packed box.
// - Disks: sequential deposition (each disk dropped and rolled into a resting place on the
//   pile, no overlaps), then settled under gravity until at rest (PAPER.md §2.1 step 5
//   criteria): a bed whose contact network stays put while a benchmark runs on it. Beds of
//   more than 10,000 disks are copies of one settled tile side by side, settled again.
// - 3-disk clumps, at_rest: the bed scene's procedure (PAPER.md §2.1) with one 3-disk template
//   and equivalent diameters uniform by mass in [2 rmin, 2 rmax], settled to its criteria;
//   beds of more than 10,000 elements are tiles side by side, settled again. Minutes.
// - 3-disk clumps, quick (the default): random placement at reduced size, radius expansion of
//   the grain envelopes inside a closed box, then settle_steps steps under gravity with the
//   lid lifted. Not at rest (the growth leaves overlaps of a few per cent of a radius behind):
//   a contact network in seconds, for tests.
// The walls are bodies 0-2 (floor, left, right), and for quick clumps 3 (the lid).
#pragma once

#include <cstdint>
#include <vector>

#include "dem/executor.hpp"
#include "dem/material.hpp"
#include "dem/world.hpp"

namespace dem::scenes {

struct DenseBedSpec {
  int elements = 10000;       // disks in the bed (3 per grain for clumps)
  double rmin = 0.25e-3;      // m, grain (envelope) radius, uniform in [rmin, rmax]
  double rmax = 1.0e-3;       // m
  bool clumps = false;        // 3-disk clumps instead of single disks
  bool at_rest = false;       // clumps: settled by the bed scene's procedure (see above)
  double aspect = 4.0;        // bed width / height (of each tile, for disks: see make_dense_bed)
  double packing = 0.83;      // area fraction the grain envelopes grow to (disks: that sets the width)
  std::uint64_t seed = 1;
  int growth_steps = 2000;    // clumps: steps of radius expansion
  // Disks: the most steps each of the two settling phases may take (see make_dense_bed).
  // Clumps: the steps they settle for, at most 3,000. A bed given fewer steps than it needs
  // is not at rest, which determinism tests that only need a contact network may accept.
  int settle_steps = 200000;
  double gravity = 9.81;      // m/s^2
  MaterialDef material;       // defaults to PAPER.md Table 2
  bool table2 = true;         // use table2_material() instead of material
};

// The walls are bodies 0..2 (floor, left, right) and 3 (the lifted lid).
World make_dense_bed(const DenseBedSpec& spec, Executor* ex = nullptr);

// A bed given disk by disk, as another code (LAMMPS, EDEM, Chrono) wrote it or as bed_disks()
// exports one, so that both codes run the identical bed.
struct GivenDisk {
  double x = 0, y = 0, r = 0;  // m
  std::int64_t body = -1;      // disks sharing an id >= 0 form one rigid clump; -1: a body of its own
};
struct GivenBedSpec {
  MaterialDef material;  // grains and walls alike
  double gravity = 9.81; // m/s^2, downwards
  double dt = 0;         // s; 0 = the world's default fraction of the critical step
};
// Walls on the left, right and bottom of the disks' bounding box (bodies 0..2), the grains in
// Morton order of their positions after them. Throws std::invalid_argument naming the disk
// for a radius that is not positive or a coordinate that is not finite.
World bed_from_disks(const std::vector<GivenDisk>& disks, const GivenBedSpec& spec, Executor* ex = nullptr);
// The bounding box of the disks (centres +- radii). Throws std::invalid_argument naming the
// disk for a radius that is not positive or a coordinate that is not finite, or for no disks.
struct DiskBox {
  double x0, y0, x1, y1;  // m
};
DiskBox bounding_box(const std::vector<GivenDisk>& disks);
// The rigid bodies the disks form: one per body id, in the order the ids first appear, and one
// per disk without an id.
std::vector<BodyDef> bodies_of(const std::vector<GivenDisk>& disks);
// The disks of a world's grains (every body with disks), body ids numbered from 0.
std::vector<GivenDisk> bed_disks(const World& w);

}  // namespace dem::scenes
