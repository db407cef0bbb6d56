// The DEM world: rigid clumps of disks, capsule-shaped walls and tools, the contact list with
// its history, and the velocity-Verlet step. Storage is struct-of-arrays; the step touches
// flat arrays only and reports guard trips through Status, never by throwing.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dem/body_passes.hpp"
#include "dem/contact_law.hpp"
#include "dem/executor.hpp"
#include "dem/mass_properties.hpp"
#include "dem/material.hpp"

namespace dem {

// Raised by physics changes that alter results for the same inputs; part of job identity.
inline constexpr int kPhysicsVersion = 2;

enum class StopReason : std::uint8_t { none, non_finite, left_domain, overlap, energy_growth };
const char* to_string(StopReason r);

// The instruction set of the disk-disk force pass and of the body passes (half-kicks and
// placement, body_passes.hpp): scalar, or vectorised for AVX2 or AVX-512. Every one gives the
// same bits (the vector passes are written so that their width cannot change a result, and
// take their order-dependent sums in the same fixed order as the scalar ones: lane_sums.hpp);
// automatic takes AVX-512 where the CPU has it and the scalar passes elsewhere (faster than
// AVX2's vectors, measured on an AMD EPYC). For tests and benchmarks; process-wide.
enum class KernelIsa : std::uint8_t { automatic, scalar, avx2, avx512 };
void set_kernel_isa(KernelIsa isa);
KernelIsa kernel_isa();  // the one in use
bool kernel_isa_supported(KernelIsa isa);

// A disk element as the disk-disk force pass reads it, in one cache line: its centre and
// radius, and its body's centre, velocity and angular velocity as of the last placement
// (the body fields are copies, written when the elements are placed each step).
struct alignas(64) DiskRecord {
  double x, y, r;     // world centre and radius, m
  double bx, by;      // the body's centre, m
  double vx, vy, w;   // the body's velocity (m/s) and angular velocity (rad/s)
};
static_assert(sizeof(DiskRecord) == 8 * sizeof(double), "the AVX-512 pass loads a record as 8 doubles");

// One contact's share of the force pass, kept for touching_contacts(): the force on side a
// (N/m) and the torque on each side's body about its centre (N m/m).
struct ContactOut {
  double fx, fy;
  double t[2];  // side a, side b
};
static_assert(sizeof(ContactOut) == 4 * sizeof(double), "the vectorised pass writes ContactOut as 4 doubles");

// One field of an array of records (the disks', the bodies' forces), read like an array.
template <class Record>
class RecordField {
 public:
  RecordField(const double* first, std::size_t n) : p_(first), n_(n) {}
  double operator[](std::size_t e) const { return p_[kStride * e]; }
  std::size_t size() const { return n_; }

 private:
  static constexpr std::size_t kStride = sizeof(Record) / sizeof(double);
  const double* p_;
  std::size_t n_;
};
using DiskField = RecordField<DiskRecord>;
using ForceField = RecordField<ForceRecord>;  // one field of the bodies' ForceRecords

struct Status {
  StopReason reason = StopReason::none;
  std::string message;  // says what tripped, where and by how much
  bool ok() const { return reason == StopReason::none; }
};

struct WorldDef {
  // Domain: an element whose centre leaves it stops the run (m).
  double xmin = -1.0, ymin = -1.0, xmax = 1.0, ymax = 1.0;
  double gx = 0.0, gy = -9.81;  // gravity, m/s^2
  MassModel mass_model = MassModel::disk;
  double dt_safety = 0.2;  // dt = dt_safety x critical step when dt is 0; must be <= 1
  double dt = 0.0;         // s; 0 = from dt_safety. A step above the critical one is refused.
  double skin = 0.0;       // Verlet skin, m; 0 = automatic (World::automatic_skin)
  double max_overlap_ratio = 0.5;  // guard: overlap / smaller radius
  bool check_energy = true;        // guard: mechanical energy may not grow beyond the work put in
  double energy_tolerance = 0.2;   // ... by more than this fraction of the energy in play
  bool allow_unstable_dt = false;  // tests only: accept a step above the critical one
  // Substeps of bonded bodies: this fraction of the bonds' stability limit (their fast modes
  // carry nothing a test measures; only the substeps' stability matters). In (0, 1).
  double bond_safety = 0.3;
};

// Velocity axes a body can have prescribed instead of integrated. kFrozen marks a body held by
// World::freeze (with every axis fixed and no gravity): see there.
enum Fix : std::uint8_t { kFixVx = 1, kFixVy = 2, kFixOmega = 4, kFixAll = 7, kNoGravity = 8, kFrozen = 16 };

struct DiskDef {
  double x = 0, y = 0;  // centre in world coordinates at creation, m
  double r = 0;         // m
  int material = 0;
};

// A segment with rounded ends (a disk when a == b): walls, platens, wheel rim and lugs.
struct CapsuleDef {
  double ax = 0, ay = 0, bx = 0, by = 0;  // end points in world coordinates at creation, m
  double r = 0;                           // rounding radius, m
  int material = 0;
};

struct BodyDef {
  std::vector<DiskDef> disks;
  std::vector<CapsuleDef> capsules;
  double vx = 0, vy = 0, omega = 0;  // m/s, rad/s
  std::uint8_t fix = 0;              // Fix flags
  // Mass and inertia come from the union of the disks unless given here (> 0); then the
  // body's reference point is (cx, cy). A body without disks needs them given unless all
  // its axes are fixed.
  double mass = 0;     // kg/m
  double inertia = 0;  // kg m^2/m
  std::optional<double> cx, cy;  // m
  double fx = 0, fy = 0;  // constant body force on top of gravity, N/m
};

// Drives one fixed velocity axis of a body to hold a target contact force:
// v = clamp(gain (target - measured), -max_speed, max_speed). The loop is stable while
// |gain| (c + k dt) < 1 for the dashpot c and stiffness k the body pushes against.
struct ServoDef {
  int axis = 1;            // 0 = x, 1 = y
  double target = 0;       // N/m
  double gain = 0;         // (m/s) per (N/m)
  double max_speed = 0.1;  // m/s
};

struct Energy {
  double kinetic_translational = 0;  // J/m, free axes only
  double kinetic_rotational = 0;     // J/m
  double potential = 0;              // J/m, of gravity and constant body forces (-F.x)
  double elastic = 0;                // J/m, normal, tangential and rolling springs
  double dissipated_damping = 0;     // J/m, cumulative: dashpots and the no-tension clip
  double dissipated_friction = 0;    // J/m, cumulative: Coulomb sliding and rolling slip
  double work_input = 0;             // J/m, cumulative: work of prescribed motion
  double mechanical() const { return kinetic_translational + kinetic_rotational + potential + elastic; }
};

struct StepCounters {
  std::int64_t steps = 0;
  std::int64_t rebuilds = 0;
  std::int64_t touching = 0;         // contacts with overlap at the last step
  double max_overlap_ratio = 0;      // at the last step
  double mean_overlap_ratio = 0;     // mean overlap / smaller radius of the touching contacts, last step
};

class World {
 public:
  World(const WorldDef& def, MaterialTable materials);

  // Structure. Ids are dense and stable.
  int add_body(const BodyDef& def);
  int add_wall(double ax, double ay, double bx, double by, int material, double vx = 0, double vy = 0);
  // A bond: a linear spring (stiffness N/m per m) and dashpot (damping_ratio of critical for
  // the two bodies' effective mass) between the reference points of two bodies, its rest
  // length their distance now. It pulls and pushes along the line between them, puts no
  // torque on either and never breaks (the bonded-disk membranes of a biaxial test). Bonded
  // bodies make no contact with each other. They are stepped in substeps short enough for
  // their bonds while their contacts, gravity and body forces act once per step (r-RESPA
  // multiple time stepping, Tuckerman et al. 1992), so a stiff bond does not shorten the step
  // of the whole world. Returns the bond's id.
  int add_bond(int body_a, int body_b, double stiffness, double damping_ratio);
  // The two bodies never make contact (a membrane passing a platen it is not sealed to).
  void exclude_contact(int body_a, int body_b);
  // A material added to a world that exists (a tool brought to a stored bed); returns its id.
  int add_material(const MaterialDef& m);
  void set_executor(Executor* ex) { ex_ = ex; }  // nullptr = run on the calling thread

  // Control between steps.
  void set_velocity(int body, double vx, double vy, double omega);
  void set_fix(int body, std::uint8_t fix);
  // Far-field freezing. A frozen body is held at rest where it is (every axis fixed, no
  // gravity), and its contacts with other frozen bodies are neither listed nor evaluated:
  // they cost nothing. Its contacts with bodies that move act as any fixed body's do, with
  // the frozen side counted infinitely heavy in the dashpots. Thawing frees the body (fix 0,
  // at rest); its contacts with frozen bodies come back without their tangential history.
  // The critical step counts frozen bodies as free, so neither changes the step. The energy
  // balance is rebased over both (the kinetic energy taken, the frozen contacts' springs).
  // A frozen body refuses set_velocity, set_fix and set_servo until it is thawed, and a body
  // with a servo cannot be frozen.
  // The step skips the half-kicks and the placing of every run of 64 bodies that are all
  // frozen, which leaves them as they are (body_passes.hpp, kFrozenRun), and a rebuild does not
  // scan for partners of a frozen element with no free one in its 3 x 3 cells: the same bits,
  // less work. skip_frozen_runs(false) visits them like the others, for the test that checks so.
  void freeze(std::span<const int> bodies);
  void thaw(std::span<const int> bodies);  // each must be frozen
  void skip_frozen_runs(bool on);
  bool any_body_frozen() const;
  // Frozen bodies the step skipped, one count per body and step, since this World was made or
  // loaded (not saved).
  std::int64_t frozen_bodies_skipped() const { return frozen_skipped_; }
  void set_body_force(int body, double fx, double fy);
  // All bodies at once (one value per body, N/m): one energy rebase instead of one per body.
  void set_body_forces(std::span<const double> fx, std::span<const double> fy);
  void set_servo(int body, const ServoDef& servo);
  void clear_servo(int body);
  void set_gravity(double gx, double gy);
  // Multiplies every body's velocity on its free axes by keep (0 <= keep <= 1; prescribed
  // axes keep their velocity): background drag and kinetic damping for packing and settling
  // beds. The kinetic energy removed is booked as damping.
  void damp_velocities(double keep);
  void quench() { damp_velocities(0.0); }
  // Local non-viscous damping (Cundall; PFC's "local damping"): each free axis loses
  // alpha |F| dt / m of speed, F its net force (contact, gravity, body force), never
  // reversing. It acts only where forces are out of balance, so it settles beds without
  // slowing what is already at rest. 0 <= alpha < 1. Booked as damping.
  // Bodies from free_y_from on (none if < 0) keep their vertical speed. That is for a chain of
  // bonded disks with grains pushing on it: each disk's brake grows with the vertical part of
  // the contacts on it, which cancel over the chain, so together the brakes would hold the
  // chain where it is and let it carry a vertical load that nothing holds (a biaxial test's
  // membranes; see biaxial.cpp).
  void damp_local(double alpha, int free_y_from = -1);
  // Scales every body that has disks and a free axis about its centre by factor (radii,
  // offsets, mass and inertia follow): the radius-expansion step of bed generation.
  void scale_bodies(double factor);
  // Multiplies the mass and inertia of bodies first_body.. by factor, shapes unchanged
  // (density scaling: with gravity divided by the same factor, weights and every force stay
  // as they were while the critical step grows by sqrt(factor)). The step is chosen again.
  void scale_inertia(double factor, int first_body);
  // The step from the next step on: safety x the critical step (0 < safety <= 1), replacing a
  // step given in WorldDef::dt. Settling beds, whose motion nobody measures, may take long steps.
  void set_dt_safety(double safety);
  // Verlet skin from the next step on, m (0 = automatic, kept if set).
  void set_skin(double skin);
  // The automatic skins, chosen at every neighbour rebuild, within [kSkinMin, kSkinMax] x
  // the smallest disk radius: the disk-disk pairs' wide enough that the fastest element, at
  // its speed now, takes kSkinSteps steps to cross half of it; the disk-capsule pairs' wide
  // enough that the fastest element and the fastest capsule end, closing on each other,
  // take kSkinSteps steps to cross it. So a fast wheel's capsules widen only their own
  // pairs' skin, not the grains'. A bed at rest takes the narrow end (fewer candidate pairs
  // to evaluate every step), a fast scene the wide end (fewer rebuilds). Every skin gives
  // the same forces: the list is rebuilt before any pair can have closed its skin.
  static constexpr double kSkinSteps = 100, kSkinMin = 0.05, kSkinMax = 0.4;
  struct Skins {
    double disks, capsules;  // m
  };
  Skins automatic_skin() const;
  // Turns the energy-growth guard off (e.g. while radii grow, which puts in elastic energy
  // that is not work) and on again; switching it on restarts the energy balance.
  void set_energy_guard(bool on);

  // Bytes the world's arrays hold (capacity, not size): its memory for a cost table.
  std::size_t memory_bytes() const;
  // Time step: critical step from every free body's mass, inertia and stiffest contact.
  double critical_dt() const;
  double dt() const;

  // Computes the step, builds the contact list and evaluates the first forces; step() calls
  // it when needed. Throws std::invalid_argument when the requested step is unstable.
  void prepare();
  Status step();
  Status run(std::int64_t steps);
  const Status& status() const { return status_; }

  // Observation (read-only).
  int body_count() const { return static_cast<int>(bx_.size()); }
  int element_count() const { return static_cast<int>(disk_.size()); }
  int capsule_count() const { return static_cast<int>(cp_r_.size()); }
  int bond_count() const { return static_cast<int>(bond_a_.size()); }
  // Substeps per step for the bonded bodies (1 without bonds); known after prepare().
  int substeps() const { return substeps_; }
  // Bond stretch over rest length now (positive in tension), for each bond.
  std::vector<double> bond_strains() const;
  double time() const { return time_; }
  const WorldDef& def() const { return def_; }
  const MaterialTable& materials() const { return materials_; }
  const Energy& energy() const { return energy_; }
  // Mechanical energy plus dissipation minus work in, relative to the start (J/m).
  double energy_residual() const;
  const StepCounters& counters() const { return counters_; }
  std::span<const double> body_x() const { return bx_; }
  std::span<const double> body_y() const { return by_; }
  std::span<const double> body_angle() const { return ba_; }
  std::span<const double> body_vx() const { return bvx_; }
  std::span<const double> body_vy() const { return bvy_; }
  std::span<const double> body_omega() const { return bw_; }
  // Contact force (N/m) and torque about the centre (N m/m).
  ForceField body_fx() const { return {bforce_.empty() ? nullptr : &bforce_[0].fx, bforce_.size()}; }
  ForceField body_fy() const { return {bforce_.empty() ? nullptr : &bforce_[0].fy, bforce_.size()}; }
  ForceField body_torque() const { return {bforce_.empty() ? nullptr : &bforce_[0].tq, bforce_.size()}; }
  std::span<const double> body_mass() const { return bm_; }
  // Constant body forces set on top of gravity (empty when none was ever set), N/m.
  std::span<const double> body_force_x() const { return bex_; }
  std::span<const double> body_force_y() const { return bey_; }
  std::span<const double> body_inertia() const { return bi_; }
  DiskField element_x() const { return {disk_.empty() ? nullptr : &disk_[0].x, disk_.size()}; }
  DiskField element_y() const { return {disk_.empty() ? nullptr : &disk_[0].y, disk_.size()}; }
  DiskField element_r() const { return {disk_.empty() ? nullptr : &disk_[0].r, disk_.size()}; }
  std::span<const std::uint32_t> element_body() const { return ex_body_; }
  std::span<const std::uint32_t> capsule_body() const { return cp_body_; }
  std::uint8_t body_fix(int b) const { return bfix_[static_cast<std::size_t>(b)]; }
  // Contacts of the last force evaluation: disk-disk first, then disk-capsule.
  struct ContactView {
    int element;      // the disk
    int other;        // second disk, or capsule
    bool capsule;     // other is a capsule
    double fx, fy;    // force on the disk, N/m
    double px, py;    // contact point, m
  };
  // Needs the contact forces kept (keep_contact_forces, on by default) through the last force
  // evaluation; throws std::logic_error otherwise.
  std::vector<ContactView> touching_contacts() const;
  // Whether the force pass keeps each contact's force for touching_contacts(): 32 bytes per
  // contact, about 70 per element of a dense bed, and a stream of stores every step. Off, the
  // pass adds each contact into its bodies and keeps nothing, and the records go at once.
  // Switching it on takes effect from the next force evaluation (the next step); the switch
  // is not part of the saved state (the records are, while kept).
  void keep_contact_forces(bool on);
  bool contact_forces_kept() const { return contact_forces_kept_; }
  // Every candidate pair of the neighbour list (touching or not), as (element, element).
  std::vector<std::pair<int, int>> neighbour_pairs() const;
  // The same pairs found by an O(N^2) scan, for tests of the grid.
  std::vector<std::pair<int, int>> brute_force_pairs() const;

  // Checkpoint: the full state to bytes and back; a world loaded from a checkpoint steps to
  // the same bits as the one that wrote it.
  std::vector<std::uint8_t> save() const;
  static World load(std::span<const std::uint8_t> bytes);
  std::uint64_t state_hash() const;

 private:
  World() = default;
  void compute_dt();
  double critical_step() const;
  double chosen_step(double crit) const;
  BodyArrays body_arrays();
  void integrate_first_half(double& fixed_work, bool& finite);
  // In a step (in_step) the runs of frozen bodies are skipped (body_passes.hpp, kFrozenRun);
  // elsewhere, as after a change of shape, every element is placed.
  void place_elements(std::size_t chunk, std::size_t b0, std::size_t b1, bool in_step);
  void write_body_fields();  // the body fields of every disk record, from the bodies
  // The largest displacements since the last rebuild, of an element and of a capsule end, m.
  struct Moved {
    double element, capsule;
  };
  Moved update_positions(bool& in_domain, int& bad_element, bool bodies_placed);
  void rebuild();
  void compute_forces(bool update_history);
  void index_scatter();
  void add_deferred(std::size_t b0, std::size_t b1);  // the slots of bodies [b0, b1)
  void finish_forces(bool kick);  // every body's slots, then (with kick) the second half-kick
  void clear_forces(std::size_t b0, std::size_t b1) {
    std::fill(bforce_.begin() + static_cast<std::ptrdiff_t>(b0), bforce_.begin() + static_cast<std::ptrdiff_t>(b1),
              ForceRecord{});
  }
  void kick_second_half(std::size_t chunk, std::size_t b0, std::size_t b1);
  void reduce_second_half(double& fixed_work, bool& finite);
  void rebase_energy(double before);
  double mechanical_energy_now() const;
  Status trip(StopReason r, std::string msg);
  void grid_dims(double h);
  void shrink_storage();
  void index_centred_chunks();
  void refresh_effective_masses();
  void index_bonds();
  bool bonded(std::uint32_t a, std::uint32_t b) const {
    if (partner_begin_.empty()) return false;
    for (std::uint32_t r = partner_begin_[a]; r < partner_begin_[a + 1]; ++r)
      if (partner_[r] == b) return true;
    return false;
  }
  void bond_forces();
  void step_bonded(double& fixed_work);
  void set_frozen(std::span<const int> bodies, bool frozen);
  void not_frozen(int body, const char* what) const;  // throws for a frozen body

  WorldDef def_;
  MaterialTable materials_;
  SerialExecutor serial_;
  Executor* ex_ = nullptr;  // not owned
  Executor& exec() { return ex_ ? *ex_ : serial_; }

  // Bodies.
  std::vector<double> bx_, by_, ba_, bvx_, bvy_, bw_;  // m, rad, m/s, rad/s
  std::vector<ForceRecord> bforce_;                    // contact force N/m, torque N m/m
  std::vector<double> bm_, bi_, binv_m_, binv_i_;      // kg/m, kg m^2/m and inverses (0 when fixed)
  std::vector<double> bex_, bey_;                      // constant body force besides gravity, N/m (empty: none)
  std::vector<std::uint8_t> bfix_;
  std::vector<std::uint32_t> belem_, bcap_;            // first element / capsule, size n+1
  std::vector<std::pair<std::uint32_t, ServoDef>> servos_;  // sorted by body

  // Disk elements (in the neighbour grid).
  std::vector<DiskRecord> disk_;
  std::vector<double> ex_lx_, ex_ly_;       // offset from the body centre at angle 0, m
  std::vector<double> ex_xref_, ex_yref_;   // centre at the last rebuild, m
  std::vector<std::uint32_t> ex_body_;
  std::vector<std::uint16_t> ex_mat_;
  // Per chunk of bodies (derived in prepare()): every body holds exactly one disk, at its
  // centre, and the chunk's disks follow its bodies' order. Most of a bed of disks is.
  std::vector<std::uint8_t> centred_chunk_;

  // Capsules (checked against the grid cells they span).
  std::vector<double> cp_lax_, cp_lay_, cp_lbx_, cp_lby_;  // body frame, m
  std::vector<double> cp_ax_, cp_ay_, cp_bx_, cp_by_;      // world, m
  std::vector<double> cp_refx_, cp_refy_;                  // end a and b at the last rebuild (2 per capsule)
  std::vector<double> cp_r_;
  std::vector<std::uint32_t> cp_body_;
  std::vector<std::uint16_t> cp_mat_;

  // Contacts: [0, n_dd_) disk-disk (a < b elements, grouped by a), [n_dd_, n) disk-capsule
  // (a element, b capsule, sorted by a then b).
  std::vector<std::uint32_t> ct_a_, ct_b_;
  std::vector<std::uint16_t> ct_pair_;
  std::vector<double> ct_sqrt_meff_;  // sqrt(kg/m)
  std::vector<double> ct_spring_;     // tangential spring history, N/m
  std::vector<double> ct_roll_;       // rolling spring history, N m/m (only when rolling is on)
  std::vector<ContactOut> ct_out_;  // only while keep_contact_forces_
  std::size_t n_dd_ = 0;
  // How the force pass adds contacts into bodies (derived by index_scatter() at each rebuild
  // and on load). Per contact, bit k set: side k's term goes to a slot, not straight into its
  // body. Per chunk of contacts (disk-disk chunks, then disk-capsule), its first slot (and the
  // total at the end). The bodies with slots, ascending, and each one's slots in contact order
  // in [defer_begin_[k], defer_begin_[k + 1]). The slots: fx, fy, torque, written each pass.
  std::vector<std::uint8_t> ct_defer_;
  std::vector<std::uint32_t> defer_base_, defer_body_, defer_begin_, defer_slot_;
  std::vector<double> slot_;
  // Rebuild scratch. The old list (old_*) lives only through the history merge, the cell
  // grid and the counts only through the rebuild; then they are released: the old list would
  // hold 16 bytes per contact between rebuilds, a sixth of the world, and the grid 4 bytes per
  // element and per cell. The next rebuild allocates them again (a rebuild is hundreds of steps
  // apart on a bed at rest); the steps between allocate nothing.
  std::vector<std::uint32_t> old_a_, old_b_, count_;
  std::vector<double> old_spring_, old_roll_;
  std::vector<std::uint32_t> cell_start_, cell_items_;
  int nx_ = 0, ny_ = 0;
  double cell_h_ = 0;

  // Bonds between bodies: ends, stiffness (N/m per m), dashpot (N s/m per m), rest length (m).
  std::vector<std::uint32_t> bond_a_, bond_b_;
  std::vector<double> bond_k_, bond_zeta_, bond_c_, bond_rest_;
  // Per body, empty without bonds: the bond force at the last substep (N/m), and (derived from
  // the bonds by index_bonds()) whether the body is stepped in substeps.
  std::vector<double> bond_fx_, bond_fy_;
  std::vector<std::uint8_t> bsub_;
  std::vector<std::uint32_t> sub_bodies_;  // bodies with bonds, ascending (derived)
  std::vector<std::uint32_t> excl_a_, excl_b_;  // body pairs kept out of contact
  // Derived (rebuilt on load): each body's bond and exclusion partners, kept out of contact.
  std::vector<std::uint32_t> partner_begin_, partner_;
  int substeps_ = 1;
  bool damped_bonds_ = false;  // some bond has a dashpot (derived from bond_c_)
  double bond_elastic_ = 0;  // J/m

  // Per-chunk partial sums (fixed chunking keeps them thread-count independent).
  struct Partial {
    double elastic = 0, damp = 0, fric = 0, max_ratio = 0, sum_ratio = 0, ke_t = 0, ke_r = 0, pe = 0, work = 0;
    std::int64_t touching = 0;
    double max_disp2 = 0;
    int bad = -1;
    bool finite = true;
    std::int64_t skipped = 0;  // frozen bodies the first half-kick skipped
  };
  std::vector<Partial> partial_;
  std::vector<PairConsts> pair_consts_;
  std::vector<double> pair_soa_;  // the same, pair-major, for the vectorised pass

  bool prepared_ = false;
  bool balance_started_ = false;  // the energy balance has its reference: later changes rebase it
  bool forces_valid_ = false;
  bool need_rebuild_ = true;
  bool rolling_on_ = false;
  bool any_frozen_ = false;  // some body is frozen and skip_frozen_runs_ is on (prepare(), load())
  bool skip_frozen_runs_ = true;
  std::int64_t frozen_skipped_ = 0;
  bool keep_contact_forces_ = true;
  bool contact_forces_kept_ = false;  // ct_out_ holds the last force evaluation's
  bool forces_cleared_ = false;  // the first half-kick zeroed bforce_ after using it
  // skin_, skin_cap_: those the contact list's disk-disk and disk-capsule pairs were built with.
  double dt_ = 0, dt_crit_ = 0, skin_ = 0, skin_cap_ = 0;
  double growth_ = 0;  // largest radius growth since the last rebuild, m
  double time_ = 0;
  Energy energy_;
  double energy_offset_ = 0;  // mechanical energy at the start, adjusted on control changes
  double energy_floor_ = 0;
  double energy_min_ = 0;  // lowest mechanical energy less work in, relative to the offset (J/m)
  StepCounters counters_;
  Status status_;
};

}  // namespace dem
