// Classical terramechanics of a rigid wheel, evaluated forward: Bekker's pressure-sinkage
// law and static sinkage, Bekker-Janosi thrust less compaction resistance, and the
// Wong-Reece stress distribution integrated over the contact arc. SI units throughout
// (Pa, m, N, rad). Forces are for the whole wheel of width b.
#pragma once

#include <string>
#include <vector>

namespace fitting {

struct Soil {
  double kc = 1.4e3;     // cohesive modulus, N/m^(n+1)
  double kphi = 820e3;   // frictional modulus, N/m^(n+2)
  double n = 1.0;        // sinkage exponent, -
  double c = 170;        // cohesion, Pa
  double phi = 0.6109;   // internal friction angle, rad (35 deg)
  double K = 0.018;      // shear deformation modulus, m
  double c1 = 0.43;      // theta_m = (c1 + c2 i) theta_1 (Wong's values for sand)
  double c2 = 0.32;
};

// Built-in soil sets: "carrier-lunar" (Carrier's recommended lunar values: kc = 1.4 kN/m^(n+1),
// kphi = 820 kN/m^(n+2), n = 1, c = 0.17 kPa, phi = 35 deg, K = 1.8 cm) and "li2010"
// (PAPER.md's c = 0.28 kPa, phi = 39.95 deg with the same moduli). Throws
// std::invalid_argument listing the names.
Soil builtin_soil(const std::string& name);
std::vector<std::string> builtin_soils();

struct Wheel {
  double radius = 0.11;     // m (for lugged wheels, the effective radius r + lug height is an option)
  double width = 0.16;      // b, m
};

// Bekker's static sinkage of a rigid wheel, z0 = [3 W / ((3 - n)(kc + b kphi) sqrt(D))]^(2/(2n+1)).
double bekker_static_sinkage(const Soil& s, const Wheel& w, double load);
// Bekker's compaction resistance R_c = b (kc/b + kphi) z^(n+1) / (n + 1).
double bekker_compaction(const Soil& s, const Wheel& w, double sinkage);
// Contact length of a wheel sunk by z: the arc r acos(1 - z/r).
double contact_length(const Wheel& w, double sinkage);
// Bekker-Janosi thrust H = (A c + W tan phi) [1 - K/(i L) (1 - exp(-i L / K))], A = b L.
double bekker_thrust(const Soil& s, const Wheel& w, double load, double sinkage, double slip);

struct WheelForces {
  double theta1 = 0;     // entry angle, rad
  double sinkage = 0;    // r (1 - cos theta1), m
  double vertical = 0;   // W, N
  double drawbar_pull = 0;  // DP, N
  double torque = 0;     // T, N m
};

// Wong-Reece stresses over [0, theta1] for a given entry angle (theta_2 = 0: no rebound).
WheelForces wong_reece_at(const Soil& s, const Wheel& w, double theta1, double slip);
// The same with theta1 solved so that the vertical force carries the load (bisection; the
// balance holds to 1e-12 relative). Throws std::domain_error when the load exceeds what
// the soil carries at theta1 = pi/2.
WheelForces wong_reece(const Soil& s, const Wheel& w, double load, double slip);

// The Wong-Reece stresses at angle theta, for tests and plots.
double wong_reece_normal_stress(const Soil& s, const Wheel& w, double theta1, double slip, double theta);
double wong_reece_shear_stress(const Soil& s, const Wheel& w, double theta1, double slip, double theta);

}  // namespace fitting
