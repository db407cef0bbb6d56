// oneTBB executor. Each call splits its tasks into one contiguous block per thread, and a
// thread takes the block of its own arena slot first: the same thread then works on the same
// bodies and contacts call after call, so their cache lines stay in its core's caches
// instead of moving between cores (which costs more than the work on some multi-die CPUs).
// A thread that finds its block taken helps with the others, so no block waits on a thread
// that did not join.
#include "runner/tbb_executor.hpp"

#include <algorithm>
#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>

#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace runner {

int default_threads() { return tbb::info::default_concurrency(); }

TbbExecutor::TbbExecutor(int threads) : threads_(threads) {
  if (threads < 1) throw std::invalid_argument("threads = " + std::to_string(threads) + ": must be >= 1");
  arena_ = std::make_unique<tbb::task_arena>(threads);
}

TbbExecutor::~TbbExecutor() = default;

void TbbExecutor::run_tasks(std::size_t n_tasks, dem::TaskRef fn) {
  // At most kMaxBlocks blocks, so that their flags live on the stack: the step allocates nothing.
  constexpr std::size_t kMaxBlocks = 256;
  const std::size_t blocks = std::min({static_cast<std::size_t>(threads_), n_tasks, kMaxBlocks});
  if (blocks <= 1) {
    for (std::size_t t = 0; t < n_tasks; ++t) fn(t);
    return;
  }
  std::atomic<bool> taken[kMaxBlocks];
  for (std::size_t b = 0; b < blocks; ++b) taken[b].store(false, std::memory_order_relaxed);
  const auto run_block = [&](std::size_t b) {
    for (std::size_t t = b * n_tasks / blocks; t < (b + 1) * n_tasks / blocks; ++t) fn(t);
  };
  arena_->execute([&] {
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t) {
      const int slot = tbb::this_task_arena::current_thread_index();
      const std::size_t me = slot >= 0 ? static_cast<std::size_t>(slot) % blocks : 0;
      for (std::size_t k = 0; k < blocks; ++k) {
        const std::size_t b = (me + k) % blocks;
        if (!taken[b].exchange(true)) run_block(b);
      }
    }, tbb::static_partitioner());
  });
}

}  // namespace runner
