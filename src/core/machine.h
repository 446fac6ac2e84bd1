// The machine a run is on, as provenance records name it.
#pragma once

#include <string>

namespace offroad {

/// The CPU's model name (/proc/cpuinfo), or "unknown".
std::string cpu_model();
/// The host's name (uname), or "unknown".
std::string host_name();

}  // namespace offroad
