// `offroad dataset`: a controller's transitions on a suite, for offline learning (pipeline/dataset.h).
#pragma once

#include <CLI/CLI.hpp>

namespace offroad::cli {

void add_dataset_command(CLI::App& app);

}  // namespace offroad::cli
