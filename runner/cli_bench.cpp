// `regolith bench`: element-steps per second on settled dense beds, 1 and more threads.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "dem/scenes/bed.hpp"
#include "dem/scenes/packing.hpp"
#include "runner/bed_csv.hpp"
#include "runner/cli.hpp"
#include "runner/files.hpp"
#include "runner/json.hpp"
#include "runner/tbb_executor.hpp"

namespace runner {
namespace {

struct BenchOptions {
  std::string bed;         // a bed given as CSV, or a cached .bed, instead of the built ones
  bool law_given = false;  // any of --kn .. --gravity on the command line
  std::string export_bed;  // write the built bed as CSV
  long long steps = 0;     // 0: element_steps / elements
  dem::MaterialDef material;
  double kt_ratio = 1.0, gravity = 9.81, dt = 0;
  std::vector<int> elements{10000, 100000};
  std::vector<int> threads{1, 2};
  std::string shape = "both";
  double element_steps = 4e7;  // per measurement
  std::string format = "table";
  std::uint64_t seed = 1;
  std::string isa = "auto";
  double skin = 0;  // m; 0 = the world's own (automatic unless the bed fixed one)
};

struct BenchRow {
  int elements = 0;
  std::string shape;
  int threads = 0;
  long long steps = 0;
  double seconds = 0;
  double element_steps_per_s = 0;
  double steps_per_s = 0;
  double bytes_per_element = 0;
  double contacts_per_element = 0;
  long long rebuilds = 0;
  std::string state_hash;
  double setup_seconds = 0;
  std::string isa;
  double dt = 0, critical_dt = 0;
};

// A bed of the bed cache (KEY.bed, as regolith wheel and regolith run keep them), not a CSV.
bool cached_bed_file(const std::string& path) { return path.size() > 4 && path.compare(path.size() - 4, 4, ".bed") == 0; }

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

const char* isa_name(dem::KernelIsa isa) {
  switch (isa) {
    case dem::KernelIsa::avx512: return "avx512";
    case dem::KernelIsa::avx2: return "avx2";
    case dem::KernelIsa::scalar: return "scalar";
    case dem::KernelIsa::automatic: break;
  }
  return "auto";
}

void run_bench(const BenchOptions& opt) {
  const dem::KernelIsa isa = opt.isa == "avx512" ? dem::KernelIsa::avx512
                             : opt.isa == "avx2" ? dem::KernelIsa::avx2
                             : opt.isa == "scalar" ? dem::KernelIsa::scalar
                                                    : dem::KernelIsa::automatic;
  if (!dem::kernel_isa_supported(isa))
    throw std::runtime_error("--isa " + opt.isa + ": this CPU does not have it (choose auto, scalar" +
                             std::string(dem::kernel_isa_supported(dem::KernelIsa::avx2) ? ", avx2" : "") + ")");
  dem::set_kernel_isa(isa);
  std::vector<BenchRow> rows;
  std::vector<std::string> shapes;
  if (opt.shape == "disk" || opt.shape == "both") shapes.push_back("disk");
  if (opt.shape == "clump" || opt.shape == "both") shapes.push_back("clump");
  int max_threads = 1;
  for (int t : opt.threads) max_threads = std::max(max_threads, t);
  TbbExecutor setup_ex(max_threads);
  // The beds: one given as CSV, or one built per size and shape.
  struct Source {
    int elements;
    std::string shape;
  };
  std::vector<Source> sources;
  if (!opt.bed.empty()) {
    sources.push_back({0, cached_bed_file(opt.bed) ? "cached" : "given"});
  } else {
    for (int n : opt.elements)
      for (const std::string& shape : shapes) sources.push_back({n, shape});
  }
  if (!opt.export_bed.empty() && sources.size() != 1)
    throw std::invalid_argument("--export-bed writes one bed: give one --elements and --shape disk or clump");
  for (const Source& src : sources) {
    const std::string& shape = src.shape;
    const double t0 = now();
    const dem::World built = [&] {
      if (cached_bed_file(opt.bed)) {
        if (opt.law_given)
          throw std::invalid_argument("--bed " + opt.bed +
                                      " is a settled bed of the bed cache, which carries its own materials, gravity and step: "
                                      "--kn, --kt-ratio, --damping-ratio, --mu, --density, --dt and --gravity apply to a CSV bed");
        try {
          return dem::World::load(dem::scenes::Bed::load(read_file(opt.bed)).world);
        } catch (const std::runtime_error& e) {
          throw std::runtime_error("--bed " + opt.bed + ": " + e.what());
        }
      }
      if (!opt.bed.empty()) {
        dem::scenes::GivenBedSpec spec;
        spec.material = opt.material;
        spec.material.ks = opt.kt_ratio * opt.material.kn;
        spec.gravity = opt.gravity;
        spec.dt = opt.dt;
        return dem::scenes::bed_from_disks(read_bed_csv(opt.bed, "--bed"), spec, &setup_ex);
      }
      dem::scenes::DenseBedSpec spec;
      spec.elements = src.elements;
      spec.clumps = shape == "clump";
      spec.at_rest = true;
      spec.seed = opt.seed;
      if (opt.format != "json") std::fprintf(stderr, "building a settled bed of %d elements (%s)...\n", src.elements, shape.c_str());
      return dem::scenes::make_dense_bed(spec, &setup_ex);
    }();
    if (!opt.export_bed.empty()) {
      write_bed_csv(opt.export_bed, dem::scenes::bed_disks(built));
      if (opt.format != "json") std::fprintf(stderr, "wrote the bed's disks to %s\n", opt.export_bed.c_str());
    }
    const std::vector<std::uint8_t> bed = built.save();  // every thread count starts from these bytes
    const double setup = now() - t0;
    const int n = built.element_count();
    const long long steps = opt.steps > 0 ? opt.steps : std::max(10LL, static_cast<long long>(opt.element_steps / n));
    for (int t : opt.threads) {
      dem::World w = dem::World::load(bed);
      TbbExecutor ex(t);
      w.set_executor(&ex);
      w.keep_contact_forces(false);  // as a wheel drive steps: nothing here reads them
      if (opt.skin > 0) w.set_skin(opt.skin);
      const long long rebuilds0 = w.counters().rebuilds;
      w.run(5);  // warm the caches and the thread pool
      const double t1 = now();
      const dem::Status st = w.run(steps);
      const double sec = now() - t1;
      if (!st.ok()) throw std::runtime_error("bench bed stopped: " + st.message);
      BenchRow r;
      r.elements = w.element_count();
      r.shape = shape;
      r.threads = t;
      r.steps = steps;
      r.seconds = sec;
      r.element_steps_per_s = static_cast<double>(steps) * r.elements / sec;
      r.steps_per_s = static_cast<double>(steps) / sec;
      r.bytes_per_element = static_cast<double>(w.memory_bytes()) / r.elements;
      r.contacts_per_element = static_cast<double>(w.counters().touching) / r.elements;
      r.rebuilds = w.counters().rebuilds - rebuilds0;
      char h[24];
      std::snprintf(h, sizeof h, "%016llx", static_cast<unsigned long long>(w.state_hash()));
      r.state_hash = h;
      r.setup_seconds = setup;
      r.isa = isa_name(dem::kernel_isa());
      r.dt = w.dt();
      r.critical_dt = w.critical_dt();
      rows.push_back(r);
    }
  }
  if (opt.format == "json") {
    Json j;
    j.begin_object().key("runs").begin_array();
    for (const BenchRow& r : rows)
      j.begin_object()
          .field("elements", r.elements)
          .field("shape", r.shape)
          .field("threads", r.threads)
          .field("steps", r.steps)
          .field("seconds", r.seconds)
          .field("element_steps_per_s", r.element_steps_per_s)
          .field("steps_per_s", r.steps_per_s)
          .field("bytes_per_element", r.bytes_per_element)
          .field("contacts_per_element", r.contacts_per_element)
          .field("rebuilds", r.rebuilds)
          .field("state_hash", r.state_hash)
          .field("setup_seconds", r.setup_seconds)
          .field("isa", r.isa)
          .field("dt_s", r.dt)
          .field("critical_dt_s", r.critical_dt)
          .end_object();
    j.end_array().end_object();
    std::printf("%s\n", j.str().c_str());
    return;
  }
  std::printf("%9s %6s %7s %7s %16s %10s %10s %9s %8s %8s %9s %9s  %s\n", "elements", "shape", "threads", "steps",
              "element-steps/s", "steps/s", "bytes/elem", "contacts", "rebuilds", "isa", "dt", "crit dt", "state hash");
  for (const BenchRow& r : rows)
    std::printf("%9d %6s %7d %7lld %16.3e %10.1f %10.0f %9.2f %8lld %8s %9.3g %9.3g  %s\n", r.elements, r.shape.c_str(), r.threads,
                r.steps, r.element_steps_per_s, r.steps_per_s, r.bytes_per_element, r.contacts_per_element, r.rebuilds,
                r.isa.c_str(), r.dt, r.critical_dt, r.state_hash.c_str());
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Measure the engine's speed on settled dense beds (radius 0.25-1.0 mm, PAPER.md Table 2 contact\n"
      "parameters, gravity 9.81): element-steps per second, steps per second, bytes per element\n"
      "(arrays including contacts and history). Each bed is built once, saved, and every thread count\n"
      "starts from the same bytes; the state hash after the run shows the results are identical.\n"
      "Every bed is at rest before it is measured: disks are deposited and settled (on two threads about\n"
      "40 s for 10,000, 6 min for 100,000); 3-disk clumps are packed and settled as regolith bed does it\n"
      "(about 3 min for 10,000 elements); beds over 10,000 elements are settled tiles side by side.\n"
      "--export-bed keeps a bed to measure again with --bed.");
  cmd->add_option("--elements", opt->elements, "bed sizes in elements")->delimiter(',')->capture_default_str();
  cmd->add_option("--threads", opt->threads, "thread counts")->delimiter(',')->capture_default_str();
  cmd->add_option("--shape", opt->shape, "disk, clump (3-disk clumps) or both")
      ->check(CLI::IsMember({"disk", "clump", "both"}))
      ->capture_default_str();
  cmd->add_option("--element-steps", opt->element_steps, "work per measurement (steps = this / elements)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "seed of the bed")->capture_default_str();
  cmd->add_option("--isa", opt->isa,
                  "disk-disk force pass: auto (avx512 where the CPU has it, else scalar), scalar, or vectorised for avx2 "
                  "or avx512; every one gives the same bits")
      ->check(CLI::IsMember({"auto", "scalar", "avx2", "avx512"}))
      ->capture_default_str();
  cmd->add_option("--format", opt->format, "table or json")->check(CLI::IsMember({"table", "json"}));
  cmd->add_option("--steps", opt->steps, "steps per measurement (default: --element-steps / elements)")->check(CLI::PositiveNumber);
  cmd->add_option("--skin", opt->skin,
                  "Verlet skin, m (0 = automatic: from the fastest speeds at each rebuild, 0.05-0.4 x the smallest "
                  "radius); every skin gives the same motion, and a wider one trades rebuilds for candidate pairs")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--export-bed", opt->export_bed, "write the built bed's disks as CSV (x,y,radius,body), to run the same bed elsewhere");
  auto* bed = cmd->add_option("--bed", opt->bed,
                              "measure on this bed instead: CSV of x,y,radius[,body] in m (walls left, right and below at its "
                              "bounding box; one material for grains and walls, from the flags below), or a settled bed of the "
                              "bed cache, KEY.bed (the bed a wheel job drives on, with its own materials, gravity and step: "
                              "regolith wheel --format json names its bed_key)");
  std::vector<CLI::Option*> law;
  const auto given = [&](const char* name, double& v, const char* help) {
    law.push_back(cmd->add_option(name, v, help)->needs(bed)->capture_default_str());
  };
  given("--kn", opt->material.kn, "with --bed: normal stiffness, N/m per m");
  given("--kt-ratio", opt->kt_ratio, "with --bed: tangential / normal stiffness");
  given("--damping-ratio", opt->material.damping_ratio, "with --bed: normal damping, fraction of critical (the tangential one too)");
  given("--mu", opt->material.friction, "with --bed: friction coefficient");
  given("--density", opt->material.density, "with --bed: grain density, kg/m^3 (disk masses: rho pi r^2 per m)");
  given("--dt", opt->dt, "with --bed: time step, s (0: 0.2 of the critical step)");
  given("--gravity", opt->gravity, "with --bed: gravity, m/s^2 downwards");
  cmd->callback([opt, law] {
    for (const CLI::Option* o : law) opt->law_given |= o->count() > 0;
    opt->material.damping_ratio_t = opt->material.damping_ratio;
    run_bench(*opt);
  });
}

}  // namespace runner
