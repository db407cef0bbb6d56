// The biaxial test (PAPER.md §2.3, Table 1): a sample of the bed's clumps between flexible
// membranes of bonded disks pushed inward by the confining pressure (Eq. 7) and two rigid
// frictionless platens; the top platen is held and is the load cell, the bottom one is
// driven up. Measured: axial strain against deviator stress and volumetric strain, the peak,
// E50 and the dilatancy angle. Gravity is off during the test: its stress over the sample's
// height (rho g H0 = 2.2 kPa for Table 1) would be a tenth of the confining pressure.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dem/executor.hpp"
#include "dem/material.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/world.hpp"

namespace dem::scenes {

struct MembraneDef {  // PAPER.md Table 1
  double radius = 1e-3;          // Rb, m
  double density = 100.0;        // kg/m^3
  double kn = 1e6, ks = 1e6;     // N/m per m (1000 kPa)
  double friction = 0.2;         // against the grains (mixed: the smaller of the two)
  double damping_ratio = 0.7;    // of its contacts, as the grains'
  double bond_stiffness = 1e10;  // N/m per m, between neighbours; no breakage
  double bond_damping = 0.7;     // damping ratio of the bonds' dashpots
};

struct BiaxialSpec {
  // The sample is made as a bed of this width, filled to 1.5 times this height: grains packed
  // by radius expansion in a mould and settled under the bed spec's gravity (see
  // generate_bed), then struck off at the height (the grains whose centre lies above go).
  double width = 0.0391;   // W0, m
  double height = 0.080;   // H0, m
  double sigma3 = 26e3;    // confining pressure, Pa
  MembraneDef membrane;
  // Disks per membrane over the sample's height (Eq. 6: n = H0 / Rb, neighbours overlapping
  // by half; below 2 Rb spacing every other disk overlaps too); 0 = that. The chain runs on past each platen by a fifth of the height, which
  // it passes without touching, so the load cell reads the sample alone and the membrane
  // still covers the sample's side when the sample shortens.
  int membrane_disks = 0;
  double platen_kn = 1e9;  // N/m per m (1.0e6 kPa); frictionless
  // Shearing: the bottom platen's speed follows from a target inertial number
  // I = eps_dot d50 sqrt(rho / sigma3) unless the strain rate is given.
  double inertial_number = 1e-3;
  double strain_rate = 0;  // 1/s; 0 = from inertial_number
  double max_strain = 0.12;  // the platen reaches its speed over the first 0.002 of axial strain
  // Isotropic consolidation before shearing: the top platen is a dead load sigma3 W until both platens read
  // it within this fraction, and each other within half of it, at three checks in a row (200
  // steps apart), or within five times it once as many steps as the shearing's have run.
  double consolidation_tolerance = 0.02;
  double max_consolidation_strain = 0.2;  // gives up when the sample shortened this much
  int series_points = 200;
};

// Throws std::invalid_argument naming the field and the allowed range.
void validate(const BiaxialSpec& s);

struct BiaxialSample {
  double axial_strain;       // shortening over the consolidated height, compression positive, -
  double deviator;           // sigma1 - sigma3, Pa (sigma1 = load cell force / current width)
  double volumetric_strain;  // area change over the consolidated area, compression positive, -
  double bottom_stress;      // the bottom platen's contact force / current width, Pa
  double width, height;      // current, m
};

struct BiaxialResult {
  double sigma3 = 0;                 // Pa
  double peak_deviator = 0;          // Pa, of the curve's running mean over 1 % of axial strain
  double strain_at_peak = 0;         // -
  double e50 = 0;                    // secant modulus to half the peak, Pa (NaN: the curve starts above it)
  double friction_angle = 0;         // mobilised at the peak with c = 0: asin(q / (q + 2 sigma3)), degrees
  // asin(-d eps_v / (2 d eps_a - d eps_v)) (plane strain), d eps_v / d eps_a the least-squares
  // slope from half to one and a half times the strain at the peak; positive when dilating.
  double dilatancy_angle = 0;        // degrees (NaN: fewer than three samples around the peak)
  double strain_rate = 0;            // 1/s
  double platen_speed = 0;           // m/s
  double inertial_number = 0;        // eps_dot d50 sqrt(rho / sigma3), -
  double d50 = 0;                    // m, median equivalent diameter of the sample by mass
  double height = 0, width = 0;      // consolidated, m
  double void_ratio = 0;             // consolidated: pore area over grain area, -
  // |load cell - bottom platen| over the load cell, their means over the last tenth of the
  // shearing: the two ends agree once the sample is quasi-static.
  double platen_mismatch = 0;        // -
  // The same at the end of the consolidation, their sums over its last checks, the sample at
  // rest under sigma3 (while shearing, the membranes, held at mid-height, carry a share by
  // friction that comes and goes: 5-25 % in a sample 60 grains large at I = 1e-3).
  double consolidation_mismatch = 0;  // -
  double consolidation_error = 0;     // the larger platen's |stress / sigma3 - 1| when shearing began, -
  double overlap_max = 0;            // largest contact overlap over the smaller radius seen while shearing, -
  int grains = 0, elements = 0, membrane_disks = 0, substeps = 0;
  double dt = 0;                     // s
  std::int64_t consolidation_steps = 0, shear_steps = 0;
  std::vector<BiaxialSample> series;
};

// One membrane: a chain of bonded disks, bottom to top.
struct Membrane {
  std::vector<int> bodies;
  double side = 1;     // +1: pushed toward +x (the left membrane), -1 toward -x
  double spacing = 0;  // rest distance between neighbours, m
};

// Adds a vertical chain of `count` disks of the membrane material at x, the first centred at
// y_first, `spacing` apart, each bonded to the next (no contact between them).
Membrane add_membrane(World& w, double x, double y_first, int count, double spacing, double side, const MembraneDef& m,
                      int material);

// Eq. 7 on the chain's current shape: each disk is pushed along x (toward side) by sigma3 times
// the height it stands for -- half-way to each neighbour, within [y0, y1] (the platens) -- so
// the membrane's total is sigma3 (y1 - y0) however the chain deforms. Writes fx of its bodies.
void confining_forces(const World& w, const Membrane& m, double sigma3, double y0, double y1, std::vector<double>& fx);

// The series as CSV: axial strain, deviator (Pa), volumetric strain, bottom platen stress (Pa),
// width and height (m), after a header line when asked.
std::string series_csv(const BiaxialResult& r, bool header);

// What the curve says: peak, strain at the peak, E50, the mobilised friction angle and the
// dilatancy angle of a series (the result's other fields are left alone).
void analyse_curve(BiaxialResult& r);

// Builds the test on a generated sample (a Bed of the spec's width and height: bed_spec's
// length and depth), consolidates it and shears it. progress(phase, fraction) now and then
// ("consolidate", "shear"). Throws std::runtime_error naming the phase and the engine's reason.
BiaxialResult run_biaxial_test(const BiaxialSpec& spec, const Bed& sample, const BedSpec& bed_spec, Executor* ex = nullptr,
                               const std::function<void(const char*, double)>& progress = {});

// Canonical text of everything that shapes a test (the sample's bed spec included) and its
// hash (16 hex digits): equal keys mean equal tests, bit for bit.
std::string biaxial_canonical(const BiaxialSpec& spec, const BedSpec& bed_spec);
std::string biaxial_key(const BiaxialSpec& spec, const BedSpec& bed_spec);

// The bed spec of a biaxial sample: bed_spec with the mould's width, filled to 1.5 x its height.
BedSpec biaxial_sample_spec(const BiaxialSpec& spec, BedSpec bed_spec);

}  // namespace dem::scenes
