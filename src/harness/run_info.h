// Provenance recorded with every result: git revision, date, machine, command line.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace offroad {

/// Records the command line (call once from main).
void set_command_line(int argc, char** argv);
/// {"git_revision", "date", "machine", "cpus", "command", "version"}, and "plugins" (path, ABI tag,
/// file hash, controllers) when any was loaded.
nlohmann::json run_info();

}  // namespace offroad
