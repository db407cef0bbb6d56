// Contact materials and the pair table: what two touching elements use for stiffness,
// friction, damping and rolling resistance.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dem {

enum class RollingModel : std::uint8_t {
  none,
  // Constant torque M = -mu_r R_r Fn sign(omega_rel) (Ai et al. 2011 "model A"): simple,
  // but it chatters around omega_rel = 0.
  constant,
  // Elastic-plastic spring (Ai et al. 2011 EPSD without the viscous part): an incremental
  // rolling spring k_r = c_r kn mu_r^2 R_r^2 capped at the full mobilisation torque mu_r R_r Fn.
  elastic_plastic,
};

// Per-material values. Stiffnesses are 2D: N/m per metre of model thickness (PAPER.md Table 2
// writes them in kPa, which is the same number times 1e3).
struct MaterialDef {
  std::string name = "grain";
  double density = 2770.0;          // kg/m^3
  double kn = 5.0e7;                // N/m per m
  double ks = 5.0e7;                // N/m per m
  double friction = 0.18;           // Coulomb coefficient, -
  double damping_ratio = 0.7;       // normal, fraction of critical damping, -
  double damping_ratio_t = 0.7;     // tangential, fraction of critical damping, -
  RollingModel rolling = RollingModel::none;
  double rolling_friction = 0.0;    // mu_r, -
  double rolling_stiffness_coeff = 2.25;  // c_r in k_r = c_r kn mu_r^2 R_r^2 (Ai et al. 2011), -
  // A boundary material (walls, platens, the wheel) is used as it is against any other
  // material instead of being mixed with it.
  bool boundary = false;
};

// What one contact uses; derived from two materials or set explicitly per pair.
struct PairParams {
  double kn = 0;          // N/m per m
  double ks = 0;          // N/m per m
  double friction = 0;    // -
  double zeta_n = 0;      // -
  double zeta_t = 0;      // -
  RollingModel rolling = RollingModel::none;
  double rolling_friction = 0;         // -
  double rolling_stiffness_coeff = 0;  // -
};

// Mixing for two non-boundary materials: springs in series seen from each side
// (k = 2 k_a k_b / (k_a + k_b), equal to k for equal materials), the smaller friction,
// the mean damping ratio. A boundary material wins outright.
PairParams mix(const MaterialDef& a, const MaterialDef& b);

class MaterialTable {
 public:
  int add(const MaterialDef& m);  // returns the material id
  int size() const { return static_cast<int>(materials_.size()); }
  const MaterialDef& material(int id) const { return materials_.at(static_cast<std::size_t>(id)); }
  // Overrides the mixed values for one pair (both orders).
  void set_pair(int a, int b, const PairParams& p);
  const PairParams& pair(int a, int b) const {
    return pairs_[static_cast<std::size_t>(a) * static_cast<std::size_t>(size()) + static_cast<std::size_t>(b)];
  }
  int pair_index(int a, int b) const { return a * size() + b; }
  const std::vector<PairParams>& pairs() const { return pairs_; }
  const std::vector<MaterialDef>& materials() const { return materials_; }
  const std::vector<std::pair<std::pair<int, int>, PairParams>>& overrides() const { return overrides_; }

 private:
  void rebuild_pairs();
  std::vector<MaterialDef> materials_;
  std::vector<PairParams> pairs_;
  std::vector<std::pair<std::pair<int, int>, PairParams>> overrides_;
};

// Throws std::invalid_argument naming the field and value when a material is unphysical.
void validate(const MaterialDef& m);

}  // namespace dem
