// The two half-kicks of velocity Verlet over a chunk of bodies, written without branches so
// that the compiler vectorises them, and compiled for the instruction set the force pass
// uses (set_kernel_isa). Every operation is the one the scalar step did, on the same values
// in the same order, so every instruction set gives the same bits. The sums that need an
// order are taken in a fixed one: the kinetic and potential energy in eight lanes of bodies
// (lane_sums.hpp), the work on prescribed axes in body order.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dem {

struct DiskRecord;

// A body's contact force (N/m) and torque about its centre (N m/m), as the force pass sums
// them: one 32-byte record, so that adding a contact into a body is one vector load, add and
// store. The fourth lane stays 0.
struct alignas(32) ForceRecord {
  double fx = 0, fy = 0, tq = 0, pad = 0;
};

// Raw views of the body arrays (see contact_forces.cpp on aliasing).
struct BodyArrays {
  double* __restrict x;
  double* __restrict y;
  double* __restrict a;
  double* __restrict vx;
  double* __restrict vy;
  double* __restrict w;
  ForceRecord* __restrict f;  // contact force and torque; the first half-kick clears them
  const double* __restrict m;
  const double* __restrict inertia;
  const double* __restrict inv_m;
  const double* __restrict inv_i;
  const double* __restrict ex;  // constant body force; nullptr when none
  const double* __restrict ey;
  const std::uint8_t* __restrict fix;
  const std::uint8_t* __restrict sub;  // moved by the bond substeps, skipped here; nullptr when none
  // Some body is frozen (World::freeze): runs of kFrozenRun bodies that are all frozen are
  // skipped (see kFrozenRun).
  bool any_frozen = false;
};

// A frozen body sits at rest (+0 speeds) with every axis fixed and no gravity, so the
// half-kicks leave it as it is (x + dt 0 is x: World::freeze has made a -0 coordinate +0,
// and a frozen body has no servo), its energy and work terms are zeros that no
// sum sees, and placing its elements writes the records they already hold; the largest
// displacement since the last rebuild cannot come from it either, since it froze at a rebuild
// and has not moved since. So the passes skip every run of kFrozenRun bodies (counted from the
// chunk's first, a multiple of it) that are all frozen, and give the same bits. The first
// half-kick still clears their forces, which the force pass adds into from free neighbours.
inline constexpr std::size_t kFrozenRun = 64;

struct StepConsts {
  double h, dt, gx, gy;  // half step, step (s), gravity (m/s^2)
};

struct HalfKickSums {
  double work = 0;  // of the contact forces on prescribed axes, J/m
  double ke_t = 0, ke_r = 0, pe = 0;  // second half only
  bool finite = true;
  std::int64_t skipped = 0;  // first half: frozen bodies skipped (kFrozenRun)
};

// First half-kick and drift of bodies [b0, b1) (the bond-substepped ones stay as they are); it
// clears their contact forces once it has used them.
void first_half_kick_drift(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1, HalfKickSums& s);
// Second half-kick of bodies [b0, b1), with their kinetic and potential energy.
void second_half_kick(const BodyArrays& B, const StepConsts& k, std::size_t b0, std::size_t b1, HalfKickSums& s);
// What placing a chunk found: the largest squared displacement of an element since the last
// rebuild, and whether any element is outside the domain (or not a number).
struct PlaceCheck {
  double max_disp2 = 0;
  bool any_out = false;
};
struct Domain {
  double xmin, xmax, ymin, ymax;
};

// Bodies [b0, b1) that each hold one disk at their centre, disks e0, e0 + 1, ...: each disk's
// record takes its body's position and velocity (its radius stays). The check reads each
// disk's centre at the last rebuild from xref[e], yref[e].
PlaceCheck place_centred(const BodyArrays& B, DiskRecord* disk, std::size_t b0, std::size_t b1, std::size_t e0,
                         const double* xref, const double* yref, const Domain& box);

// Where each element sits on its body: elements [first[b], first[b + 1]) are body b's, element
// e belongs to body[e], at offset (lx[e], ly[e]) from the body's centre at angle 0, and had its
// centre at (xref[e], yref[e]) at the last rebuild.
struct ElementLayout {
  const std::uint32_t* __restrict first;
  const std::uint32_t* __restrict body;
  const double* __restrict lx;
  const double* __restrict ly;
  const double* __restrict xref;
  const double* __restrict yref;
};

// Bodies [b0, b1) of any shape: each element's record takes its place x = X + R(a) l, with the
// C library's sine and cosine of the body's angle, and its body's position and velocity. A
// body's single disk at its centre lands exactly on it, as place_centred puts it.
PlaceCheck place_rotated(const BodyArrays& B, DiskRecord* disk, std::size_t b0, std::size_t b1, const ElementLayout& L,
                         const Domain& box);

}  // namespace dem
