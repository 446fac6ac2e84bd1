#include "harness/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <tuple>

#include "core/random.h"

namespace offroad {

namespace {
constexpr double kZ95 = 1.959963984540054;
}  // namespace

std::pair<double, double> wilson_interval(double p, int n) {
  if (n <= 0) return {0.0, 1.0};
  const double z2 = kZ95 * kZ95;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = kZ95 * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

Estimate proportion_estimate(int successes, int n) {
  Estimate e;
  e.n = n;
  if (n <= 0) return e;
  e.mean = static_cast<double>(successes) / n;
  std::tie(e.low, e.high) = wilson_interval(e.mean, n);
  return e;
}

const std::vector<MetricSpec>& metric_specs() {
  using Kind = MetricSpec::Kind;
  using Column = MetricSpec::Column;
  constexpr double kNoBound = 1e300;
  static const std::vector<MetricSpec> specs = {
      {"success_rate", "sr", "sr", "sr", "success_rate", 20, 2, 2, Kind::proportion, Column::per_suite, 0.0, 1.0,
       [](const EpisodeRecord& r) { return r.outcome == Outcome::success ? 1.0 : 0.0; }, nullptr},
      {"completion", "cp", "cp", "cp", "completion", 20, 2, 2, Kind::mean, Column::per_suite, 0.0, 1.0,
       [](const EpisodeRecord& r) { return r.completion; }, nullptr},
      {"mean_speed", "ms", "ms", "ms", "mean_speed (m/s)", 22, 2, 1, Kind::mean, Column::per_suite, 0.0, kNoBound,
       [](const EpisodeRecord& r) { return r.mean_speed; }, nullptr},
      // an episode that ended before its first decision (a reset that threw) has no time per decision
      {"time_per_decision_ms", "ti", "ti (ms)", "ti_ms", "time_per_decision_ms", 20, 3, 3, Kind::mean,
       Column::row_mean, 0.0, kNoBound, [](const EpisodeRecord& r) { return r.time_per_decision_ms; },
       [](const EpisodeRecord& r) { return r.decisions > 0; }},
  };
  return specs;
}

namespace {
size_t metric_index(const std::string& key) {
  const auto& specs = metric_specs();
  for (size_t i = 0; i < specs.size(); ++i)
    if (key == specs[i].key) return i;
  throw std::logic_error("internal error: no metric \"" + key + "\"");
}
}  // namespace

const Estimate& Metrics::operator[](const std::string& key) const { return estimates.at(metric_index(key)); }

namespace {
// The q-quantile of sorted values, interpolating linearly between order statistics.
double quantile(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(h));
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + (h - static_cast<double>(i)) * (sorted[i + 1] - sorted[i]);
}
}  // namespace

Estimate compute_metric(const MetricSpec& spec, const RunRecords& runs, const BootstrapOptions& options) {
  // the routes, in name order (so that the record order does not matter), and per run and route
  // the sum and count of the episodes' values
  std::map<std::string, size_t> route_index;
  for (const auto& records : runs)
    for (const auto& r : records)
      if (!spec.counts || spec.counts(r)) route_index.emplace(r.suite + "/" + r.route, 0);
  size_t next = 0;
  for (auto& [name, index] : route_index) index = next++;
  const size_t run_count = runs.size(), route_count = route_index.size();
  std::vector<double> sum(run_count * route_count, 0.0), count(run_count * route_count, 0.0);
  Estimate e;
  double total = 0.0;
  for (size_t v = 0; v < run_count; ++v)
    for (const auto& r : runs[v])
      if (!spec.counts || spec.counts(r)) {
        const size_t cell = v * route_count + route_index.at(r.suite + "/" + r.route);
        const double value = spec.value(r);
        sum[cell] += value;
        count[cell] += 1.0;
        total += value;
        ++e.n;
      }
  e.routes = static_cast<int>(route_count);
  if (e.n == 0) return e;
  e.mean = total / e.n;

  // crossed resampling: each replicate draws the runs and the routes with replacement, the same
  // routes for every run; its statistic is the pooled mean of the drawn cells' episodes
  Rng rng(options.seed);
  std::vector<double> run_weight(run_count), route_weight(route_count), replicates;
  replicates.reserve(options.resamples);
  for (int b = 0; b < options.resamples; ++b) {
    std::fill(run_weight.begin(), run_weight.end(), 0.0);
    std::fill(route_weight.begin(), route_weight.end(), 0.0);
    for (size_t i = 0; i < run_count; ++i) run_weight[rng.below(run_count)] += 1.0;
    for (size_t i = 0; i < route_count; ++i) route_weight[rng.below(route_count)] += 1.0;
    double num = 0.0, den = 0.0;
    for (size_t v = 0; v < run_count; ++v) {
      if (run_weight[v] == 0.0) continue;
      for (size_t k = 0; k < route_count; ++k) {
        const double w = run_weight[v] * route_weight[k];
        num += w * sum[v * route_count + k];
        den += w * count[v * route_count + k];
      }
    }
    if (den > 0) replicates.push_back(num / den);  // a draw of only episode-less cells has no value
  }
  if (replicates.empty()) {
    e.low = e.high = e.mean;
  } else {
    std::sort(replicates.begin(), replicates.end());
    e.low = std::max(spec.lower, quantile(replicates, 0.025));
    e.high = std::min(spec.upper, quantile(replicates, 0.975));
  }
  if (spec.kind == MetricSpec::Kind::proportion) {
    // at least the Wilson interval of the routes as independent trials: the bootstrap's is empty
    // when every route agrees (0 of n, n of n)
    const auto [low, high] = wilson_interval(e.mean, e.routes);
    e.low = std::min(e.low, low);
    e.high = std::max(e.high, high);
  }
  return e;
}

Metrics compute_metrics(const RunRecords& runs, const BootstrapOptions& options) {
  Metrics m;
  for (const auto& records : runs) {
    m.episodes += static_cast<int>(records.size());
    for (const auto& r : records) m.outcomes[outcome_name(r.outcome)]++;
  }
  for (const MetricSpec& spec : metric_specs()) m.estimates.push_back(compute_metric(spec, runs, options));
  return m;
}

Metrics compute_metrics(const std::vector<EpisodeRecord>& records, const BootstrapOptions& options) {
  return compute_metrics(RunRecords{records}, options);
}

nlohmann::json to_json(const Estimate& e) {
  return {{"mean", e.mean}, {"low", e.low}, {"high", e.high}, {"n", e.n}, {"routes", e.routes}};
}

Estimate estimate_from_json(const nlohmann::json& j) {
  Estimate e;
  e.mean = j.at("mean").get<double>();
  e.low = j.at("low").get<double>();
  e.high = j.at("high").get<double>();
  e.n = j.value("n", 0);
  e.routes = j.value("routes", 0);
  return e;
}

std::string estimate_text(const Estimate& e, int precision) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.*f [%.*f, %.*f]", precision, e.mean, precision, e.low, precision, e.high);
  return buf;
}

nlohmann::json to_json(const Metrics& m) {
  nlohmann::json outcomes = nlohmann::json::object();
  for (const auto& [k, v] : m.outcomes) outcomes[k] = v;
  nlohmann::json j = {{"episodes", m.episodes}, {"outcomes", outcomes}};
  const auto& specs = metric_specs();
  for (size_t i = 0; i < specs.size(); ++i) j[specs[i].key] = to_json(m.estimates.at(i));
  return j;
}

}  // namespace offroad
