#include "harness/metrics.h"

#include <algorithm>
#include <cmath>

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

Metrics compute_metrics(const std::vector<EpisodeRecord>& records) {
  Metrics m;
  m.episodes = static_cast<int>(records.size());
  int successes = 0;
  std::vector<double> completion, speed, tpd;
  for (const auto& r : records) {
    m.outcomes[outcome_name(r.outcome)]++;
    if (r.outcome == Outcome::success) ++successes;
    completion.push_back(r.completion);
    speed.push_back(r.mean_speed);
    if (r.decisions > 0) tpd.push_back(r.time_per_decision_ms);
  }
  m.success_rate = proportion_estimate(successes, m.episodes);
  m.completion = mean_estimate(completion, 0.0, 1.0);
  m.mean_speed = mean_estimate(speed, 0.0);
  m.time_per_decision_ms = mean_estimate(tpd, 0.0);
  return m;
}

nlohmann::json to_json(const Estimate& e) { return {{"mean", e.mean}, {"low", e.low}, {"high", e.high}, {"n", e.n}}; }

nlohmann::json to_json(const Metrics& m) {
  nlohmann::json outcomes = nlohmann::json::object();
  for (const auto& [k, v] : m.outcomes) outcomes[k] = v;
  return {{"episodes", m.episodes},
          {"success_rate", to_json(m.success_rate)},
          {"completion", to_json(m.completion)},
          {"mean_speed", to_json(m.mean_speed)},
          {"time_per_decision_ms", to_json(m.time_per_decision_ms)},
          {"outcomes", outcomes}};
}

}  // namespace offroad
