// `regolith converge`: one scene run over a ladder of fidelity levels (the presets, and
// one-knob-at-a-time variations around one of them), each level's cost and its deviation
// from a reference level for every quantity, with the replicates' scatter beside it so that
// noise is not read as bias, and a Richardson estimate of the converged value where three
// levels lie on one refinement path.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fitting/fit.hpp"
#include "runner/analysis.hpp"
#include "runner/study.hpp"

namespace runner {

struct LadderSpec {
  std::vector<std::string> presets{"draft", "standard", "paper"};
  std::string around = "draft";      // the preset the variations start from
  std::vector<std::string> vary;     // "key=v1,v2": one level per value, that key set around `around`
  std::vector<double> slips{0.2, 0.6};
  int replicates = 2;                // beds (seeds) per slip and level
};

struct Level {
  std::string name;    // "standard", or "draft stiffness_scale=0.4"
  std::string preset;  // the fidelity it runs at
  std::string knob;    // the varied key; empty for a preset level
  double value = 0;    // its value
  double h = 0, target = 0;  // position on its refinement path and the target's; h 0 when none
  Study study;         // the level's jobs
};

// The ladder from a study file describing one scene (no [sweep]: slips and replicates come
// from the spec). Throws StudyError naming the file (and the level) when a level cannot run.
// notes: what the user should know (a preset knob the file sets holds at every level).
std::vector<Level> converge_ladder(const std::string& text, const std::string& source, const LadderSpec& spec,
                                   std::vector<std::string>* notes = nullptr);

// Where a key's value sits on its refinement path, and where on that path the scene it
// approximates lies: size_scale (target 1, the seed's grains), 1 / stiffness_scale (target 1,
// Table 2), speed_scale (target 1, 5 rpm), sqrt(density_scale) (target 1, the real density:
// density s acts like a wheel sqrt(s) times faster), dt_safety (target 0, exact integration),
// 1 / travel (target 0, the steady state); nullopt for keys without one.
struct Refinement {
  double h = 0, target = 0;
};
std::optional<Refinement> refinement(const std::string& key, double value);

// Richardson extrapolation through the three points nearest the target of f(h) = f0 + C h^p
// (p from the three, any spacing), evaluated at the target. The estimate is refused, with the
// reason, when the points do not converge monotonically, when the order is below 0.3 (no
// clear convergence), when a level sits at the target already, or when the finest step is
// within twice its standard error (se, optional, one per point).
struct Extrapolation {
  double value = 0, order = 0;
  std::string why;  // set when there is no estimate
  bool ok() const { return why.empty(); }
};
Extrapolation richardson(std::vector<double> h, std::vector<double> f, double target = 0, std::vector<double> se = {});

// The two-sided 95 % point of Student's t with dof degrees of freedom (dof < 1: the normal's).
double t95(int dof);

// The quantities `--quantities` names: dp (DP/W), torque (T/(W r)), sinkage, or the fit names.
std::vector<fitting::Quantity> converge_quantities(const std::string& list);

struct LevelCost {
  int done = 0, total = 0;
  double wall_s = 0;         // mean wall time per finished job (building or waiting for its bed included), s
  double element_steps = 0;  // mean elements x steps per finished job
  double memory_mb = 0;      // largest engine memory of its jobs, MB
};

struct Cell {        // one level, slip and quantity
  int n = 0;         // finished replicates
  double mean = 0, scatter = 0, se = 0;  // scatter: their sample sd (NaN for one); se of the mean
  // From the reference: the deviation, relative to the reference's largest |mean| over the
  // slips, its standard error (from the per-bed differences when both levels ran the same
  // seeds, else combined), z = deviation / that, and the 95 % point z must pass to be a bias.
  double deviation = 0, relative = 0, se_deviation = 0, z = 0, z95 = 0;
  bool paired = false;
};

struct ConvergeTable {
  std::vector<Level> levels;
  std::vector<fitting::Quantity> quantities;
  std::vector<double> slips;
  int reference = 0;               // index of the reference level
  std::vector<LevelCost> cost;     // per level
  std::vector<std::vector<std::vector<Cell>>> cells;  // [level][slip][quantity]
  std::vector<double> error;       // per level: RMS of the relative deviations (NaN if any cell is missing)
  struct Path {
    std::string name;              // "presets" or the varied key
    double target = 0;             // where on the path the scene it approximates lies
    std::vector<int> levels;       // on the path, finest last
    std::vector<std::vector<Extrapolation>> estimate;  // [slip][quantity]
  };
  std::vector<Path> paths;
};

ConvergeTable converge_table(std::vector<Level> levels, const Loaded& loaded, const std::vector<fitting::Quantity>& qs,
                             const std::vector<double>& slips, int reference);

std::string converge_csv(const ConvergeTable& t);
std::string converge_text(const ConvergeTable& t);
std::string converge_json(const ConvergeTable& t);

}  // namespace runner
