// `regolith bench`: element-steps per second on settled dense beds, 1 and more threads.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dem/scenes/packing.hpp"
#include "runner/cli.hpp"
#include "runner/json.hpp"
#include "runner/tbb_executor.hpp"

namespace runner {
namespace {

struct BenchOptions {
  std::vector<int> elements{10000, 100000};
  std::vector<int> threads{1, 2};
  std::string shape = "both";
  double element_steps = 4e7;  // per measurement
  std::string format = "table";
  std::uint64_t seed = 1;
  std::string isa = "auto";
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
};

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
  for (int n : opt.elements)
    for (const std::string& shape : shapes) {
      dem::scenes::DenseBedSpec spec;
      spec.elements = n;
      spec.clumps = shape == "clump";
      spec.seed = opt.seed;
      const double t0 = now();
      if (opt.format != "json") std::fprintf(stderr, "building a settled bed of %d elements (%s)...\n", n, shape.c_str());
      const std::vector<std::uint8_t> bed = dem::scenes::make_dense_bed(spec, &setup_ex).save();
      const double setup = now() - t0;
      const long long steps = std::max(10LL, static_cast<long long>(opt.element_steps / n));
      for (int t : opt.threads) {
        dem::World w = dem::World::load(bed);
        TbbExecutor ex(t);
        w.set_executor(&ex);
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
        r.bytes_per_element = static_cast<double>(w.bytes_allocated()) / r.elements;
        r.contacts_per_element = static_cast<double>(w.counters().touching) / r.elements;
        r.rebuilds = w.counters().rebuilds - rebuilds0;
        char h[24];
        std::snprintf(h, sizeof h, "%016llx", static_cast<unsigned long long>(w.state_hash()));
        r.state_hash = h;
        r.setup_seconds = setup;
        r.isa = isa_name(dem::kernel_isa());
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
          .end_object();
    j.end_array().end_object();
    std::printf("%s\n", j.str().c_str());
    return;
  }
  std::printf("%9s %6s %7s %7s %16s %10s %10s %9s %8s %8s  %s\n", "elements", "shape", "threads", "steps",
              "element-steps/s", "steps/s", "bytes/elem", "contacts", "rebuilds", "isa", "state hash");
  for (const BenchRow& r : rows)
    std::printf("%9d %6s %7d %7lld %16.3e %10.1f %10.0f %9.2f %8lld %8s  %s\n", r.elements, r.shape.c_str(), r.threads,
                r.steps, r.element_steps_per_s, r.steps_per_s, r.bytes_per_element, r.contacts_per_element, r.rebuilds,
                r.isa.c_str(), r.state_hash.c_str());
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Measure the engine's speed on settled dense beds (radius 0.25-1.0 mm, PAPER.md Table 2 contact\n"
      "parameters, gravity 9.81): element-steps per second, steps per second, bytes per element\n"
      "(arrays including contacts and history). Each bed is built once, saved, and every thread count\n"
      "starts from the same bytes; the state hash after the run shows the results are identical.");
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
  cmd->callback([opt] { run_bench(*opt); });
}

}  // namespace runner
