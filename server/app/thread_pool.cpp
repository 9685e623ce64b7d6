#include "thread_pool.hpp"

#include <cassert>

namespace drape {
namespace {
constexpr int kSpinRounds = 4000;  // polls (pauses, then yields) before a worker sleeps: ~1-2 ms

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
}  // namespace

ThreadPool::ThreadPool(int threads) {
  assert(threads >= 1);
  for (int t = 1; t < threads; ++t) m_workers.emplace_back([this] { worker_loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop.store(true, std::memory_order_release);
  }
  m_wake.notify_all();
  for (std::thread& t : m_workers) t.join();
}

void ThreadPool::work() {
  for (int t = m_next.fetch_add(1, std::memory_order_relaxed); t < m_tasks;
       t = m_next.fetch_add(1, std::memory_order_relaxed)) {
    m_task(m_context, t);
  }
}

void ThreadPool::run(int tasks, void* context, void (*task)(void*, int)) {
  if (m_workers.empty() || tasks <= 1) {
    for (int t = 0; t < tasks; ++t) task(context, t);
    return;
  }
  m_context = context;
  m_task = task;
  m_tasks = tasks;
  m_next.store(0, std::memory_order_relaxed);
  m_finished.store(0, std::memory_order_relaxed);
  {
    // Under the mutex so that a worker about to sleep cannot miss the new generation.
    std::lock_guard<std::mutex> lock(m_mutex);
    m_generation.fetch_add(1, std::memory_order_release);
  }
  m_wake.notify_all();
  work();
  // Every worker acknowledges every generation, so none is still inside this job afterwards.
  // After a short spin, yield: a worker that shares this core must get to run.
  const int workers = static_cast<int>(m_workers.size());
  for (int spin = 0; m_finished.load(std::memory_order_acquire) < workers; ++spin) {
    if (spin < kSpinRounds / 16) {
      cpu_relax();
    } else {
      std::this_thread::yield();
    }
  }
}

void ThreadPool::worker_loop() {
  std::uint64_t seen = 0;
  for (;;) {
    std::uint64_t now = m_generation.load(std::memory_order_acquire);
    for (int spin = 0; now == seen && spin < kSpinRounds && !m_stop.load(std::memory_order_relaxed); ++spin) {
      if (spin < kSpinRounds / 16) {
        cpu_relax();
      } else {
        std::this_thread::yield();  // let the thread that posts the next job run if it shares this core
      }
      now = m_generation.load(std::memory_order_acquire);
    }
    if (now == seen) {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_wake.wait(lock, [&] {
        return m_stop.load(std::memory_order_acquire) || m_generation.load(std::memory_order_acquire) != seen;
      });
      now = m_generation.load(std::memory_order_acquire);
    }
    if (m_stop.load(std::memory_order_acquire)) return;
    seen = now;
    work();
    m_finished.fetch_add(1, std::memory_order_acq_rel);
  }
}

}  // namespace drape
