// A deadline for Controller::act(): the call runs on a helper thread that shares ownership of the
// controller, and the episode thread waits for it with a deadline. A decision that never returns (a
// deadlocked plugin, an endless loop) then ends its episode as controller_timeout instead of holding
// its worker - and the run - for ever.
//
// C++ cannot stop a thread safely, so a helper stuck past its deadline is detached and left running
// with its controller and its copy of the observation (both stay alive through its shared state).
// Each such helper is counted while it is stuck (stuck_decision_threads()); a helper that does
// return late uncounts itself and exits. Past kMaxStuckDecisions at once, DecisionWatchdog refuses
// to start (TooManyStuckDecisions): the run stops with that error rather than growing without bound.
#pragma once

#include <atomic>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>

#include "offroad/controller.h"

namespace offroad {

/// Helpers abandoned in an act() that has not returned, across the process.
int stuck_decision_threads();

/// Most stuck helpers tolerated at once before a new watchdog refuses to start.
constexpr int kMaxStuckDecisions = 8;

/// Thrown when kMaxStuckDecisions helpers are stuck: the controller hangs on every route, and more
/// episodes would only leak more threads. Not an episode outcome - it stops the run.
struct TooManyStuckDecisions : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class DecisionWatchdog {
 public:
  /// Starts the helper thread. `keep_alive` owns what the controller was given in reset() (the
  /// EpisodeContext's route and terrain): an abandoned act() may still read them after its episode
  /// has ended, so the helper shares their ownership until it returns. Throws TooManyStuckDecisions
  /// (see above).
  DecisionWatchdog(std::shared_ptr<Controller> controller, std::shared_ptr<const void> keep_alive);
  /// Stops and joins an idle helper; detaches a stuck one.
  ~DecisionWatchdog();
  DecisionWatchdog(const DecisionWatchdog&) = delete;
  DecisionWatchdog& operator=(const DecisionWatchdog&) = delete;

  enum class Status {
    done,        ///< act() returned: `action` is set
    failed,      ///< act() threw: `error` holds the exception
    timed_out,   ///< no return within the limit: the helper is abandoned, this watchdog is spent
    abandoned,   ///< `abandon` became true while waiting: likewise spent
  };
  struct Decision {
    Status status = Status::done;
    Action action;
    std::exception_ptr error;
    double cpu_seconds = 0.0;   ///< CPU time of the helper thread inside act()
  };

  /// Calls controller->act(observation) on the helper and waits up to `limit_s` wall-clock seconds,
  /// polling `abandon` (may be null) every 50 ms.
  Decision act(const Observation& observation, double limit_s, const std::atomic<bool>* abandon);

 private:
  struct Shared;
  std::shared_ptr<Shared> shared_;
  bool spent_ = false;
};

}  // namespace offroad
