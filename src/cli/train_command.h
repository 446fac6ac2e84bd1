#pragma once

#include <CLI/CLI.hpp>

namespace offroad::cli {

/// `offroad train teacher|tadpo|ppo [--profile quick|full] [--seed S] [--out DIR] [--teacher FILE]`.
void add_train_command(CLI::App& app);

}  // namespace offroad::cli
