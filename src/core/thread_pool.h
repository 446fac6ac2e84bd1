// The one thread pool. parallel_for hands out indices dynamically; each worker has a stable id in
// [0, size()) so callers can keep per-thread state (an mjData, a render context) without locks.
//
// Dispatch cost matters for the planners, which call parallel_for once per optimiser iteration with
// ~1 ms of work: a worker that has just finished spins briefly (kSpin) for the next job before it
// sleeps on the condition variable, and a pool built with Caller::works runs share 0 of the work on
// the calling thread instead of waking a worker and sleeping. Measured in bench/planning_bench.cc.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace offroad {

class ThreadPool {
 public:
  /// waits: `threads` background workers with ids [0, threads); the caller sleeps until they are done.
  /// works: the calling thread is worker 0 and threads - 1 background workers are 1..threads-1. Use it
  /// only where the body does not care which OS thread it runs on (no thread-bound contexts), and
  /// always from the same caller.
  enum class Caller { waits, works };

  /// `threads` workers (at least 1).
  explicit ThreadPool(int threads, Caller caller = Caller::waits);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return size_; }

  /// Runs body(index, worker) for index in [0, n). Returns when all are done. If a body throws, the
  /// remaining indices still run and the first exception is rethrown here. One caller at a time.
  void parallel_for(size_t n, const std::function<void(size_t index, int worker)>& body);

 private:
  void worker_loop(int id);
  /// Takes indices of the current job until none are left.
  void work(int id);

  int size_ = 1;
  Caller caller_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  // The job. body_ and count_ change only under mutex_ while no worker is registered (active_ == 0),
  // so a registered worker reads them without the lock; next_ and finished_ are claimed lock-free.
  const std::function<void(size_t, int)>* body_ = nullptr;
  size_t count_ = 0;
  std::atomic<size_t> next_{0}, finished_{0};
  std::atomic<uint64_t> generation_{0};
  int active_ = 0;       ///< workers registered for the current job (under mutex_)
  bool stop_ = false;    ///< under mutex_
  std::atomic<bool> stopping_{false};
  std::exception_ptr error_;
};

/// Number of hardware threads (at least 1).
int hardware_threads();

}  // namespace offroad
