#include "core/machine.h"

#include <sys/utsname.h>

#include <fstream>

namespace offroad {

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

std::string host_name() {
  utsname u{};
  if (uname(&u) != 0) return "unknown";
  return u.nodename;
}

}  // namespace offroad
