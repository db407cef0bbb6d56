// Fidelity presets: named bundles of the knobs that trade accuracy for speed (DESIGN.md
// "Speed against accuracy"). Each knob can still be set on its own.
#pragma once

#include <string>
#include <vector>

namespace runner {

struct Fidelity {
  std::string name;
  double size_scale;       // grain diameters x this (PAPER.md GSD x 1 at paper)
  double stiffness_scale;  // kn, ks of grains, walls and wheel x this (overlaps grow as 1/this)
  double speed_scale;      // wheel omega x this (inertial effects grow with it)
  double depth;            // bed depth before settling, m
  double travel;           // rim travel of the drive phase, m
  double bed_length;       // bin length, m; 0 = what the test needs (travel + an outer diameter each side)
  std::string description;
};

const std::vector<Fidelity>& fidelities();
// Throws std::invalid_argument listing the names.
const Fidelity& fidelity(const std::string& name);
std::string fidelity_help();

}  // namespace runner
