#pragma once
// A fixed pool of worker threads that runs the core's parallel loops (drape::Executor).
//
// Each run() is one fork-join: the calling thread takes tasks too, and returns once every task
// is done and every worker has left the job. Workers spin briefly between jobs, because a step
// is a rapid series of short jobs, then sleep on a condition variable.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "drape/core/parallel.hpp"

namespace drape {

class ThreadPool final : public Executor {
 public:
  // threads: total concurrency including the calling thread (>= 1).
  explicit ThreadPool(int threads);
  ~ThreadPool() override;
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int concurrency() const override { return static_cast<int>(m_workers.size()) + 1; }
  // Not reentrant: one thread at a time may call run() (the simulation thread).
  void run(int tasks, void* context, void (*task)(void*, int)) override;

 private:
  void work();
  void worker_loop();

  std::vector<std::thread> m_workers;
  // The current job; written by run() before m_generation is bumped (release).
  void* m_context = nullptr;
  void (*m_task)(void*, int) = nullptr;
  int m_tasks = 0;
  std::atomic<int> m_next{0};      // next task index to take
  std::atomic<int> m_finished{0};  // workers done with the current generation
  std::atomic<std::uint64_t> m_generation{0};
  std::atomic<bool> m_stop{false};
  std::mutex m_mutex;
  std::condition_variable m_wake;
};

}  // namespace drape
