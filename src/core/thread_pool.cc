#include "core/thread_pool.h"

#include <algorithm>
#include <chrono>
#include <utility>

namespace offroad {

namespace {

// How long a worker that has run out of indices polls for the next job before it sleeps. The
// planners' optimiser iterations are ~1 ms apart with a few tens of microseconds of serial work in
// between (weights, refits); a futex wake-up on these VMs costs about as much again, per worker.
constexpr auto kSpinTime = std::chrono::microseconds(50);

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Polls done() until it holds or kSpinTime has passed; returns done().
template <typename Done>
bool spin_until(Done done) {
  const auto deadline = std::chrono::steady_clock::now() + kSpinTime;
  for (int i = 0;; ++i) {
    if (done()) return true;
    cpu_relax();
    if ((i & 63) == 63 && std::chrono::steady_clock::now() > deadline) return done();
  }
}

}  // namespace

int hardware_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

ThreadPool::ThreadPool(int threads, Caller caller) : size_(std::max(1, threads)), caller_(caller) {
  const int first = caller_ == Caller::works ? 1 : 0;
  for (int i = first; i < size_; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
    stopping_.store(true, std::memory_order_relaxed);
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::parallel_for(size_t n, const std::function<void(size_t, int)>& body) {
  if (n == 0) return;
  {
    std::unique_lock lock(mutex_);
    // A worker still registered for the previous job reads body_ and count_ without the lock.
    done_.wait(lock, [&] { return active_ == 0; });
    body_ = &body;
    count_ = n;
    error_ = nullptr;
    next_.store(0, std::memory_order_relaxed);
    finished_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
  }
  wake_.notify_all();
  if (caller_ == Caller::works) work(0);
  const auto all_done = [&] { return finished_.load(std::memory_order_acquire) == n; };
  // A caller that worked has just run out of indices: the others finish within about one index.
  // A caller that only waits would take a core from its workers while it polled.
  if (!(caller_ == Caller::works && spin_until(all_done))) {
    std::unique_lock lock(mutex_);
    done_.wait(lock, all_done);
  }
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void ThreadPool::work(int id) {
  while (true) {
    const size_t index = next_.fetch_add(1, std::memory_order_relaxed);
    if (index >= count_) return;
    try {
      (*body_)(index, id);
    } catch (...) {
      std::lock_guard guard(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    if (finished_.fetch_add(1, std::memory_order_acq_rel) + 1 == count_) {
      std::lock_guard guard(mutex_);  // the caller may be between its predicate check and its wait
      done_.notify_all();
    }
  }
}

void ThreadPool::worker_loop(int id) {
  uint64_t seen = 0;
  while (true) {
    spin_until([&] {
      return generation_.load(std::memory_order_acquire) != seen || stopping_.load(std::memory_order_relaxed);
    });
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] { return stop_ || generation_.load(std::memory_order_relaxed) != seen; });
    if (stop_) return;
    seen = generation_.load(std::memory_order_relaxed);
    ++active_;
    lock.unlock();
    work(id);
    lock.lock();
    if (--active_ == 0) done_.notify_all();
  }
}

}  // namespace offroad
