// The engine's only door to threads: a parallel-for over index ranges. The engine owns no
// threads; the runner hands it an executor (its TBB implementation lives in runner/).
#pragma once

#include <algorithm>
#include <cstddef>
#include <memory>
#include <type_traits>

namespace dem {

// A task body, called as fn(task): a reference to a callable that outlives the call, not a
// copy of it. (A std::function holding the step's lambdas allocated on every parallel region.)
class TaskRef {
 public:
  template <class Fn, class = std::enable_if_t<!std::is_same_v<std::decay_t<Fn>, TaskRef>>>
  TaskRef(const Fn& fn)  // NOLINT: converts from any callable, as std::function does
      : ctx_(std::addressof(fn)), call_([](const void* c, std::size_t t) { (*static_cast<const Fn*>(c))(t); }) {}
  void operator()(std::size_t task) const { call_(ctx_, task); }

 private:
  const void* ctx_;
  void (*call_)(const void*, std::size_t);
};

class Executor {
 public:
  virtual ~Executor() = default;
  // Calls fn(task) for every task in [0, n_tasks), in any order and on any thread, and returns
  // when all are done. Each task must write only to memory no other task touches.
  virtual void run_tasks(std::size_t n_tasks, TaskRef fn) = 0;
  virtual int concurrency() const = 0;
};

class SerialExecutor final : public Executor {
 public:
  void run_tasks(std::size_t n_tasks, TaskRef fn) override {
    for (std::size_t t = 0; t < n_tasks; ++t) fn(t);
  }
  int concurrency() const override { return 1; }
};

// Work is cut into chunks of a fixed size that does not depend on the thread count, and
// every reduction sums per-chunk partials in chunk order: that is what makes results
// bit-identical for any number of threads.
inline constexpr std::size_t kChunk = 2048;

inline std::size_t chunk_count(std::size_t n) { return (n + kChunk - 1) / kChunk; }

// fn(chunk, begin, end) over [0, n) in chunks of kChunk.
template <class Fn>
void for_chunks(Executor& ex, std::size_t n, Fn&& fn) {
  const std::size_t n_chunks = chunk_count(n);
  if (n_chunks == 0) return;
  if (n_chunks == 1 || ex.concurrency() == 1) {
    for (std::size_t c = 0; c < n_chunks; ++c) fn(c, c * kChunk, std::min(n, (c + 1) * kChunk));
    return;
  }
  const auto task = [&](std::size_t c) { fn(c, c * kChunk, std::min(n, (c + 1) * kChunk)); };
  ex.run_tasks(n_chunks, task);
}

// The chunks of two ranges as one set of tasks: fn1(chunk, begin, end) over [0, n1) and
// fn2(chunk, begin, end) over [0, n2), each with its own chunk numbers, all at once.
template <class Fn1, class Fn2>
void for_chunks(Executor& ex, std::size_t n1, Fn1&& fn1, std::size_t n2, Fn2&& fn2) {
  const std::size_t c1 = chunk_count(n1), n_chunks = c1 + chunk_count(n2);
  const auto task = [&](std::size_t k) {
    if (k < c1) fn1(k, k * kChunk, std::min(n1, (k + 1) * kChunk));
    else fn2(k - c1, (k - c1) * kChunk, std::min(n2, (k - c1 + 1) * kChunk));
  };
  if (n_chunks <= 1 || ex.concurrency() == 1) {
    for (std::size_t k = 0; k < n_chunks; ++k) task(k);
    return;
  }
  ex.run_tasks(n_chunks, task);
}

}  // namespace dem
