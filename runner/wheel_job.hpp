// One wheel-test job as a user describes it (knobs, presets, gravities, charging) and its
// resolution into the engine's bed and test specs. `regolith wheel` and the study runner
// both go through resolve(), so a study job and the same command line run the same physics.
#pragma once

#include <string>

#include "dem/scenes/bed.hpp"
#include "dem/scenes/wheel.hpp"
#include "runner/scene_options.hpp"

namespace runner {

struct WheelInputs {
  BedOptions bed;                   // length is ignored: the test sizes the bed
  dem::scenes::WheelTestSpec test;  // slip, window, gap, lower speed, wheel geometry, series
  std::string fidelity = "draft";
  double gravity = 9.81;            // soil during the test, m/s^2
  double bed_gravity = -1;          // the bed forms at this; < 0 = gravity
  double load_gravity = -1;         // the wheel's load W g; < 0 = gravity
  double rpm = 5.0;
  // Knobs the preset sets unless given; 0 = from the preset.
  double stiffness_scale = 0, speed_scale = 0, travel = 0, depth = 0, size_scale = 0;
  double bed_length = -1;           // < 0 = the preset's; 0 = what the test needs
  double density_scale = 1.0;       // inertia of grains and wheel x this, gravity / this (see WheelTestSpec)
  double skin = 0;                  // Verlet skin, m; 0 = chosen at each rebuild (World::automatic_skin)
  std::string geometry = "exact";   // exact or clump
  double wheel_friction = -1;       // < 0 = the grain friction
  double charge_scale = 0, field = 9.9, subsolar_angle = 0, debye_length = 1.0, coulomb_cutoff = 0;
  // Electrostatics left out when their largest force on a grain, estimated up front for the
  // smallest grain (Eq. 11 over Eq. 12, plus the repulsion of a touching twin with coulomb),
  // is below this fraction of its weight; 0 = never left out.
  double charge_skip_ratio = 0;
  bool coulomb = false;
  bool braking = false;             // allows slip in [-1, 0): the wheel pushed faster than it turns
};

struct WheelSetup {
  dem::scenes::BedSpec bed;
  dem::scenes::WheelTestSpec test;
  double charge_ratio_estimate = 0;   // largest electrostatic / gravitational force, estimated up front
  bool electrostatics_skipped = false;  // below charge_skip_ratio: the job runs without charges
};

// Fills the knobs left to the preset (stiffness, speed, travel, depth, size) and the
// gravities left to the soil's, so that every field holds the value that will run.
// Throws std::invalid_argument for an unknown fidelity.
void apply_fidelity(WheelInputs& in);

// Throws std::invalid_argument naming the key and what it allows, for values and for
// combinations that cannot run (a bed shallower than the lugs, a slip outside 0-1 without
// braking, a step above the critical one).
WheelSetup resolve(WheelInputs in);

// Where `regolith wheel` keeps settled beds by key: $REGOLITH_CACHE/beds, else
// $XDG_CACHE_HOME/regolith/beds, else ~/.cache/regolith/beds.
std::string default_bed_cache();

// The settled bed of spec from the cache folder (default_bed_cache() when empty), or
// generated and stored there; a cache that cannot be read or written is said on stderr
// under `who` and costs a bed, not the run. Throws std::runtime_error when the bed does not settle.
dem::scenes::Bed cached_bed(const dem::scenes::BedSpec& spec, const std::string& cache, bool use_cache, dem::Executor* ex,
                            const dem::scenes::BedProgress& progress, const char* who, bool& from_cache);

}  // namespace runner
