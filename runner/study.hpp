// Study files (TOML): sections of single values, a [sweep] of lists whose Cartesian product
// (with zipped groups and replicate seeds) is the set of jobs, and the job identity: the
// XXH3-128 hash of the job's canonical parameters (every key, resolved, as JSON with sorted
// keys and shortest round-trip numbers) plus the engine's physics version.
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <stdexcept>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "runner/wheel_job.hpp"

namespace runner {

using ParamValue = std::variant<double, long long, bool, std::string, std::vector<double>, std::vector<std::string>>;

struct ParamDef {
  enum class Kind { number, integer, boolean, text, numbers, texts };
  std::string section, key;
  Kind kind = Kind::number;
  std::string unit, help;
  double lo = 0, hi = 0;         // numbers and integers: the allowed range ...
  bool lo_open = false, hi_open = false;  // ... with open or closed ends
  std::vector<std::string> choices;       // text: the allowed words (empty: free text)
  bool preset = false;                    // left out: the fidelity preset's value
  // Keys added after job identities were first published leave the identity alone at this
  // value: the canonical parameters omit them, so earlier jobs keep their identity.
  std::optional<ParamValue> neutral;
  std::function<void(WheelInputs&, const ParamValue&)> set;
  std::function<ParamValue(const WheelInputs&)> get;
  bool sweepable() const { return kind != Kind::numbers && kind != Kind::texts; }
};

// Every key a study may set, in the order the reference lists them.
const std::vector<ParamDef>& param_defs();
const ParamDef* find_param(const std::string& key);
// The reference of every section and key with units, ranges and defaults.
std::string study_reference();

// A bad study file: the message names the file, the line, the key, the value and what is allowed.
struct StudyError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct StudyJob {
  std::string identity;     // 32 hex digits
  std::string params;       // canonical JSON
  std::string label;        // the swept values, "slip=0.3 gravity=1.63"
  double cost = 0;          // relative cost estimate (elements x steps, arbitrary units)
};

struct Study {
  std::string name, description, fidelity;
  std::vector<std::string> swept;  // the [sweep] keys, "seed" for replicates
  std::string text;         // the file as given
  std::vector<StudyJob> jobs;
};

// A sweep that expands to more jobs than this is refused (`study add --max-jobs` raises it):
// a slip of the keyboard in a sweep list should not queue ten million jobs.
inline constexpr std::size_t kDefaultMaxJobs = 100000;
// Re-reading a study already stored: it was accepted once, under whatever limit was set then.
inline constexpr std::size_t kNoJobLimit = static_cast<std::size_t>(-1);
// A study file is a few kilobytes; a larger file than this is refused unread.
inline constexpr std::size_t kMaxStudyBytes = std::size_t{8} << 20;

// Parses, validates and expands; throws StudyError. source names the text in messages.
Study parse_study(const std::string& text, const std::string& source, std::size_t max_jobs = kDefaultMaxJobs);
Study load_study(const std::string& path, std::size_t max_jobs = kDefaultMaxJobs);

// The canonical JSON of a job and its identity.
std::string canonical_params(const WheelInputs& resolved);
std::string job_identity(const std::string& canonical);
// Back from canonical JSON to inputs (every key present). Throws std::invalid_argument.
WheelInputs inputs_from_params(const std::string& canonical);
// Every key's value as a study file writes it (numbers in shortest form, strings quoted).
std::map<std::string, std::string> param_texts(const WheelInputs& in);

}  // namespace runner
