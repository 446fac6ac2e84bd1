// The one thread pool. parallel_for hands out indices dynamically; each worker has a stable id in
// [0, size()) so callers can keep per-thread state (an mjData, a render context) without locks.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace offroad {

class ThreadPool {
 public:
  /// `threads` workers (at least 1). The calling thread does not work; it waits.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()); }
  /// Runs body(index, worker) for index in [0, n). Returns when all are done. If a body throws, the
  /// remaining indices still run and the first exception is rethrown here.
  void parallel_for(size_t n, const std::function<void(size_t index, int worker)>& body);

 private:
  void worker_loop(int id);
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(size_t, int)>* body_ = nullptr;
  size_t next_ = 0, count_ = 0, finished_ = 0;
  size_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

/// Number of hardware threads (at least 1).
int hardware_threads();

}  // namespace offroad
