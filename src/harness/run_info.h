// Provenance recorded with every result: git revision, date, machine, command line.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace offroad {

/// Records the command line (call once from main).
void set_command_line(int argc, char** argv);
/// {"git_revision", "date", "machine", "cpus", "command", "version"}.
nlohmann::json run_info();

}  // namespace offroad
