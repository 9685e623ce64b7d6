#pragma once
// The seam through which the core runs work on several threads. The core owns no threads: the
// application passes an Executor (see server/app/thread_pool.hpp); without one, work runs on
// the calling thread. Results never depend on the number of threads: work is split into
// lattice rows whose arithmetic is the same however the rows are grouped.

namespace drape {

class Executor {
 public:
  virtual ~Executor() = default;
  // Number of tasks worth running at once.
  virtual int concurrency() const = 0;
  // Runs task(context, t) for t = 0 .. tasks-1, possibly in parallel, and returns when all are
  // done. Must not allocate.
  virtual void run(int tasks, void* context, void (*task)(void* context, int index)) = 0;
};

// Runs f(t) for t in [0, tasks) on executor (serially if it is null). f must outlive the call.
template <class F>
void parallel_for(Executor* executor, int tasks, F& f) {
  if (executor == nullptr || tasks <= 1) {
    for (int t = 0; t < tasks; ++t) f(t);
    return;
  }
  executor->run(tasks, &f, [](void* context, int index) { (*static_cast<F*>(context))(index); });
}

}  // namespace drape
