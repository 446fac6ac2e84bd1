// Stopping a run early (Ctrl-C): a flag the harness polls, never work in a signal handler.
#pragma once

#include <atomic>

namespace offroad {

/// How a run is asked to stop early. install_interrupt_handlers() drives the process-wide one from
/// SIGINT/SIGTERM; tests drive their own. Only lock-free atomics, so a signal handler may set them.
struct StopRequest {
  std::atomic<bool> stop{false};     ///< start no new episode; let running ones finish
  std::atomic<bool> abandon{false};  ///< also end running episodes now, unrecorded
  /// Episodes running now (the harness counts them), so the interrupt handler can say at once what
  /// it is waiting for.
  std::atomic<int> running{0};
};

/// The process-wide StopRequest.
StopRequest& process_stop_request();

/// SIGINT and SIGTERM: the first sets stop, the second sets abandon and restores the default action,
/// so a third kills the process (a controller stuck inside act() cannot be abandoned any other way).
/// Each says on stderr at once what happens next ("stopping: waiting for the 2 running episodes").
void install_interrupt_handlers();

/// The exit code of a run that stopped early on a signal (128 + SIGINT, as shells report Ctrl-C).
constexpr int kInterruptedExitCode = 130;

}  // namespace offroad
