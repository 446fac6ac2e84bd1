#include "harness/stop_request.h"

#include <unistd.h>

#include <csignal>

namespace offroad {

static_assert(std::atomic<bool>::is_always_lock_free, "a signal handler may only touch lock-free atomics");
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler may only touch lock-free atomics");

namespace {
StopRequest g_process_stop;

// write(2) of a message built without allocation: all a signal handler may do to speak
void say(const char* text) {
  size_t n = 0;
  while (text[n]) ++n;
  const ssize_t written = ::write(STDERR_FILENO, text, n);
  static_cast<void>(written);
}

void say_number(int value) {
  char digits[16];
  int n = 0;
  unsigned v = value < 0 ? 0u : static_cast<unsigned>(value);
  do {
    digits[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v && n < 15);
  char text[16];
  for (int i = 0; i < n; ++i) text[i] = digits[n - 1 - i];
  text[n] = 0;
  say(text);
}

extern "C" void on_interrupt(int) {
  // exchange, load and store on lock-free atomics, write and sigaction are async-signal-safe
  if (!g_process_stop.stop.exchange(true)) {
    const int running = g_process_stop.running.load();
    say("\noffroad: stopping: no new episode starts; waiting for the ");
    say_number(running);
    say(running == 1 ? " running episode" : " running episodes");
    say(" to finish (Ctrl-C again abandons them; --resume runs them again)\n");
  } else {
    say("\noffroad: abandoning the running episodes (unrecorded; Ctrl-C again kills the process)\n");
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
