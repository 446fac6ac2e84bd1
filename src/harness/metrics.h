// The benchmark's metrics (docs/metrics.md): per group of episodes, each metric of metric_specs()
// (success rate, completion, mean speed, time per decision) with a 95% confidence interval.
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

/// One metric of docs/metrics.md, declared once: how it is computed from the records and how the
/// evaluation's text table and the comparison table's MD and CSV files show it. Adding a metric is
/// a row of metric_specs() (and its docs); everything else follows from the list.
struct MetricSpec {
  enum class Kind {
    proportion,  ///< share of the counted episodes whose value is 1, Wilson interval
    mean,        ///< mean over the counted episodes, Student-t interval clamped to [lower, upper]
  };
  /// Where the comparison table puts it.
  enum class Column {
    per_suite,  ///< a column per suite: mean (± std across seeds) [interval], and the paper's value
    row_mean,   ///< one column per row, the mean over its suites (the paper reports ti so)
  };
  const char* key;          ///< in summary.json, table.json and Metrics::operator[], e.g. "success_rate"
  const char* short_name;   ///< the paper's symbol: the table's column, its CSV prefix, the paper's key
  const char* table_header; ///< the comparison table's MD header ("sr"; "ti (ms)")
  const char* csv_name;     ///< the CSV column of a row_mean metric ("ti_ms"); per_suite ones use short_name
  const char* text_header;  ///< the evaluation's text table header
  int text_width;           ///< its column width
  int text_precision;       ///< decimals in the text table
  int table_precision;      ///< decimals in the MD table
  Kind kind;
  Column column;
  double lower, upper;      ///< the variable's range, the interval's clamp (mean)
  /// The episode's value (1 or 0 for a proportion).
  double (*value)(const EpisodeRecord&);
  /// Whether the episode counts (null: every episode does).
  bool (*counts)(const EpisodeRecord&);
};

/// Every metric, in the order the tables show them.
const std::vector<MetricSpec>& metric_specs();

struct Metrics {
  std::vector<Estimate> estimates;      ///< one per metric_specs() entry, in its order
  std::map<std::string, int> outcomes;  ///< episodes per outcome name
  int episodes = 0;
  /// The estimate of the metric `key` (MetricSpec::key); std::logic_error for an unknown one.
  const Estimate& operator[](const std::string& key) const;
};

/// Metrics over a set of episode records.
Metrics compute_metrics(const std::vector<EpisodeRecord>& records);
/// One metric over a set of records.
Estimate compute_metric(const MetricSpec& spec, const std::vector<EpisodeRecord>& records);

nlohmann::json to_json(const Estimate& e);
nlohmann::json to_json(const Metrics& m);

}  // namespace offroad
