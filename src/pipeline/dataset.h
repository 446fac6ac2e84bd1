// `offroad dataset`: transitions of a registered controller driving the training env, written for
// offline learning in any framework (docs/python.md, "Datasets"): one .npz shard per episode and a
// JSON index, both readable with numpy and json alone.
//
// Each episode runs a learning::DrivingEnv (the reward and termination of the C++ learners) on one
// route; the controller observes the env's World through its own observation spec and its actions
// drive the env, as in an evaluation; the recorded observation is the env's, of the chosen kind
// (pipeline/observation_kinds.h). Successful and failed episodes are both kept, labelled with
// their outcome in the index and the shard.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "offroad/registry.h"
#include "offroad/scenario.h"
#include "pipeline/observation_kinds.h"

namespace offroad {

struct DatasetConfig {
  std::string controller = "teacher";
  nlohmann::json controller_config = nlohmann::json::object();
  ObservationKind observation = ObservationKind::teacher;
  int routes = -1;    ///< the suite's first N routes (-1: all)
  int repeats = 1;    ///< episodes per route, seeds seed, seed+1, ...
  uint64_t seed = 0;
  int jobs = 1;       ///< episodes in parallel
  std::filesystem::path out;
  bool overwrite = false;  ///< replace a dataset already in `out` (refused otherwise)
  bool progress = true;    ///< a line per episode on stderr
};

struct DatasetSummary {
  int episodes = 0;
  int successes = 0;
  long long transitions = 0;
};

/// Records the dataset into config.out: shards/<route>-seed<k>.npz and index.json (written last).
/// Validates the controller, its config and the counts first; throws InputError on bad input.
DatasetSummary record_dataset(const DatasetConfig& config, const Suite& suite, const ControllerRegistry& registry);

}  // namespace offroad
