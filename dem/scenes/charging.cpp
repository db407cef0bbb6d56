#include "dem/scenes/charging.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dem::scenes {

ChargeForces::ChargeForces(const World& w, int first_grain, const ChargeSpec& c, double density, int end_grain)
    : spec_(c), first_(first_grain) {
  const auto all = w.body_mass();
  const auto m = end_grain < 0 ? all : all.first(static_cast<std::size_t>(end_grain));
  const bool sphere = w.def().mass_model == MassModel::sphere;
  constexpr double kPi = std::numbers::pi;
  double dmax = 0;
  for (std::size_t b = static_cast<std::size_t>(first_grain); b < m.size(); ++b) {
    // Equivalent radius from the model mass: rho pi R^2 per metre, or (4/3) pi R^3 rho.
    const double r = sphere ? std::cbrt(3 * m[b] / (4 * kPi * density)) : std::sqrt(m[b] / (kPi * density));
    charge_.push_back(grain_charge(c, r));
    to_slice_.push_back(m[b] / spherical_weight(r, density, 1.0));
    dmax = std::max(dmax, 2 * r);
  }
  cutoff_ = c.cutoff > 0 ? c.cutoff : 3 * dmax;
}

void ChargeForces::apply(World& w) const {
  const std::size_t nb = static_cast<std::size_t>(w.body_count()), n = charge_.size();
  // Bodies that are not grains (walls, the wheel and its load) keep their forces.
  std::vector<double> fx(nb, 0.0), fy(nb, 0.0);
  const auto ex = w.body_force_x(), ey = w.body_force_y();
  if (!ex.empty()) std::copy(ex.begin(), ex.end(), fx.begin()), std::copy(ey.begin(), ey.end(), fy.begin());
  const double field = spec_.field * std::cos(spec_.subsolar_angle_deg * std::numbers::pi / 180.0);
  // Forces on the real grains, N: the field's Q E cos(theta) up, then the pair repulsion.
  std::vector<double> ax(n, 0.0), ay(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) ay[k] = charge_[k] * field;
  if (spec_.coulomb) {
    const auto x = w.body_x(), y = w.body_y();
    // Cell grid over the grain centres; pairs i < j within the cutoff, in index order.
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t b = k + static_cast<std::size_t>(first_);
      x0 = std::min(x0, x[b]), x1 = std::max(x1, x[b]), y0 = std::min(y0, y[b]), y1 = std::max(y1, y[b]);
    }
    const int nx = std::max(1, static_cast<int>((x1 - x0) / cutoff_) + 1), ny = std::max(1, static_cast<int>((y1 - y0) / cutoff_) + 1);
    std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
    const auto cell = [&](std::size_t k, int& cx, int& cy) {
      const std::size_t b = k + static_cast<std::size_t>(first_);
      cx = std::min(nx - 1, static_cast<int>((x[b] - x0) / cutoff_));
      cy = std::min(ny - 1, static_cast<int>((y[b] - y0) / cutoff_));
    };
    for (std::size_t k = 0; k < n; ++k) {
      int cx, cy;
      cell(k, cx, cy);
      cells[static_cast<std::size_t>(cy * nx + cx)].push_back(static_cast<std::uint32_t>(k));
    }
    for (std::size_t i = 0; i < n; ++i) {
      int cx, cy;
      cell(i, cx, cy);
      const std::size_t bi = i + static_cast<std::size_t>(first_);
      for (int gy = std::max(0, cy - 1); gy <= std::min(ny - 1, cy + 1); ++gy)
        for (int gx = std::max(0, cx - 1); gx <= std::min(nx - 1, cx + 1); ++gx)
          for (std::uint32_t j : cells[static_cast<std::size_t>(gy * nx + gx)]) {
            if (j <= i) continue;
            const std::size_t bj = j + static_cast<std::size_t>(first_);
            const double dx = x[bj] - x[bi], dy = y[bj] - y[bi], d = std::hypot(dx, dy);
            if (d >= cutoff_ || d == 0) continue;
            const double f = screened_coulomb_force(charge_[i], charge_[j], d, spec_.debye_length);
            ax[i] -= f * dx / d, ay[i] -= f * dy / d;
            ax[j] += f * dx / d, ay[j] += f * dy / d;
          }
    }
  }
  accel_.assign(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t b = k + static_cast<std::size_t>(first_);
    // Force (N) on the real grain to force on the slice: times model mass / sphere mass.
    fx[b] = ax[k] * to_slice_[k];
    fy[b] = ay[k] * to_slice_[k];
    accel_[k] = std::hypot(ax[k], ay[k]) * to_slice_[k] / w.body_mass()[b];
  }
  w.set_body_forces(fx, fy);
}

double ChargeForces::ratio_max(double gravity) const {
  if (!(gravity > 0)) return 0.0;
  double m = 0;
  for (double a : accel_) m = std::max(m, a / gravity);
  return m;
}

double ChargeForces::ratio_mean(double gravity) const {
  if (!(gravity > 0) || accel_.empty()) return 0.0;
  double s = 0;
  for (double a : accel_) s += a / gravity;
  return s / static_cast<double>(accel_.size());
}

std::pair<double, double> apply_charge(World& w, int first_grain, const ChargeSpec& c, double density, double gravity) {
  if (!c.enabled()) return {0.0, 0.0};
  const ChargeForces f(w, first_grain, c, density);
  f.apply(w);
  return {f.ratio_max(gravity), f.ratio_mean(gravity)};
}

}  // namespace dem::scenes
