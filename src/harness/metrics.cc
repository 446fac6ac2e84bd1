#include "harness/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace offroad {

namespace {
constexpr double kZ95 = 1.959963984540054;

// Two-sided 97.5% quantile of Student's t with `dof` degrees of freedom: exact table for small dof,
// the Cornish-Fisher expansion beyond (error < 1e-4 for dof > 30).
double t_quantile_975(int dof) {
  static const double table[] = {0,      12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622,
                                 2.2281, 2.2010,  2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930,
                                 2.0860, 2.0796,  2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452,
                                 2.0423};
  if (dof <= 0) return INFINITY;
  if (dof <= 30) return table[dof];
  const double z = kZ95, z3 = z * z * z, z5 = z3 * z * z;
  const double n = dof;
  return z + (z3 + z) / (4 * n) + (5 * z5 + 16 * z3 + 3 * z) / (96 * n * n);
}
}  // namespace

Estimate proportion_estimate(int successes, int n) {
  Estimate e;
  e.n = n;
  if (n <= 0) return e;
  const double p = static_cast<double>(successes) / n;
  const double z2 = kZ95 * kZ95;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = kZ95 * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom;
  e.mean = p;
  e.low = std::max(0.0, centre - half);
  e.high = std::min(1.0, centre + half);
  return e;
}

Estimate mean_estimate(const std::vector<double>& values, double lower, double upper) {
  Estimate e;
  e.n = static_cast<int>(values.size());
  if (values.empty()) return e;
  double sum = 0.0;
  for (double v : values) sum += v;
  e.mean = sum / e.n;
  if (e.n == 1) {
    e.low = e.high = e.mean;
    return e;
  }
  double ss = 0.0;
  for (double v : values) ss += (v - e.mean) * (v - e.mean);
  const double sd = std::sqrt(ss / (e.n - 1));
  const double half = t_quantile_975(e.n - 1) * sd / std::sqrt(static_cast<double>(e.n));
  e.low = std::max(lower, e.mean - half);
  e.high = std::min(upper, e.mean + half);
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

Estimate compute_metric(const MetricSpec& spec, const std::vector<EpisodeRecord>& records) {
  std::vector<double> values;
  for (const auto& r : records)
    if (!spec.counts || spec.counts(r)) values.push_back(spec.value(r));
  if (spec.kind == MetricSpec::Kind::mean) return mean_estimate(values, spec.lower, spec.upper);
  int ones = 0;
  for (double v : values) ones += v == 1.0;
  return proportion_estimate(ones, static_cast<int>(values.size()));
}

Metrics compute_metrics(const std::vector<EpisodeRecord>& records) {
  Metrics m;
  m.episodes = static_cast<int>(records.size());
  for (const auto& r : records) m.outcomes[outcome_name(r.outcome)]++;
  for (const MetricSpec& spec : metric_specs()) m.estimates.push_back(compute_metric(spec, records));
  return m;
}

nlohmann::json to_json(const Estimate& e) { return {{"mean", e.mean}, {"low", e.low}, {"high", e.high}, {"n", e.n}}; }

nlohmann::json to_json(const Metrics& m) {
  nlohmann::json outcomes = nlohmann::json::object();
  for (const auto& [k, v] : m.outcomes) outcomes[k] = v;
  nlohmann::json j = {{"episodes", m.episodes}, {"outcomes", outcomes}};
  const auto& specs = metric_specs();
  for (size_t i = 0; i < specs.size(); ++i) j[specs[i].key] = to_json(m.estimates.at(i));
  return j;
}

}  // namespace offroad
