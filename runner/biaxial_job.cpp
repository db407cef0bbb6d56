#include "runner/biaxial_job.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <stdexcept>
#include <vector>

#include "runner/flat_json.hpp"
#include "runner/json.hpp"
#include "runner/study.hpp"

namespace runner {
namespace {

// Every field of a queued test, by its key in the parameters.
struct Field {
  const char* key;
  std::function<double&(BiaxialJob&)> number;
};

const std::vector<Field>& number_fields() {
  using J = BiaxialJob;
  static const std::vector<Field> f{
      {"bed.damping", [](J& j) -> double& { return j.bed.damping; }},
      {"bed.density", [](J& j) -> double& { return j.bed.density; }},
      {"bed.dt_safety", [](J& j) -> double& { return j.bed.dt_safety; }},
      {"bed.friction", [](J& j) -> double& { return j.bed.friction; }},
      {"bed.grading_bottom", [](J& j) -> double& { return j.bed.grading_bottom; }},
      {"bed.grading_surface", [](J& j) -> double& { return j.bed.grading_surface; }},
      {"bed.kinetic_ratio", [](J& j) -> double& { return j.bed.kinetic_ratio; }},
      {"bed.kn", [](J& j) -> double& { return j.bed.kn; }},
      {"bed.ks", [](J& j) -> double& { return j.bed.ks; }},
      {"bed.rolling_friction", [](J& j) -> double& { return j.bed.rolling_friction; }},
      {"bed.size_scale", [](J& j) -> double& { return j.bed.size_scale; }},
      {"bed.unbalanced_ratio", [](J& j) -> double& { return j.bed.unbalanced_ratio; }},
      {"bed.wall_friction", [](J& j) -> double& { return j.bed.wall_friction; }},
      {"sample_gravity", [](J& j) -> double& { return j.sample_gravity; }},
      {"test.consolidation_tolerance", [](J& j) -> double& { return j.test.consolidation_tolerance; }},
      {"test.height", [](J& j) -> double& { return j.test.height; }},
      {"test.inertial_number", [](J& j) -> double& { return j.test.inertial_number; }},
      {"test.max_consolidation_strain", [](J& j) -> double& { return j.test.max_consolidation_strain; }},
      {"test.max_strain", [](J& j) -> double& { return j.test.max_strain; }},
      {"test.membrane.bond_damping", [](J& j) -> double& { return j.test.membrane.bond_damping; }},
      {"test.membrane.bond_stiffness", [](J& j) -> double& { return j.test.membrane.bond_stiffness; }},
      {"test.membrane.damping_ratio", [](J& j) -> double& { return j.test.membrane.damping_ratio; }},
      {"test.membrane.density", [](J& j) -> double& { return j.test.membrane.density; }},
      {"test.membrane.friction", [](J& j) -> double& { return j.test.membrane.friction; }},
      {"test.membrane.kn", [](J& j) -> double& { return j.test.membrane.kn; }},
      {"test.membrane.ks", [](J& j) -> double& { return j.test.membrane.ks; }},
      {"test.membrane.radius", [](J& j) -> double& { return j.test.membrane.radius; }},
      {"test.platen_kn", [](J& j) -> double& { return j.test.platen_kn; }},
      {"test.sigma3", [](J& j) -> double& { return j.test.sigma3; }},
      {"test.strain_rate", [](J& j) -> double& { return j.test.strain_rate; }},
      {"test.width", [](J& j) -> double& { return j.test.width; }},
  };
  return f;
}

// The integer and text fields (bed.gsd, bed.mass_model, bed.max_settle_steps, bed.seed,
// bed.shape_model, bed.shapes, test.membrane_disks, test.series_points) are written and
// read one by one below.

}  // namespace

BiaxialSetup resolve(const BiaxialJob& job) {
  dem::scenes::validate(job.test);
  if (!(job.sample_gravity > 0))
    throw std::invalid_argument("sample_gravity = " + json_number(job.sample_gravity) + " m/s^2 must be > 0: the sample settles in its mould");
  BedOptions bo = job.bed;
  bo.length = job.test.width;
  bo.depth = job.test.height;
  BiaxialSetup s;
  s.test = job.test;
  s.sample = dem::scenes::biaxial_sample_spec(job.test, bed_spec(bo, job.sample_gravity));
  s.key = dem::scenes::biaxial_key(s.test, s.sample);
  s.spec = dem::scenes::biaxial_canonical(s.test, s.sample);
  return s;
}

std::string canonical_params(const BiaxialJob& job) {
  if (!job.bed.templates.empty() || !job.bed.bed_csv.empty())
    throw std::invalid_argument("a biaxial test of user templates or of a given bed cannot be queued: use built-in shapes");
  BiaxialJob j = job;
  std::map<std::string, std::string> v;  // key -> JSON value; a map writes them sorted
  for (const Field& f : number_fields()) v[f.key] = json_number(f.number(j));
  const auto str = [](const std::string& s) {
    Json q;
    q.value(std::string_view(s));
    return q.str();
  };
  v["kind"] = str("biaxial");
  v["bed.gsd"] = str(j.bed.gsd);
  v["bed.mass_model"] = str(j.bed.mass_model);
  v["bed.shape_model"] = str(j.bed.shape_model);
  v["bed.max_settle_steps"] = std::to_string(j.bed.max_settle_steps);
  v["bed.seed"] = std::to_string(j.bed.seed);
  std::string shapes = "[";
  for (std::size_t k = 0; k < j.bed.shapes.size(); ++k) shapes += (k ? "," : "") + str(j.bed.shapes[k]);
  v["bed.shapes"] = shapes + "]";
  v["test.membrane_disks"] = std::to_string(j.test.membrane_disks);
  v["test.series_points"] = std::to_string(j.test.series_points);
  std::string out = "{";
  for (const auto& [key, value] : v) out += (out.size() > 1 ? "," : "") + str(key) + ":" + value;
  return out + "}";
}

bool is_biaxial_params(const std::string& canonical) {
  return canonical.find("\"kind\":\"biaxial\"") != std::string::npos;
}

BiaxialJob biaxial_job_from_params(const std::string& canonical) {
  BiaxialJob j;
  std::map<std::string, FlatValue> got;
  for (auto& [key, v] : read_flat_json(canonical)) got.emplace(key, std::move(v));
  const auto take = [&](const std::string& key) -> const FlatValue& {
    const auto it = got.find(key);
    if (it == got.end()) throw std::invalid_argument("biaxial job parameters are damaged: the key " + key + " is missing");
    return it->second;
  };
  const auto text = [&](const std::string& key) {
    const FlatValue& v = take(key);
    if (v.kind != FlatValue::Kind::string) throw std::invalid_argument("biaxial job parameters are damaged: " + key + " must be a string");
    return v.text;
  };
  if (text("kind") != "biaxial") throw std::invalid_argument("the job is not a biaxial test (kind '" + text("kind") + "')");
  for (const Field& f : number_fields()) f.number(j) = flat_number(f.key, take(f.key));
  j.bed.gsd = text("bed.gsd");
  j.bed.mass_model = text("bed.mass_model");
  j.bed.shape_model = text("bed.shape_model");
  j.bed.max_settle_steps = flat_integer("bed.max_settle_steps", take("bed.max_settle_steps"));
  const long long seed = flat_integer("bed.seed", take("bed.seed"));
  if (seed < 0) throw std::invalid_argument("biaxial job parameters are damaged: bed.seed must be >= 0");
  j.bed.seed = static_cast<unsigned long long>(seed);
  const FlatValue& shapes = take("bed.shapes");
  if (shapes.kind != FlatValue::Kind::list || std::count(shapes.quoted.begin(), shapes.quoted.end(), false) > 0)
    throw std::invalid_argument("biaxial job parameters are damaged: bed.shapes must be a list of strings");
  j.bed.shapes = shapes.items;
  j.test.membrane_disks = static_cast<int>(flat_integer("test.membrane_disks", take("test.membrane_disks")));
  j.test.series_points = static_cast<int>(flat_integer("test.series_points", take("test.series_points")));
  std::vector<std::string> known{"kind", "bed.gsd", "bed.mass_model", "bed.shape_model", "bed.max_settle_steps", "bed.seed",
                                 "bed.shapes", "test.membrane_disks", "test.series_points"};
  for (const Field& f : number_fields()) known.push_back(f.key);
  for (const auto& [key, v] : got)
    if (std::find(known.begin(), known.end(), key) == known.end())
      throw std::invalid_argument("biaxial job parameters are damaged: unknown key '" + key + "'");
  return j;
}

std::string job_identity(const BiaxialJob& job) {
  const BiaxialSetup s = resolve(job);
  return job_identity(canonical_params(job) + "\n" + s.spec);
}

db::BiaxialRow biaxial_row(const dem::scenes::BiaxialResult& r, const BiaxialSetup& setup, double seconds) {
  db::BiaxialRow row;
  row.key = setup.key;
  row.spec = setup.spec;
  row.numbers = {{"sigma3_Pa", r.sigma3},
                 {"peak_deviator_Pa", r.peak_deviator},
                 {"strain_at_peak", r.strain_at_peak},
                 {"e50_Pa", r.e50},
                 {"friction_angle_deg", r.friction_angle},
                 {"dilatancy_angle_deg", r.dilatancy_angle},
                 {"strain_rate_per_s", r.strain_rate},
                 {"inertial_number", r.inertial_number},
                 {"void_ratio", r.void_ratio},
                 {"platen_mismatch", r.platen_mismatch},
                 {"elements", static_cast<double>(r.elements)},
                 {"seconds", seconds}};
  row.series = dem::scenes::series_csv(r, false);
  return row;
}

}  // namespace runner
