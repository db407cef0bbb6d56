// Electrostatic forces on the grains of a scene (PAPER.md Eq. 11-13): the photoelectric
// charge of each grain in the surface field, and optionally the screened repulsion between
// the charges. In the slice each grain gets the acceleration its spherical counterpart of
// the same equivalent radius would have, so electrostatic over gravitational force is that
// of the real grain.
#pragma once

#include <cstdint>
#include <vector>

#include "dem/electrostatics.hpp"
#include "dem/world.hpp"

namespace dem::scenes {

// Steps between updates of the pair repulsion as grains move (it is about 1e-4 of their weight).
inline constexpr int kChargeUpdate = 10;

class ChargeForces {
 public:
  // Grains are the bodies first_grain..end_grain - 1 of w (end_grain < 0: to the last body).
  ChargeForces(const World& w, int first_grain, const ChargeSpec& c, double density, int end_grain = -1);
  // Sets the body force of every grain (others keep none); with the repulsion on, from the
  // positions now, so a scene calls it again as grains move (every few steps).
  void apply(World& w) const;
  bool moves_with_grains() const { return spec_.coulomb; }
  // Electrostatic over gravitational force of the last apply(), largest and mean over grains.
  double ratio_max(double gravity) const;
  double ratio_mean(double gravity) const;

 private:
  ChargeSpec spec_;
  int first_ = 0;
  double cutoff_ = 0;                 // m
  std::vector<double> charge_;        // C, per grain
  std::vector<double> to_slice_;      // model mass / sphere mass, per grain
  mutable std::vector<double> accel_; // |electrostatic acceleration| of the last apply, m/s^2
};

// One application of the field force alone (or with the repulsion at the positions now);
// returns (max, mean) of the force ratio. A zero charge scale leaves the world untouched.
std::pair<double, double> apply_charge(World& w, int first_grain, const ChargeSpec& c, double density, double gravity);

}  // namespace dem::scenes
