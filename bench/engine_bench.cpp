// Engine step throughput on settled dense beds; counters report element-steps per second.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <utility>

#include "dem/scenes/packing.hpp"
#include "runner/tbb_executor.hpp"

namespace {

const std::vector<std::uint8_t>& bed(int elements, bool clumps) {
  static std::map<std::pair<int, bool>, std::vector<std::uint8_t>> cache;
  auto& b = cache[{elements, clumps}];
  if (b.empty()) {
    dem::scenes::DenseBedSpec spec;
    spec.elements = elements;
    spec.clumps = clumps;
    spec.at_rest = true;
    runner::TbbExecutor ex(2);
    b = dem::scenes::make_dense_bed(spec, &ex).save();
  }
  return b;
}

void BM_Step(benchmark::State& state) {
  const int elements = static_cast<int>(state.range(0));
  const bool clumps = state.range(1) != 0;
  const int threads = static_cast<int>(state.range(2));
  dem::World w = dem::World::load(bed(elements, clumps));
  runner::TbbExecutor ex(threads);
  w.set_executor(&ex);
  for (auto _ : state) {
    const dem::Status s = w.step();
    if (!s.ok()) state.SkipWithError(s.message.c_str());
  }
  state.counters["element_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * w.element_count(), benchmark::Counter::kIsRate);
  state.counters["bytes_per_element"] = static_cast<double>(w.memory_bytes()) / w.element_count();
}

}  // namespace

BENCHMARK(BM_Step)
    ->ArgNames({"elements", "clumps", "threads"})
    ->Args({10000, 0, 1})
    ->Args({10000, 0, 2})
    ->Args({10000, 1, 1})
    ->Args({10000, 1, 2})
    ->Args({100000, 0, 1})
    ->Args({100000, 0, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
