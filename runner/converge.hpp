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
  double h = 0;        // position on its refinement path (0 = the converged limit); 0 when none
  Study study;         // the level's jobs
};

// The ladder from a study file describing one scene (no [sweep]: slips and replicates come
// from the spec). Throws StudyError naming the file (and the level) when a level cannot run.
// notes: what the user should know (a preset knob the file sets holds at every level).
std::vector<Level> converge_ladder(const std::string& text, const std::string& source, const LadderSpec& spec,
                                   std::vector<std::string>* notes = nullptr);

// Where a key's value sits on its refinement path, 0 being the limit the path converges to
// (size_scale and dt_safety themselves, 1 / stiffness_scale, speed_scale, the root of
// density_scale, 1 / travel); nullopt for keys without one.
std::optional<double> refinement_h(const std::string& key, double value);

// Richardson extrapolation through the three points nearest h = 0 of f(h) = f0 + C h^p
// (p from the three, any spacing). nullopt with the reason when the points do not converge
// monotonically.
struct Extrapolation {
  double value = 0, order = 0;
  std::string why;  // set when there is no estimate
  bool ok() const { return why.empty(); }
};
Extrapolation richardson(std::vector<double> h, std::vector<double> f);

// The quantities `--quantities` names: dp (DP/W), torque (T/(W r)), sinkage, or the fit names.
std::vector<fitting::Quantity> converge_quantities(const std::string& list);

struct LevelCost {
  int done = 0, total = 0;
  double wall_s = 0;         // mean wall time per finished job (its bed's build included), s
  double element_steps = 0;  // mean elements x steps per finished job
  double memory_mb = 0;      // largest engine memory of its jobs, MB
};

struct Cell {        // one level, slip and quantity
  int n = 0;         // finished replicates
  double mean = 0, scatter = 0, se = 0;  // scatter: their sample sd (NaN for one); se of the mean
  double deviation = 0, relative = 0, z = 0;  // from the reference; relative to its largest |mean|; in combined se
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
