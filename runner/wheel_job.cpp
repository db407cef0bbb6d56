#include "runner/wheel_job.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "dem/electrostatics.hpp"
#include "dem/text.hpp"
#include "runner/fidelity.hpp"
#include "runner/files.hpp"

namespace runner {

void apply_fidelity(WheelInputs& in) {
  const Fidelity& f = fidelity(in.fidelity);
  if (!(in.stiffness_scale > 0)) in.stiffness_scale = f.stiffness_scale;
  if (!(in.speed_scale > 0)) in.speed_scale = f.speed_scale;
  if (!(in.travel > 0)) in.travel = f.travel;
  if (!(in.depth > 0)) in.depth = f.depth;
  if (!(in.size_scale > 0)) in.size_scale = f.size_scale;
  if (in.bed_length < 0) in.bed_length = f.bed_length;
  if (in.bed_gravity < 0) in.bed_gravity = in.gravity;
  if (in.load_gravity < 0) in.load_gravity = in.gravity;
  if (in.wheel_friction < 0) in.wheel_friction = in.bed.friction;
}

WheelSetup resolve(WheelInputs in) {
  using dem::num;
  const bool load_defaulted = in.load_gravity < 0;
  apply_fidelity(in);
  // A bed settles under its weight, and is settled again at the test's gravity before the
  // wheel comes: neither can happen without gravity, so zero is refused here with the reason
  // rather than left to run out of settling steps.
  if (!(in.gravity > 0))
    throw std::invalid_argument("gravity = " + num(in.gravity) +
                                " m/s^2 must be > 0: the soil is settled at the test's gravity before the wheel comes, which takes "
                                "weight (0.1 m/s^2 runs)");
  if (!(in.bed_gravity > 0))
    throw std::invalid_argument("bed_gravity = " + num(in.bed_gravity) + " m/s^2 must be > 0: a bed settles under its own weight");
  if (!(in.load_gravity > 0))
    throw std::invalid_argument("load_gravity = " + num(in.load_gravity) + " m/s^2 must be > 0" +
                                (load_defaulted ? " (it follows gravity unless given)" : ""));
  if (!(in.rpm > 0)) throw std::invalid_argument("rpm = " + num(in.rpm) + " must be > 0");
  if (in.geometry != "exact" && in.geometry != "clump")
    throw std::invalid_argument("geometry = '" + in.geometry + "' must be exact or clump");
  WheelSetup s;
  dem::scenes::WheelTestSpec& t = s.test;
  t = in.test;
  t.speed_scale = in.speed_scale;
  t.travel = in.travel;
  t.density_scale = in.density_scale;
  t.skin = in.skin;
  t.omega = in.rpm * 2 * M_PI / 60;
  t.gravity = in.gravity;
  t.load_gravity = in.load_gravity;
  t.wheel.geometry = in.geometry == "clump" ? dem::scenes::WheelGeometry::clump : dem::scenes::WheelGeometry::exact;
  if (t.slip < 0 && !in.braking)
    throw std::invalid_argument("slip = " + num(t.slip) + " is braking (the wheel pushed faster than it turns): "
                                "allowed 0 <= slip <= 1, or set braking = true for -1 <= slip < 0");
  BedOptions b = in.bed;
  b.depth = in.depth;
  b.size_scale = in.size_scale;
  b.kn *= in.stiffness_scale;
  b.ks *= in.stiffness_scale;
  const double needed = dem::scenes::required_bed_length(t);
  if (in.bed_length > 0 && in.bed_length < needed * (1 - 1e-9))
    throw std::invalid_argument("bed_length = " + num(in.bed_length) + " m is shorter than the test needs: " + num(needed) +
                                " m (the wheel's outer diameter before and after " + num(t.travel) +
                                " m of travel); allowed: 0 (that length) or at least it");
  b.length = in.bed_length > 0 ? in.bed_length : needed;
  s.bed = bed_spec(b, in.bed_gravity);
  if (s.bed.given && s.bed.length < needed * (1 - 1e-9))
    throw std::invalid_argument("bed_csv / --bed-csv " + in.bed.bed_csv + ": the bed is " + num(s.bed.length) + " m long; this test needs " +
                                num(needed) + " m (the wheel's outer diameter on each side of the travel): shorten travel, or give a longer bed");
  s.bed.headroom = 2 * t.wheel.outer_radius() + t.gap + 0.02;
  s.bed.charge.scale = in.charge_scale;
  s.bed.charge.field = in.field;
  s.bed.charge.subsolar_angle_deg = in.subsolar_angle;
  s.bed.charge.coulomb = in.coulomb;
  s.bed.charge.debye_length = in.debye_length;
  s.bed.charge.cutoff = in.coulomb_cutoff;
  dem::validate(s.bed.charge);
  if (s.bed.charge.enabled()) {
    // The smallest grain feels the largest ratio (the force grows as R, the weight as R^3),
    // at the smaller of the two gravities it meets; with coulomb, add a touching twin's push.
    const double r = 0.5 * s.bed.gsd.dmin() * s.bed.size_scale * std::min(s.bed.grading_surface, s.bed.grading_bottom);
    const double q = dem::grain_charge(s.bed.charge, r);
    const double repulsion = s.bed.charge.coulomb ? dem::screened_coulomb_force(q, q, 2 * r, s.bed.charge.debye_length) : 0.0;
    const double weight = dem::spherical_weight(r, s.bed.grain.density, std::min(in.gravity, in.bed_gravity));
    s.charge_ratio_estimate = (std::fabs(dem::electrostatic_force(s.bed.charge, r)) + repulsion) / weight;
    if (!(in.charge_skip_ratio >= 0)) throw std::invalid_argument("charge_skip_ratio = " + num(in.charge_skip_ratio) + " must be >= 0");
    s.electrostatics_skipped = s.charge_ratio_estimate < in.charge_skip_ratio;
    // That repulsion (Q grows as R, so at contact it does not depend on R; per metre of slice it
    // grows as 1/R) is carried by the contacts at an overlap of F / kn. Far past the rigid-grain
    // limit the repulsion, not the contacts, sets the dynamics, and the step chosen from the
    // contacts does not resolve it.
    const double f = repulsion * (s.bed.mass_model == dem::MassModel::sphere ? 1.0 : 3 / (4 * r));
    const double overlap = f / (s.bed.grain.kn * r);
    constexpr double kCoulombOverlapLimit = 0.05;
    if (!s.electrostatics_skipped && overlap > kCoulombOverlapLimit)
      throw std::invalid_argument(
          "charge_scale = " + num(in.charge_scale) + " with coulomb = true: two of the smallest grains (" + num(2e3 * r) +
          " mm) touching repel with " + num(f) + " N per metre of slice, which their contacts (kn = " + num(s.bed.grain.kn) +
          " N/m per m) hold only at " + num(overlap) + " of a radius of overlap (allowed " + num(kCoulombOverlapLimit) +
          "): the repulsion, not the contacts, would set the dynamics and the step would not resolve it; use charge_scale <= " +
          num(in.charge_scale * std::sqrt(kCoulombOverlapLimit / overlap)) + " or stiffer contacts");
  }
  if (s.electrostatics_skipped) s.bed.charge = dem::ChargeSpec{};  // the uncharged bed: shared with uncharged jobs
  if (t.wheel.lugs > 0 && s.bed.depth <= t.wheel.lug_height)
    throw std::invalid_argument("depth = " + num(s.bed.depth) + " m is not deeper than lug_height = " + num(t.wheel.lug_height) +
                                " m: the lugs would reach the floor of the bin");
  t.wheel.material = s.bed.grain;
  t.wheel.material.name = "wheel";
  t.wheel.material.boundary = true;
  t.wheel.material.rolling = dem::RollingModel::none;
  t.wheel.material.rolling_friction = 0;
  t.wheel.material.friction = in.wheel_friction;
  dem::scenes::validate(t);
  return s;
}

std::string default_bed_cache() {
  if (const char* c = std::getenv("REGOLITH_CACHE")) return std::string(c) + "/beds";
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return std::string(x) + "/regolith/beds";
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/regolith/beds";
  return ".regolith-cache/beds";
}

dem::scenes::Bed cached_bed(const dem::scenes::BedSpec& spec, const std::string& cache_dir, bool use_cache, dem::Executor* ex,
                            const dem::scenes::BedProgress& progress, const char* who, bool& from_cache) {
  namespace fs = std::filesystem;
  const std::string key = dem::scenes::bed_key(spec);
  const fs::path cache = cache_dir.empty() ? fs::path(default_bed_cache()) : fs::path(cache_dir);
  const fs::path cached = cache / (key + ".bed");
  dem::scenes::Bed bed;
  from_cache = false;
  if (use_cache && fs::exists(cached)) {
    try {
      bed = dem::scenes::Bed::load(read_file(cached));
      from_cache = bed.key == key;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "regolith %s: ignoring the unreadable cached bed %s (%s)\n", who, cached.string().c_str(), e.what());
    }
  }
  if (from_cache) return bed;
  bed = dem::scenes::generate_bed(spec, ex, progress);
  if (!bed.stats.settled) throw std::runtime_error(dem::scenes::not_settled_message(bed.stats, spec));
  if (use_cache) {
    // A cache that cannot be written costs the next run a bed, not this one its result.
    try {
      fs::create_directories(cache);
      write_file_atomic(cached, bed.save());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "regolith %s: could not store the bed in the cache (%s)\n", who, e.what());
    }
  }
  return bed;
}

}  // namespace runner
