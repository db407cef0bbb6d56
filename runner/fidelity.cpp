#include "runner/fidelity.hpp"

#include <cstdio>
#include <stdexcept>

namespace runner {

const std::vector<Fidelity>& fidelities() {
  static const std::vector<Fidelity> all{
      {"draft", 4.0, 0.2, 6.0, 0.06, 0.10, 0.0, "coarse grains, soft contacts, a fast wheel: 1.3-2.5 min per run on 2 cores"},
      {"standard", 2.0, 0.3, 4.0, 0.10, 0.15, 0.0, "half the draft's grain size, stiffer contacts, a slower wheel"},
      // The seed's 200,000 steps of 8.85e-6 s are 1.77 s of driving: at 5 rpm on the 0.11 m
      // rim, 0.1019 m of rim travel, run here at the stable step rather than the seed's.
      {"paper", 1.0, 1.0, 1.0, 0.20, 0.1019, 1.0,
       "PAPER.md's scene: Table 2 grains and stiffness, 5 rpm, a 1.0 x 0.2 m bed, 1.77 s of driving"},
  };
  return all;
}

const Fidelity& fidelity(const std::string& name) {
  std::string names;
  for (const Fidelity& f : fidelities()) {
    if (f.name == name) return f;
    names += (names.empty() ? "" : ", ") + f.name;
  }
  throw std::invalid_argument("unknown fidelity '" + name + "' (choose " + names + ")");
}

std::string fidelity_help() {
  std::string s = "Fidelity presets (size x, stiffness x, wheel speed x, bed depth, travel, bed length; 'fit' = what the test needs):\n";
  for (const Fidelity& f : fidelities()) {
    char line[260], length[32];
    if (f.bed_length > 0)
      std::snprintf(length, sizeof length, "%.2f m", f.bed_length);
    else
      std::snprintf(length, sizeof length, "fit   ");
    std::snprintf(line, sizeof line, "  %-8s %4.1f  %4.2f  %4.1f  %.2f m  %.4f m  %s  %s\n", f.name.c_str(), f.size_scale,
                  f.stiffness_scale, f.speed_scale, f.depth, f.travel, length, f.description.c_str());
    s += line;
  }
  return s;
}

}  // namespace runner
