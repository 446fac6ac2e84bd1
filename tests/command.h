// The tests' one way to run a command: any shell command line (shell), the built `offroad` binary to
// completion (run), or in the background so the test can signal it (start). OFFROAD_BINARY and OFFROAD_TEST_TMP come from tests/CMakeLists.txt.
#pragma once

#include <gtest/gtest.h>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "temp_dir.h"

extern char** environ;

namespace offroad::test {

struct CommandResult {
  int code = -1;  ///< exit code; -1 if the process did not exit normally
  std::string output;  ///< stdout and stderr
};

/// Runs a shell command line to completion.
inline CommandResult shell(const std::string& command) {
  CommandResult r;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), pipe)) r.output += buf.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// `p` in single quotes, one word of a shell command line (the paths of the tests hold no quote).
inline std::string shell_quoted(const std::filesystem::path& p) {
  std::string quoted(1, '\'');
  quoted += p.string();
  quoted += '\'';
  return quoted;
}

/// Runs `offroad ARGS`; `prefix` goes before the binary (environment assignments, a launcher).
inline CommandResult run(const std::string& args, const std::string& prefix = "") {
  return shell(prefix + (prefix.empty() ? "" : " ") + OFFROAD_BINARY + std::string(" ") + args);
}

inline void expect_input_error(const CommandResult& r, const std::string& needle) {
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("offroad: error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << "expected \"" << needle << "\" in: " << r.output;
}

/// `offroad ARGS` running in the background, its output going to a file.
class Background {
 public:
  Background(const std::string& args, const std::filesystem::path& log) : log_(log) {
    // exec, so that the pid is offroad's own and signals reach it, not a shell's
    const std::string command = "exec " + std::string(OFFROAD_BINARY) + " " + args + " >" + log.string() + " 2>&1";
    const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
    if (posix_spawn(&pid_, "/bin/sh", nullptr, nullptr, const_cast<char**>(argv), environ) != 0) pid_ = -1;
  }
  ~Background() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  bool started() const { return pid_ > 0; }
  void signal(int number) const { ::kill(pid_, number); }
  /// Waits for the process; returns its exit code, or 128 + the signal that ended it.
  int wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    waited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
  }
  /// Whether the process is still running (does not reap it).
  bool running() const {
    siginfo_t info{};
    return waitid(P_PID, pid_, &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
  }
  std::string output() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
  std::filesystem::path log_;
};

}  // namespace offroad::test
