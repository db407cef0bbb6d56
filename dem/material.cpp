// Material validation, pair mixing and the pair table.
#include "dem/material.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dem {
namespace {

void require(bool ok, const MaterialDef& m, const char* field, double value, const char* allowed) {
  if (ok) return;
  std::ostringstream msg;
  msg << "material '" << m.name << "': " << field << " = " << value << " is not allowed (" << allowed << ")";
  throw std::invalid_argument(msg.str());
}

double series(double a, double b) { return (a + b) > 0 ? 2.0 * a * b / (a + b) : 0.0; }

PairParams from(const MaterialDef& m) {
  return {m.kn, m.ks, m.friction, m.damping_ratio, m.damping_ratio_t,
          m.rolling, m.rolling_friction, m.rolling_stiffness_coeff};
}

}  // namespace

void validate(const MaterialDef& m) {
  auto finite = [](double v) { return std::isfinite(v); };
  require(finite(m.density) && m.density > 0, m, "density", m.density, "> 0 kg/m^3");
  require(finite(m.kn) && m.kn > 0, m, "kn", m.kn, "> 0 N/m per m");
  require(finite(m.ks) && m.ks >= 0, m, "ks", m.ks, ">= 0 N/m per m");
  require(finite(m.friction) && m.friction >= 0, m, "friction", m.friction, ">= 0");
  require(finite(m.damping_ratio) && m.damping_ratio >= 0 && m.damping_ratio <= 1, m, "damping_ratio",
          m.damping_ratio, "0 to 1");
  require(finite(m.damping_ratio_t) && m.damping_ratio_t >= 0 && m.damping_ratio_t <= 1, m,
          "damping_ratio_t", m.damping_ratio_t, "0 to 1");
  require(finite(m.rolling_friction) && m.rolling_friction >= 0, m, "rolling_friction", m.rolling_friction, ">= 0");
  require(finite(m.rolling_stiffness_coeff) && m.rolling_stiffness_coeff > 0, m, "rolling_stiffness_coeff",
          m.rolling_stiffness_coeff, "> 0");
}

PairParams mix(const MaterialDef& a, const MaterialDef& b) {
  if (a.boundary && !b.boundary) return from(a);
  if (b.boundary && !a.boundary) return from(b);
  PairParams p;
  p.kn = series(a.kn, b.kn);
  p.ks = series(a.ks, b.ks);
  p.friction = std::min(a.friction, b.friction);
  p.zeta_n = 0.5 * (a.damping_ratio + b.damping_ratio);
  p.zeta_t = 0.5 * (a.damping_ratio_t + b.damping_ratio_t);
  // Rolling resistance acts when either side asks for it, with the larger coefficient.
  const MaterialDef& r = a.rolling_friction >= b.rolling_friction ? a : b;
  p.rolling = a.rolling != RollingModel::none ? a.rolling : b.rolling;
  p.rolling_friction = p.rolling == RollingModel::none ? 0.0 : r.rolling_friction;
  p.rolling_stiffness_coeff = r.rolling_stiffness_coeff;
  return p;
}

int MaterialTable::add(const MaterialDef& m) {
  validate(m);
  materials_.push_back(m);
  rebuild_pairs();
  return size() - 1;
}

void MaterialTable::set_pair(int a, int b, const PairParams& p) {
  if (a < 0 || b < 0 || a >= size() || b >= size()) {
    throw std::invalid_argument("set_pair: material id out of range (" + std::to_string(a) + ", " +
                                std::to_string(b) + "), table has " + std::to_string(size()));
  }
  overrides_.push_back({{a, b}, p});
  rebuild_pairs();
}

void MaterialTable::rebuild_pairs() {
  const int n = size();
  pairs_.assign(static_cast<std::size_t>(n * n), PairParams{});
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) pairs_[static_cast<std::size_t>(a * n + b)] = mix(materials_[a], materials_[b]);
  for (const auto& [ab, p] : overrides_) {
    pairs_[static_cast<std::size_t>(ab.first * n + ab.second)] = p;
    pairs_[static_cast<std::size_t>(ab.second * n + ab.first)] = p;
  }
}

}  // namespace dem
