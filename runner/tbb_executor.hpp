// The engine's executor on oneTBB: tasks run in this executor's own arena, so a job never
// uses more threads than it was given.
#pragma once

#include <memory>

#include <tbb/task_arena.h>

#include "dem/executor.hpp"

namespace runner {

// The number of cores this process may use (oneTBB's view of the affinity mask).
int default_threads();

class TbbExecutor final : public dem::Executor {
 public:
  explicit TbbExecutor(int threads);
  ~TbbExecutor() override;
  void run_tasks(std::size_t n_tasks, dem::TaskRef fn) override;
  int concurrency() const override { return threads_; }

 private:
  int threads_;
  std::unique_ptr<tbb::task_arena> arena_;
};

}  // namespace runner
