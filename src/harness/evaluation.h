// `offroad eval`: one controller on the first N routes of a suite, R episodes each, in parallel.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"
#include "harness/metrics.h"
#include "offroad/registry.h"

namespace offroad {

struct EvalConfig {
  std::string controller;
  nlohmann::json controller_config = nlohmann::json::object();
  std::string suite;          ///< a suite name or a path to a suite file
  int routes = -1;            ///< first N routes (-1: all)
  int repeats = 1;            ///< episodes per route, seeds seed, seed+1, ...
  uint64_t seed = 0;
  int jobs = 1;               ///< parallel episodes
  std::filesystem::path out_dir;  ///< where episodes.jsonl and summary.json go (empty: nowhere)
  EpisodeOptions episode;
  bool progress = true;       ///< a line per finished episode on stderr
  /// Optional hook after each finished episode (the record is already written to disk).
  std::function<void(const EpisodeRecord&)> on_episode;
};

struct EvalResult {
  std::vector<EpisodeRecord> records;  ///< sorted by (route_index, seed)
  Metrics metrics;
  nlohmann::json summary;
};

/// Runs the evaluation. Validates everything (controller name and config, suite, counts) before any
/// episode runs or any file is created; throws InputError on bad input.
EvalResult run_evaluation(const EvalConfig& config, const ControllerRegistry& registry);

/// A plain-text table of metrics rows: name -> metrics.
std::string format_metrics_table(const std::vector<std::pair<std::string, Metrics>>& rows);

}  // namespace offroad
