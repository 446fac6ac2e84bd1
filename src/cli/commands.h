#pragma once

#include <CLI/CLI.hpp>

namespace offroad::cli {

/// Adds every subcommand to `app`; each runs from its callback during parse().
void add_commands(CLI::App& app);
/// The exit code the command that ran asked for (0 unless it reported failures).
int exit_code();
/// Keeps argv, so that an interrupted run can print the command that resumes it.
void remember_arguments(int argc, char** argv);

}  // namespace offroad::cli
