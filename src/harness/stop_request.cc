#include "harness/stop_request.h"

#include <csignal>

namespace offroad {

static_assert(std::atomic<bool>::is_always_lock_free, "a signal handler may only touch lock-free atomics");

namespace {
StopRequest g_process_stop;

extern "C" void on_interrupt(int) {
  // exchange and store on a lock-free atomic, and sigaction, are async-signal-safe
  if (g_process_stop.stop.exchange(true)) {
    g_process_stop.abandon.store(true);
    struct sigaction action {};
    action.sa_handler = SIG_DFL;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
  }
}
}  // namespace

StopRequest& process_stop_request() { return g_process_stop; }

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace offroad
