// oneTBB executor: one task per chunk, balanced by TBB's work stealing.
#include "runner/tbb_executor.hpp"

#include <stdexcept>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace runner {

TbbExecutor::TbbExecutor(int threads) : threads_(threads) {
  if (threads < 1) throw std::invalid_argument("threads = " + std::to_string(threads) + ": must be >= 1");
  arena_ = std::make_unique<tbb::task_arena>(threads);
}

TbbExecutor::~TbbExecutor() = default;

void TbbExecutor::run_tasks(std::size_t n_tasks, const std::function<void(std::size_t)>& fn) {
  arena_->execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n_tasks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t t = r.begin(); t != r.end(); ++t) fn(t);
    }, tbb::simple_partitioner());
  });
}

}  // namespace runner
