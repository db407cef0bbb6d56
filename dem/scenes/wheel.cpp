// The single-wheel test: geometry, phases and measurements (see wheel.hpp).
#include "dem/scenes/wheel.hpp"

#include "dem/scenes/charging.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "dem/bytes.hpp"
#include "dem/text.hpp"

namespace dem::scenes {
namespace {

constexpr double kPi = std::numbers::pi;

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("wheel: " + what);
}

// The wheel as a body: capsules (exact) or disks (clump), centred at (cx, cy).
BodyDef make_wheel_body(const WheelDef& w, int material, double cx, double cy, double mass_per_m) {
  BodyDef b;
  const double r = 0.5 * w.diameter, half = 0.5 * w.lug_thickness;
  if (w.geometry == WheelGeometry::exact) {
    b.capsules.push_back({cx, cy, cx, cy, r, material});
    for (int k = 0; k < w.lugs; ++k) {
      const double a = 2 * kPi * k / w.lugs, ux = std::cos(a), uy = std::sin(a);
      b.capsules.push_back({cx + r * ux, cy + r * uy, cx + (r + w.lug_height - half) * ux, cy + (r + w.lug_height - half) * uy,
                            half, material});
    }
  } else {
    // Disks of radius LT/2 at half-radius spacing: the rim ring just inside the rim circle,
    // and each lug a radial line whose outer disk reaches the lug tip.
    const double rd = half, ring = r - rd;
    const int n = static_cast<int>(std::ceil(2 * kPi * ring / rd));
    for (int k = 0; k < n; ++k) {
      const double a = 2 * kPi * k / n;
      b.disks.push_back({cx + ring * std::cos(a), cy + ring * std::sin(a), rd, material});
    }
    for (int k = 0; k < w.lugs; ++k) {
      const double a = 2 * kPi * k / w.lugs, ux = std::cos(a), uy = std::sin(a);
      const double tip = r + w.lug_height - rd;
      const int m = std::max(1, static_cast<int>(std::ceil((tip - r) / rd)));
      for (int q = 1; q <= m; ++q) {
        const double d = r + (tip - r) * q / m;
        b.disks.push_back({cx + d * ux, cy + d * uy, rd, material});
      }
    }
  }
  b.mass = mass_per_m;
  b.inertia = mass_per_m * r * r;  // a thin ring; rotation is prescribed anyway
  b.cx = cx;
  b.cy = cy;
  b.fix = kFixAll | kNoGravity;
  return b;
}

// Height of the wheel's lowest point below its centre (negative), turned by angle: the rim
// bottom, or the lowest lug tip (lug k points at 2 pi k / NL + angle).
double lowest_point(const WheelDef& w, double angle) {
  const double r = 0.5 * w.diameter;
  double lowest = -r;
  for (int k = 0; k < w.lugs; ++k) lowest = std::min(lowest, (r + w.lug_height) * std::sin(2 * kPi * k / w.lugs + angle));
  return lowest;
}

// Density scaling by s slows the dynamics by sqrt(s) in simulated time: the sinkage phase's
// time limits stretch and its speed criterion shrinks by the same factor.
void stretch_for_density(WheelTestSpec& s) {
  const double k = std::sqrt(s.density_scale);
  s.max_sink_time *= k;
  s.check_time *= k;
  s.speed_tolerance /= k;
}

}  // namespace

MaterialDef WheelDef::default_material() {
  MaterialDef m;
  m.name = "wheel";
  m.boundary = true;
  return m;
}

const char* to_string(WheelPhase p) {
  switch (p) {
    case WheelPhase::lower: return "lower";
    case WheelPhase::sink: return "sinkage";
    case WheelPhase::drive: return "drive";
    case WheelPhase::done: return "done";
  }
  return "?";
}

void validate(const WheelTestSpec& s) {
  const WheelDef& w = s.wheel;
  const auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  need(pos(w.diameter), "diameter = " + num(w.diameter) + " m must be > 0");
  need(pos(w.width), "width = " + num(w.width) + " m must be > 0");
  need(w.lugs >= 0 && w.lugs <= 360, "lugs = " + std::to_string(w.lugs) + " must be within 0-360");
  if (w.lugs > 0 || w.geometry == WheelGeometry::clump)  // the clump rim is a ring of disks of this diameter
    need(pos(w.lug_thickness) && w.lug_thickness < 0.25 * w.diameter,
         "lug_thickness = " + num(w.lug_thickness) + " m must be > 0 and below a quarter of the diameter");
  if (w.lugs > 0) {
    need(w.lug_height > 0.5 * w.lug_thickness, "lug_height = " + num(w.lug_height) + " m must exceed half the lug thickness");
  }
  need(pos(w.mass), "mass = " + num(w.mass) + " kg must be > 0");
  dem::validate(w.material);
  need(s.gravity < 0 || std::isfinite(s.gravity), "gravity = " + num(s.gravity) + " m/s^2 must be finite");
  need(s.load_gravity < 0 || (std::isfinite(s.load_gravity) && s.load_gravity > 0),
       "load_gravity = " + num(s.load_gravity) + " m/s^2 must be > 0: the wheel is lowered until the soil carries its weight");
  need(std::isfinite(s.slip) && s.slip >= -1 && s.slip <= 1,
       "slip = " + num(s.slip) + " must be within 0-1 (driving), or -1-0 (braking: pushed faster than it turns)");
  need(pos(s.omega), "omega = " + num(s.omega) + " rad/s must be > 0");
  need(pos(s.speed_scale), "speed_scale = " + num(s.speed_scale) + " must be > 0");
  need(std::isfinite(s.density_scale) && s.density_scale >= 1 && s.density_scale <= 1e4,
       "density_scale = " + num(s.density_scale) + " must be within 1-1e4 (1 = the real density)");
  need(std::isfinite(s.skin) && s.skin >= 0, "skin = " + num(s.skin) + " m must be >= 0 (0 = chosen at each neighbour rebuild)");
  need(s.freeze_radius == 0 || (s.freeze_radius >= 1.5 && s.freeze_radius <= 100),
       "freeze_radius = " + num(s.freeze_radius) + " must be 0 (off) or within 1.5-100 outer wheel radii");
  need(pos(s.travel), "travel = " + num(s.travel) + " m must be > 0");
  need(s.window > 0 && s.window <= 1, "window = " + num(s.window) + " must be within (0, 1]");
  need(pos(s.lower_speed), "lower_speed = " + num(s.lower_speed) + " m/s must be > 0");
  need(pos(s.force_tolerance) && pos(s.speed_tolerance) && pos(s.check_time) && pos(s.max_sink_time),
       "force_tolerance, speed_tolerance, check_time and max_sink_time must be > 0");
  need(s.series_points >= 2, "series_points must be >= 2");
  for (double f : s.snapshots) need(f >= 0 && f <= 1, "snapshot at " + num(f) + " of the drive must be within 0-1");
}

double required_bed_length(const WheelTestSpec& s) {
  // Sized for free rolling (the longest forward travel of a driven wheel), so every driving
  // slip shares the bed; a braked wheel (slip < 0) travels (1 - i) times further.
  return 4 * s.wheel.outer_radius() + s.travel * std::max(1.0, 1.0 - s.slip);
}

WheelTest::WheelTest(const WheelTestSpec& spec, const Bed& bed, const BedSpec& bed_spec, Executor* ex)
    : spec_(spec), world_(World::load(bed.world)) {
  validate(spec_);
  stretch_for_density(spec_);
  world_.set_executor(ex);
  const WheelDef& w = spec_.wheel;
  rim_radius_ = 0.5 * w.diameter;
  const double g_soil = spec_.gravity >= 0 ? spec_.gravity : bed_spec.gravity;
  result_.gravity = g_soil;
  if (bed_spec.charge.enabled() && bed_spec.charge.coulomb)
    charge_ = std::make_shared<const ChargeForces>(world_, Bed::kFirstGrain, bed_spec.charge, bed_spec.grain.density);
  std::function<void(World&, std::int64_t)> follow;
  if (charge_)
    follow = [this](World& w, std::int64_t step) {
      if (step % kChargeUpdate == 0) charge_->apply(w);
    };
  if (g_soil != bed_spec.gravity) {
    world_.set_gravity(0, -g_soil);
    SettleCriteria criteria = bed_spec.settle;
    criteria.max_steps = settle_budget(bed_spec, g_soil, world_.dt());
    const SettleResult r = settle(world_, criteria, {}, follow);
    if (!r.settled) throw std::runtime_error("wheel: the bed did not settle again at g = " + num(g_soil) + " m/s^2");
    result_.resettle_steps = r.steps;
  }
  if (spec_.density_scale != 1) {
    world_.scale_inertia(spec_.density_scale, Bed::kFirstGrain);
    world_.set_gravity(0, -g_soil / spec_.density_scale);
  }
  if (spec_.skin > 0) world_.set_skin(spec_.skin);
  grain_d50_ = bed_spec.gsd.diameter_at(0.5) * bed_spec.size_scale * bed_spec.grading_surface;  // the sheared top layer
  grain_density_ = bed_spec.grain.density * spec_.density_scale;
  const double g_load = spec_.load_gravity >= 0 ? spec_.load_gravity : g_soil;
  need(g_load > 0, "the wheel's load gravity is " + num(g_load) + " m/s^2: it must be > 0 (set load_gravity for a soil without gravity)");
  result_.load = w.mass * g_load;
  load_per_m_ = result_.load / w.width;
  omega_ = -spec_.omega * spec_.speed_scale;  // clockwise: the wheel rolls toward +x
  const double r_out = w.outer_radius();
  // The path starts one outer diameter from the left wall; a longer bin adds soil after it.
  const double x_start = 2 * r_out;
  const double x_end = x_start + (1 - spec_.slip) * spec_.travel;
  need(x_end + 2 * r_out <= bed_spec.length * (1 + 1e-9),
       "the bed is " + num(bed_spec.length) + " m long; this test needs " + num(required_bed_length(spec_)) + " m");
  // The undisturbed surface over the free-rolling path, whatever the slip: every slip of a
  // setting measures sinkage from the same level.
  surface_ = surface_height(world_, Bed::kFirstGrain, x_start - r_out, x_start + spec_.travel + r_out, 4e-3 * bed_spec.size_scale);
  result_.surface_y = surface_;
  need(surface_ + spec_.gap + 2 * r_out < world_.def().ymax,
       "the bed's headroom is too small for the wheel (needs " + num(2 * r_out + spec_.gap) + " m above the surface)");
  const int mat = world_.add_material(w.material);
  // Lowest point at placement (angle 0): the rim bottom, or the lowest lug tip.
  const double cy = surface_ + spec_.gap - lowest_point(w, 0.0);
  wheel_ = world_.add_body(make_wheel_body(w, mat, x_start, cy, spec_.density_scale * w.mass / w.width));
  world_.set_velocity(wheel_, 0, -spec_.lower_speed, 0);
  result_.elements = world_.element_count();
  // The grains keep the charge forces the bed settled under (they are part of its bytes);
  // against the soil's gravity now the ratio scales as 1/g.
  const double to_now = g_soil > 0 ? bed_spec.gravity / g_soil : 0.0;
  result_.charge_ratio_max = bed.stats.charge_ratio_max * to_now;
  result_.charge_ratio_mean = bed.stats.charge_ratio_mean * to_now;
  result_.dt = world_.dt();
  block_len_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(spec_.check_time / result_.dt));
}

namespace {
constexpr char kWheelMagic[8] = {'R', 'G', 'L', 'W', 'H', 'E', 'E', 'L'};
// 2: snapshots hold bodies and contact pairs, 3: the drive's energy budget, 4: the knob checks,
// 5: the far-field freezing's tally (format 4 is still read: it froze nothing)
constexpr std::uint32_t kWheelFormat = 5;
}  // namespace

std::vector<std::uint8_t> WheelTest::save() const {
  ByteWriter w;
  w.out.insert(w.out.end(), kWheelMagic, kWheelMagic + 8);
  w.pod(kWheelFormat);
  w.vec(world_.save());
  w.pod(static_cast<std::uint8_t>(phase_));
  w.pod<std::int32_t>(wheel_);
  for (double v : {load_per_m_, omega_, rim_radius_, surface_, drive_t0_, block_fy_, block_vy_, e0_work_, e0_dissipated_, e0_residual_,
                   grain_d50_, grain_density_})
    w.pod(v);
  for (std::int64_t v : {step_in_phase_, drive_steps_, block_n_, block_len_, series_every_}) w.pod(v);
  w.pod<std::uint64_t>(next_snapshot_);
  for (const auto* v : {&w_dp_, &w_fz_, &w_t_, &w_z_, &w_zl_, &w_tp_, &w_slip_, &w_ov_}) w.vec(*v);
  const WheelResult& r = result_;
  for (double v : {r.load, r.static_sinkage, r.static_lug_sinkage, r.static_vertical, r.surface_y, r.rim_speed, r.forward_speed,
                   r.charge_ratio_max, r.charge_ratio_mean, r.gravity, r.dt, r.drive_work, r.drive_dissipated, r.drive_energy_balance,
                   r.overlap_max})
    w.pod(v);
  for (std::int64_t v : {r.resettle_steps, r.lower_steps, r.sink_steps, r.drive_steps}) w.pod(v);
  w.pod<std::int32_t>(r.elements);
  w.vec(r.series);
  w.pod<std::uint64_t>(r.snapshots.size());
  for (const WheelSnapshot& sn : r.snapshots) {
    for (double v : {sn.t, sn.wheel_x, sn.wheel_y, sn.wheel_angle}) w.pod(v);
    for (const auto* v : {&sn.x, &sn.y, &sn.r, &sn.vx, &sn.vy, &sn.cx, &sn.cy, &sn.cfx, &sn.cfy}) w.vec(*v);
    for (const auto* v : {&sn.body, &sn.ca, &sn.cb}) w.vec(*v);
  }
  w.pod(frozen_sum_);
  w.pod(frozen_rounds_);
  return std::move(w.out);
}

namespace {
World world_of_checkpoint(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  r.need(8);
  if (std::memcmp(bytes.data(), kWheelMagic, 8) != 0) ByteReader::fail("not a wheel-test checkpoint");
  r.at = 8;
  if (const auto f = r.pod<std::uint32_t>(); f != kWheelFormat && f != 4) ByteReader::fail("wheel-test format " + std::to_string(f));
  std::vector<std::uint8_t> world;
  r.vec(world);
  return World::load(world);
}
}  // namespace

WheelTest::WheelTest(const WheelTestSpec& spec, const BedSpec& bed_spec, std::span<const std::uint8_t> checkpoint, Executor* ex)
    : spec_(spec), world_(world_of_checkpoint(checkpoint)) {
  validate(spec_);
  stretch_for_density(spec_);
  world_.set_executor(ex);
  ByteReader r(checkpoint);
  r.at = 12;
  r.at += r.pod<std::uint64_t>();  // the world, read above
  const auto phase = r.pod<std::uint8_t>();
  if (phase > static_cast<std::uint8_t>(WheelPhase::done)) ByteReader::fail("wheel phase " + std::to_string(phase));
  phase_ = static_cast<WheelPhase>(phase);
  wheel_ = r.pod<std::int32_t>();
  if (wheel_ < Bed::kFirstGrain || wheel_ != world_.body_count() - 1) ByteReader::fail("wheel body " + std::to_string(wheel_));
  for (double* v : {&load_per_m_, &omega_, &rim_radius_, &surface_, &drive_t0_, &block_fy_, &block_vy_, &e0_work_, &e0_dissipated_, &e0_residual_,
                    &grain_d50_, &grain_density_})
    *v = r.pod<double>();
  for (std::int64_t* v : {&step_in_phase_, &drive_steps_, &block_n_, &block_len_, &series_every_}) *v = r.pod<std::int64_t>();
  next_snapshot_ = r.pod<std::uint64_t>();
  for (auto* v : {&w_dp_, &w_fz_, &w_t_, &w_z_, &w_zl_, &w_tp_, &w_slip_, &w_ov_}) r.vec(*v);
  WheelResult& res = result_;
  for (double* v : {&res.load, &res.static_sinkage, &res.static_lug_sinkage, &res.static_vertical, &res.surface_y, &res.rim_speed,
                    &res.forward_speed, &res.charge_ratio_max, &res.charge_ratio_mean, &res.gravity, &res.dt, &res.drive_work,
                    &res.drive_dissipated, &res.drive_energy_balance, &res.overlap_max})
    *v = r.pod<double>();
  for (std::int64_t* v : {&res.resettle_steps, &res.lower_steps, &res.sink_steps, &res.drive_steps}) *v = r.pod<std::int64_t>();
  res.elements = r.pod<std::int32_t>();
  r.vec(res.series);
  const auto n_snap = r.pod<std::uint64_t>();
  if (n_snap > spec_.snapshots.size()) ByteReader::fail("snapshot count " + std::to_string(n_snap));
  res.snapshots.resize(n_snap);
  for (WheelSnapshot& sn : res.snapshots) {
    for (double* v : {&sn.t, &sn.wheel_x, &sn.wheel_y, &sn.wheel_angle}) *v = r.pod<double>();
    for (auto* v : {&sn.x, &sn.y, &sn.r, &sn.vx, &sn.vy, &sn.cx, &sn.cy, &sn.cfx, &sn.cfy}) r.vec(*v);
    for (auto* v : {&sn.body, &sn.ca, &sn.cb}) r.vec(*v);
  }
  std::uint32_t format = 0;
  std::memcpy(&format, checkpoint.data() + 8, sizeof format);
  if (format >= 5) {
    frozen_sum_ = r.pod<double>();
    frozen_rounds_ = r.pod<std::int64_t>();
  }
  if (r.at != checkpoint.size()) ByteReader::fail("trailing bytes after the wheel test");
  if (bed_spec.charge.enabled() && bed_spec.charge.coulomb)
    // The restored grains carry density_scale times their mass: the charges follow the real radius.
    charge_ = std::make_shared<const ChargeForces>(world_, Bed::kFirstGrain, bed_spec.charge,
                                                   bed_spec.grain.density * spec_.density_scale, wheel_);
  if (phase_ == WheelPhase::done) finish();
}

WheelSample WheelTest::sample() const {
  const auto b = static_cast<std::size_t>(wheel_);
  const double B = spec_.wheel.width;
  WheelSample s{};
  s.t = phase_ == WheelPhase::drive || phase_ == WheelPhase::done ? world_.time() - drive_t0_ : -1.0;
  s.x = world_.body_x()[b];
  s.drawbar_pull = world_.body_fx()[b] * B;
  s.vertical = world_.body_fy()[b] * B;
  // The soil's moment on the wheel about its centre opposes the clockwise drive; the motor
  // supplies its opposite, reported positive.
  s.torque = world_.body_torque()[b] * B * (omega_ < 0 ? 1.0 : -1.0);
  const double yc = world_.body_y()[b];
  s.sinkage = surface_ - (yc - rim_radius_);
  s.lug_sinkage = surface_ - (yc + lowest_point(spec_.wheel, world_.body_angle()[b]));
  const double rim = std::fabs(omega_) * rim_radius_;
  s.slip = phase_ == WheelPhase::drive ? 1.0 - world_.body_vx()[b] / rim : 0.0;
  return s;
}

double WheelTest::progress() const {
  const double sink_steps = spec_.max_sink_time / result_.dt;
  switch (phase_) {
    case WheelPhase::lower:
    case WheelPhase::sink: return kDriveProgressStart * std::min(1.0, static_cast<double>(result_.lower_steps + result_.sink_steps) / sink_steps);
    case WheelPhase::drive: return kDriveProgressStart + (1 - kDriveProgressStart) * static_cast<double>(step_in_phase_) / static_cast<double>(drive_steps_);
    case WheelPhase::done: return 1.0;
  }
  return 0;
}

void WheelTest::drive_from_rest() {
  // At rest: the sinkage phase's last block met the criteria (its mean kept in block_fy_).
  const bool rest = phase_ == WheelPhase::sink && block_n_ == 0 &&
                    std::fabs(block_fy_ - load_per_m_) <= spec_.force_tolerance * load_per_m_;
  if (!rest) throw std::logic_error("wheel test: drive_from_rest on a test that is not at rest (phase " + std::string(to_string(phase_)) + ")");
  hold_at_rest_ = at_rest_ = false;
  start_drive();
}

void WheelTest::start_drive() {
  const WheelSample s = sample();
  result_.static_sinkage = s.sinkage;
  result_.static_lug_sinkage = s.lug_sinkage;
  result_.static_vertical = block_fy_ * spec_.wheel.width;
  phase_ = WheelPhase::drive;
  step_in_phase_ = 0;
  drive_t0_ = world_.time();
  const double rim = std::fabs(omega_) * rim_radius_;
  result_.rim_speed = rim;
  result_.forward_speed = (1 - spec_.slip) * rim;
  drive_steps_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(spec_.travel / rim / result_.dt)));
  series_every_ = std::max<std::int64_t>(1, drive_steps_ / (spec_.series_points - 1));
  world_.set_fix(wheel_, kFixVx | kFixOmega | kNoGravity);
  world_.set_velocity(wheel_, result_.forward_speed, world_.body_vy()[static_cast<std::size_t>(wheel_)], omega_);
  next_snapshot_ = 0;
}

void WheelTest::take_snapshot() {
  WheelSnapshot snap;
  snap.t = world_.time() - drive_t0_;
  const auto ex = world_.element_x(), ey = world_.element_y(), er = world_.element_r();
  const auto body = world_.element_body();
  const auto vx = world_.body_vx(), vy = world_.body_vy();
  for (std::size_t e = 0; e < ex.size(); ++e) {
    snap.x.push_back(static_cast<float>(ex[e]));
    snap.y.push_back(static_cast<float>(ey[e]));
    snap.r.push_back(static_cast<float>(er[e]));
    snap.vx.push_back(static_cast<float>(vx[body[e]]));
    snap.vy.push_back(static_cast<float>(vy[body[e]]));
    snap.body.push_back(static_cast<std::int32_t>(body[e]));
  }
  for (const World::ContactView& c : world_.touching_contacts()) {
    snap.cx.push_back(static_cast<float>(c.px));
    snap.cy.push_back(static_cast<float>(c.py));
    snap.cfx.push_back(static_cast<float>(c.fx));
    snap.cfy.push_back(static_cast<float>(c.fy));
    snap.ca.push_back(c.element);
    snap.cb.push_back(c.capsule ? -1 - static_cast<std::int32_t>(world_.capsule_body()[static_cast<std::size_t>(c.other)]) : c.other);
  }
  const auto b = static_cast<std::size_t>(wheel_);
  snap.wheel_x = world_.body_x()[b];
  snap.wheel_y = world_.body_y()[b];
  snap.wheel_angle = world_.body_angle()[b];
  result_.snapshots.push_back(std::move(snap));
}

void WheelTest::finish() {
  {
    const Energy& e = world_.energy();
    const double B = spec_.wheel.width;
    result_.drive_work = (e.work_input - e0_work_) * B;
    result_.drive_dissipated = (e.dissipated_damping + e.dissipated_friction - e0_dissipated_) * B;
    const double miss = (world_.energy_residual() - e0_residual_) * B;
    result_.drive_energy_balance = result_.drive_work != 0 ? miss / std::fabs(result_.drive_work) : miss;
  }
  result_.drawbar_pull = steady_stats(w_dp_);
  result_.vertical = steady_stats(w_fz_);
  result_.torque = steady_stats(w_t_);
  result_.sinkage = steady_stats(w_z_);
  result_.lug_sinkage = steady_stats(w_zl_);
  result_.torque_paper = steady_stats(w_tp_);
  double slip = 0;
  for (double v : w_slip_) slip += v;
  result_.slip = w_slip_.empty() ? 0.0 : slip / static_cast<double>(w_slip_.size());
  result_.dp_over_w = result_.drawbar_pull.mean / result_.load;
  result_.t_over_wr = result_.torque.mean / (result_.load * rim_radius_);
  result_.drive_steps = drive_steps_;
  result_.memory_bytes = static_cast<std::int64_t>(world_.memory_bytes());
  result_.frozen_share = frozen_rounds_ > 0 ? frozen_sum_ / static_cast<double>(frozen_rounds_) : 0.0;
  double ov = 0;
  for (double v : w_ov_) ov += v;
  result_.overlap_mean = w_ov_.empty() ? 0.0 : ov / static_cast<double>(w_ov_.size());
  {
    // Inertial number over the window: the lugs shear a layer about their height thick (a
    // smooth rim, one about its radius); the pressure is the load on the chord of the outer
    // circle at the lug tips' mean sinkage.
    const WheelDef& w = spec_.wheel;
    const double r_out = w.outer_radius();
    const double layer = w.lugs > 0 ? w.lug_height : rim_radius_;
    const double z = std::clamp(result_.lug_sinkage.mean, 1e-3 * r_out, r_out);
    const double chord = 2 * std::sqrt(std::max(0.0, r_out * r_out - (r_out - z) * (r_out - z)));
    const double p = result_.load / (w.width * chord);
    const double rate = result_.rim_speed / layer;
    result_.inertial_number = p > 0 ? rate * grain_d50_ * std::sqrt(grain_density_ / p) : 0.0;
  }
  phase_ = WheelPhase::done;
}

void WheelTest::freeze_far_field() {
  const auto b = static_cast<std::size_t>(wheel_);
  const double wx = world_.body_x()[b], wy = world_.body_y()[b];
  const double r_out = spec_.wheel.outer_radius();
  const double thaw_within = spec_.freeze_radius * r_out, freeze_beyond = thaw_within + 0.1 * r_out;
  const double still = 0.01 * result_.rim_speed;
  const auto x = world_.body_x(), y = world_.body_y(), vx = world_.body_vx(), vy = world_.body_vy(), w = world_.body_omega();
  std::vector<int> freeze, thaw;
  for (int k = 0; k < Bed::kFirstGrain; ++k)  // the bin's walls: frozen grains need no contact with them
    if (!(world_.body_fix(k) & kFrozen)) freeze.push_back(k);
  int frozen = 0;
  for (int k = Bed::kFirstGrain; k < wheel_; ++k) {
    const auto q = static_cast<std::size_t>(k);
    const double d = std::hypot(x[q] - wx, y[q] - wy);
    if (world_.body_fix(k) & kFrozen) {
      if (d < thaw_within) thaw.push_back(k);
      else ++frozen;
    } else if (d > freeze_beyond && std::hypot(vx[q], vy[q]) + std::fabs(w[q]) * grain_d50_ < still) {
      freeze.push_back(k);
      ++frozen;
    }
  }
  world_.thaw(thaw);
  world_.freeze(freeze);
  frozen_sum_ += static_cast<double>(frozen) / std::max(1, wheel_ - Bed::kFirstGrain);
  ++frozen_rounds_;
}

bool WheelTest::contacts_read_after(std::int64_t step) const {
  const bool series = step % series_every_ == 0 || step >= drive_steps_;
  const bool snapshot = next_snapshot_ < spec_.snapshots.size() &&
                        step >= static_cast<std::int64_t>(spec_.snapshots[next_snapshot_] * static_cast<double>(drive_steps_));
  return series || snapshot;
}

bool WheelTest::advance(std::int64_t max_steps) {
  const auto b = static_cast<std::size_t>(wheel_);
  if (at_rest_) return false;  // held there until drive_from_rest()
  for (std::int64_t n = 0; n < max_steps && phase_ != WheelPhase::done; ++n) {
    if (phase_ == WheelPhase::drive && next_snapshot_ < spec_.snapshots.size() &&
        step_in_phase_ >= static_cast<std::int64_t>(spec_.snapshots[next_snapshot_] * static_cast<double>(drive_steps_))) {
      take_snapshot();
      ++next_snapshot_;
    }
    if (charge_ && world_.counters().steps % kChargeUpdate == 0) charge_->apply(world_);
    if (phase_ == WheelPhase::drive && spec_.freeze_radius > 0 && step_in_phase_ % kFreezeEvery == 0) freeze_far_field();
    // While driving, the contacts' forces are kept only for the steps whose contacts are read
    // (the series' Eq. 10 cross-check and the snapshots): about 70 bytes per element and a
    // stream of stores every step otherwise.
    world_.keep_contact_forces(phase_ != WheelPhase::drive || contacts_read_after(step_in_phase_ + 1));
    const Status st = world_.step();
    if (!st.ok()) {
      std::string why = std::string("wheel test stopped in the ") + to_string(phase_) + " phase: " + st.message;
      if (st.reason == StopReason::overlap)
        why += "; the wheel's load of " + num(result_.load) + " N on contacts of kn = " + num(spec_.wheel.material.kn) +
               " N/m per m: raise stiffness_scale (or kn), or lower the load";
      throw std::runtime_error(why);
    }
    ++step_in_phase_;
    if (phase_ == WheelPhase::drive) result_.overlap_max = std::max(result_.overlap_max, world_.counters().max_overlap_ratio);
    const double fy = world_.body_fy()[b];
    switch (phase_) {
      case WheelPhase::lower:
        ++result_.lower_steps;
        // Lowered at a set speed until the soil carries half the load, then released onto
        // its dead load: no impact from a fall.
        if (fy >= 0.5 * load_per_m_) {
          world_.set_fix(wheel_, kFixVx | kFixOmega | kNoGravity);
          world_.set_body_force(wheel_, 0, -load_per_m_);
          phase_ = WheelPhase::sink;
          step_in_phase_ = 0;
        } else if (static_cast<double>(result_.lower_steps) * result_.dt > spec_.max_sink_time) {
          throw std::runtime_error("wheel test: the wheel did not reach the bed in " + num(spec_.max_sink_time) + " s of lowering");
        } else {
          // Slow down as the soil takes the load, to a tenth of the speed near release.
          const double v = spec_.lower_speed * std::max(0.1, 1.0 - fy / (0.5 * load_per_m_));
          world_.set_velocity(wheel_, 0, -v, 0);
        }
        break;
      case WheelPhase::sink: {
        ++result_.sink_steps;
        block_fy_ += fy;
        block_vy_ += std::fabs(world_.body_vy()[b]);
        if (++block_n_ == block_len_) {
          const double mean_fy = block_fy_ / static_cast<double>(block_n_), mean_vy = block_vy_ / static_cast<double>(block_n_);
          block_fy_ = block_vy_ = 0;
          block_n_ = 0;
          if (std::fabs(mean_fy - load_per_m_) <= spec_.force_tolerance * load_per_m_ && mean_vy < spec_.speed_tolerance) {
            block_fy_ = mean_fy;  // kept for the report
            if (hold_at_rest_) {
              at_rest_ = true;
              return false;
            }
            start_drive();
          } else if (static_cast<double>(result_.sink_steps) * result_.dt > spec_.max_sink_time) {
            throw std::runtime_error("wheel test: no static sinkage after " + num(spec_.max_sink_time) +
                                     " s (vertical force " + num(mean_fy / load_per_m_) + " of the load, vertical speed " +
                                     num(mean_vy) + " m/s)");
          }
        }
        break;
      }
      case WheelPhase::drive: {
        if (step_in_phase_ == 1) {  // the books after the step that set the drive going
          const Energy& e = world_.energy();
          e0_work_ = e.work_input, e0_dissipated_ = e.dissipated_damping + e.dissipated_friction, e0_residual_ = world_.energy_residual();
        }
        const bool in_window = step_in_phase_ > static_cast<std::int64_t>((1 - spec_.window) * static_cast<double>(drive_steps_));
        const bool series = step_in_phase_ % series_every_ == 0 || step_in_phase_ == drive_steps_;
        if (in_window || series) {
          WheelSample s = sample();
          if (series) {
            // PAPER.md Eq. 10 as a cross-check: sum of tangential force times |x_c - x_0|.
            const auto cap_body = world_.capsule_body();
            const auto el_body = world_.element_body();
            const double xc = world_.body_x()[b], yc = world_.body_y()[b];
            double tp = 0;
            for (const World::ContactView& c : world_.touching_contacts()) {
              const bool on_wheel_other = c.capsule ? cap_body[static_cast<std::size_t>(c.other)] == b
                                                    : el_body[static_cast<std::size_t>(c.other)] == b;
              const bool on_wheel_first = !c.capsule && el_body[static_cast<std::size_t>(c.element)] == b;
              if (!on_wheel_other && !on_wheel_first) continue;
              const double fx = on_wheel_first ? c.fx : -c.fx, fy2 = on_wheel_first ? c.fy : -c.fy;
              const double dx = c.px - xc, dy = c.py - yc, d = std::hypot(dx, dy);
              if (d == 0) continue;
              const double fs = (-dy * fx + dx * fy2) / d;  // along the counter-clockwise tangent
              tp += fs * std::fabs(dx);
            }
            s.torque_paper = tp * spec_.wheel.width * (omega_ < 0 ? 1.0 : -1.0);
            result_.series.push_back(s);
            if (in_window) w_tp_.push_back(s.torque_paper);
          }
          if (in_window) {
            w_dp_.push_back(s.drawbar_pull);
            w_fz_.push_back(s.vertical);
            w_t_.push_back(s.torque);
            w_z_.push_back(s.sinkage);
            w_zl_.push_back(s.lug_sinkage);
            w_slip_.push_back(s.slip);
            w_ov_.push_back(world_.counters().mean_overlap_ratio);
          }
        }
        if (step_in_phase_ >= drive_steps_) {
          while (next_snapshot_ < spec_.snapshots.size()) take_snapshot(), ++next_snapshot_;
          finish();
        }
        break;
      }
      case WheelPhase::done: break;
    }
  }
  return phase_ == WheelPhase::done;
}

WheelResult run_wheel_test(const WheelTestSpec& spec, const Bed& bed, const BedSpec& bed_spec, Executor* ex,
                           const std::function<void(const char*, double)>& progress) {
  WheelTest t(spec, bed, bed_spec, ex);
  while (!t.advance(2000))
    if (progress) progress(to_string(t.phase()), t.progress());
  return t.result();
}

}  // namespace dem::scenes
