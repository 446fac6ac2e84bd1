#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace offroad::cli {

/// Adds every subcommand to `app`; each runs from its callback during parse().
void add_commands(CLI::App& app);
/// The exit code the command that ran asked for (0 unless it reported failures).
int exit_code();
/// Keeps argv, so that an interrupted run can print the command that resumes it.
void remember_arguments(int argc, char** argv);

/// Adds --plugin (repeatable: a plugin file, or a Python controller py:module:Callable) to a
/// command; returns where the values go.
std::shared_ptr<std::vector<std::string>> add_plugin_option(CLI::App* cmd);
/// Loads $OFFROAD_PLUGIN_PATH and then the --plugin values into the default registry, once each.
void load_plugins(const std::vector<std::string>& files);
/// --config takes inline JSON ("{...}") or a path to a JSON file.
nlohmann::json parse_config(const std::string& text);
/// --routes, --repeats, --seed and --jobs, the same on eval, table and dataset.
void add_routes_repeats_seed_jobs(CLI::App* cmd, int& routes, int& repeats, uint64_t& seed, int& jobs,
                                  const std::string& repeats_help);

}  // namespace offroad::cli
