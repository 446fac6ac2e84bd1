#include "harness/run_info.h"

#include <sys/utsname.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <thread>

#include "core/machine.h"
#include "core/paths.h"
#include "harness/plugins.h"
#include "offroad/version.h"

namespace offroad {

namespace {
std::string& command_line() {
  static std::string s;
  return s;
}

std::string git_revision() {
  // read .git directly: no git binary needed, works in a plain clone of the source tree
  std::error_code ec;
  const auto git = data_dir() / ".git";
  if (!std::filesystem::exists(git / "HEAD", ec)) return "unknown";
  std::ifstream head(git / "HEAD");
  std::string line;
  std::getline(head, line);
  if (line.rfind("ref: ", 0) == 0) {
    const std::string ref = line.substr(5);
    std::ifstream f(git / ref);
    std::string rev;
    if (f && std::getline(f, rev)) return rev;
    std::ifstream packed(git / "packed-refs");
    while (std::getline(packed, line))
      if (line.size() > 41 && line.substr(41) == ref) return line.substr(0, 40);
    return "unknown";
  }
  return line;
}
}  // namespace

void set_command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    s += argv[i];
  }
  command_line() = s;
}

nlohmann::json run_info() {
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::array<char, 32> date{};
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(date.data(), date.size(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  utsname u{};
  uname(&u);
  nlohmann::json info = {{"version", kVersion},
                         {"git_revision", git_revision()},
                         {"date", date.data()},
                         {"machine", std::string(u.nodename) + " (" + u.machine + ", " + cpu_model() + ")"},
                         {"cpus", std::thread::hardware_concurrency()},
                         {"command", command_line()}};
  // a resume must load them again: its message names them (require_recorded_controller)
  const auto plugins = loaded_plugins();
  if (!plugins.empty()) {
    info["plugins"] = nlohmann::json::array();
    for (const auto& p : plugins)
      info["plugins"].push_back(
          {{"path", p.path}, {"abi_tag", p.abi_tag}, {"fnv1a64", p.fnv1a64}, {"controllers", p.controllers}});
  }
  return info;
}

}  // namespace offroad
