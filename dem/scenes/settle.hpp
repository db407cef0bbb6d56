// Settling a packed bed to rest: dynamic relaxation with kinetic damping (every body is
// stopped whenever the total kinetic energy passes a peak, once a first collapse is over), checked against the two
// criteria of PAPER.md §2.1 step 5: kinetic energy and the mean unbalanced-force ratio.
#pragma once

#include <cstdint>
#include <functional>

#include "dem/world.hpp"

namespace dem::scenes {

struct SettleCriteria {
  // Kinetic energy over the energy that lifts every free body by one mean element diameter
  // against gravity (against the elastic energy when gravity is zero).
  double kinetic_ratio = 1e-4;
  // Mean |net force| on the free bodies over the mean |contact force| (PFC's ratio).
  double unbalanced_ratio = 1e-2;
  std::int64_t max_steps = 400000;  // (a bed's settling budget: see settle_budget in bed.hpp)
  int check_every = 1000;       // steps between checks of the criteria
  // After the first collapse (kinetic energy down to a tenth of its peak): local damping
  // (World::damp_local) with this alpha, and/or stopping every body at each peak of the
  // total kinetic energy (Cundall's kinetic damping). On a 1,000-clump bed local damping
  // alone reached the criteria first; the two together stall at an unbalanced ratio of 1 %.
  double local_damping = 0.7;
  bool kinetic_damping = false;
  // Damp from the first step: for a bed already collapsed, whose kinetic energy may never fall
  // to a tenth of the highest it is seen at.
  bool damp_from_start = false;
};

struct SettleResult {
  std::int64_t steps = 0;
  double kinetic_ratio = 0;
  double unbalanced_ratio = 0;
  int quenches = 0;
  bool settled = false;
};

// The two ratios of the current state.
double kinetic_ratio(const World& w);
double unbalanced_force_ratio(const World& w);

// Steps w until both ratios are below the criteria (checked every check_every steps) or
// max_steps have run; on_check sees the result so far at every check. Throws
// std::runtime_error when the world stops (its reason named).
// before_step(w, steps done) runs before every step (forces that follow the grains).
SettleResult settle(World& w, const SettleCriteria& c, const std::function<void(const SettleResult&)>& on_check = {},
                    const std::function<void(World&, std::int64_t)>& before_step = {});

}  // namespace dem::scenes
