// The benchmark's metrics (docs/metrics.md): per group of episodes, success rate, completion, mean
// speed and time per decision, each with a 95% confidence interval.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"

namespace offroad {

/// A point estimate with a 95% confidence interval.
struct Estimate {
  double mean = 0.0;
  double low = 0.0;
  double high = 0.0;
  int n = 0;
};

/// Wilson score interval for a proportion: `successes` of `n`.
Estimate proportion_estimate(int successes, int n);
/// Mean with a Student-t interval; `lower`/`upper` clamp the interval to the variable's range.
Estimate mean_estimate(const std::vector<double>& values, double lower = -1e300, double upper = 1e300);

struct Metrics {
  Estimate success_rate;
  Estimate completion;
  Estimate mean_speed;
  Estimate time_per_decision_ms;
  std::map<std::string, int> outcomes;  ///< episodes per outcome name
  int episodes = 0;
};

/// Metrics over a set of episode records.
Metrics compute_metrics(const std::vector<EpisodeRecord>& records);

nlohmann::json to_json(const Estimate& e);
nlohmann::json to_json(const Metrics& m);

}  // namespace offroad
