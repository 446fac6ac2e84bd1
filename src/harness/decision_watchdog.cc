#include "harness/decision_watchdog.h"

#include <chrono>
#include <condition_variable>
#include <ctime>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

namespace offroad {

namespace {

std::atomic<int> g_stuck{0};

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int stuck_decision_threads() { return g_stuck.load(); }

// Everything the helper touches: owned jointly by the watchdog and the helper thread, so a detached
// helper never outlives what it uses.
struct DecisionWatchdog::Shared {
  std::shared_ptr<Controller> controller;
  std::shared_ptr<const void> keep_alive;  // what the controller's EpisodeContext points into
  std::mutex mutex;
  std::condition_variable cv;
  std::optional<Observation> job;   ///< set by act(), taken by the helper
  bool busy = false;                ///< the helper is inside act()
  bool has_result = false;
  bool quit = false;
  bool abandoned = false;           ///< the watchdog gave up on the current call
  Decision result;
};

DecisionWatchdog::DecisionWatchdog(std::shared_ptr<Controller> controller, std::shared_ptr<const void> keep_alive) {
  if (g_stuck.load() >= kMaxStuckDecisions)
    throw TooManyStuckDecisions(std::to_string(g_stuck.load()) +
                                " controller decisions have not returned past their time limit and are still "
                                "running on abandoned threads; stopping instead of starting more");
  shared_ = std::make_shared<Shared>();
  shared_->controller = std::move(controller);
  shared_->keep_alive = std::move(keep_alive);
  std::thread([s = shared_] {
    std::unique_lock lock(s->mutex);
    while (true) {
      s->cv.wait(lock, [&] { return s->quit || s->job.has_value(); });
      if (s->quit) return;
      Observation observation = std::move(*s->job);
      s->job.reset();
      s->busy = true;
      lock.unlock();
      Decision d;
      const double cpu0 = thread_cpu_seconds();
      try {
        d.action = s->controller->act(observation);
      } catch (...) {
        // rethrown on the episode's thread, which records every fault of act() one way
        d.status = Status::failed;
        d.error = std::current_exception();
      }
      d.cpu_seconds = thread_cpu_seconds() - cpu0;
      lock.lock();
      s->busy = false;
      if (s->abandoned) {
        // returned after its deadline: nobody waits for it any more
        g_stuck.fetch_sub(1);
        return;
      }
      s->result = std::move(d);
      s->has_result = true;
      s->cv.notify_all();
    }
  }).detach();
}

DecisionWatchdog::~DecisionWatchdog() {
  if (!shared_) return;
  std::lock_guard lock(shared_->mutex);
  // an idle helper exits; a stuck one was marked abandoned and exits if it ever returns
  shared_->quit = true;
  shared_->cv.notify_all();
}

DecisionWatchdog::Decision DecisionWatchdog::act(const Observation& observation, double limit_s,
                                                 const std::atomic<bool>* abandon) {
  if (spent_) throw std::logic_error("DecisionWatchdog::act after a timed-out or abandoned decision");
  using Clock = std::chrono::steady_clock;
  Shared& s = *shared_;
  std::unique_lock lock(s.mutex);
  s.job = observation;
  s.has_result = false;
  s.cv.notify_all();
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limit_s));
  while (!s.has_result) {
    const auto slice = std::min(deadline, Clock::now() + std::chrono::milliseconds(50));
    s.cv.wait_until(lock, slice, [&] { return s.has_result; });
    if (s.has_result) break;
    const bool abandoning = abandon && abandon->load(std::memory_order_relaxed);
    if (!abandoning && Clock::now() < deadline) continue;
    Decision gave_up;
    gave_up.status = abandoning ? Status::abandoned : Status::timed_out;
    spent_ = true;
    s.quit = true;
    if (s.busy) {
      s.abandoned = true;
      g_stuck.fetch_add(1);
    }
    s.job.reset();
    s.cv.notify_all();
    return gave_up;
  }
  s.has_result = false;
  return std::move(s.result);
}

}  // namespace offroad
