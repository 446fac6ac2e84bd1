// The benchmark's metrics (docs/metrics.md): per group of episodes, each metric of metric_specs()
// (success rate, completion, mean speed, time per decision) with a 95% confidence interval from a
// cluster bootstrap whose unit is the route (and, for a learned row, the training seed too).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness/episode.h"

namespace offroad {

/// A point estimate with a 95% confidence interval.
struct Estimate {
  double mean = 0.0;
  double low = 0.0;
  double high = 0.0;
  int n = 0;       ///< episodes counted
  int routes = 0;  ///< routes among them: the bootstrap's unit (repeats of a route are one unit)
};

/// Wilson score interval for a proportion: `successes` of `n`.
Estimate proportion_estimate(int successes, int n);
/// The Wilson score interval of a share `p` observed over `n` independent units, as [low, high].
std::pair<double, double> wilson_interval(double p, int n);

/// One metric of docs/metrics.md, declared once: how it is computed from the records and how the
/// evaluation's text table and the comparison table's MD and CSV files show it. Adding a metric is
/// a row of metric_specs() (and its docs); everything else follows from the list.
struct MetricSpec {
  enum class Kind {
    proportion,  ///< share of the counted episodes whose value is 1; interval at least the routes' Wilson one
    mean,        ///< mean over the counted episodes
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
  double lower, upper;      ///< the variable's range, the interval's clamp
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

/// The cluster bootstrap's settings (docs/metrics.md, "Intervals").
struct BootstrapOptions {
  int resamples = 2000;
  /// Fixed, so that the same records give the same intervals on any machine.
  uint64_t seed = 0x6f666672'6f616462ULL;
};

/// The episodes of a table cell or an evaluation, grouped by run: one group per training seed of a
/// learned row, a single group otherwise. Within a group a route may have several episodes
/// (repeats); routes are named by suite and route id.
using RunRecords = std::vector<std::vector<EpisodeRecord>>;

/// Metrics over the episodes of one run (an evaluation: its routes are the bootstrap's unit).
Metrics compute_metrics(const std::vector<EpisodeRecord>& records, const BootstrapOptions& options = {});
/// Metrics over several runs of the same routes (a learned row's seeds): the point estimates pool
/// every episode, the intervals resample seeds and routes as a crossed design.
Metrics compute_metrics(const RunRecords& runs, const BootstrapOptions& options = {});
/// One metric over a set of runs, as compute_metrics computes it.
Estimate compute_metric(const MetricSpec& spec, const RunRecords& runs, const BootstrapOptions& options = {});

nlohmann::json to_json(const Estimate& e);
/// The inverse of to_json(Estimate) (what a table's JSON holds per cell and metric).
Estimate estimate_from_json(const nlohmann::json& j);
/// "0.85 [0.77, 0.91]": the mean and its interval at `precision` decimals.
std::string estimate_text(const Estimate& e, int precision);
nlohmann::json to_json(const Metrics& m);

}  // namespace offroad
