// The metrics' intervals (harness/metrics.h, docs/metrics.md "Intervals"): a cluster bootstrap with
// the route as the unit, and a learned row's seeds crossed with the routes, checked on tiny data sets
// whose bootstrap distribution is worked out by hand.
#include <gtest/gtest.h>

#include "harness/metrics.h"

#include <algorithm>
#include <string>
#include <vector>

namespace offroad {

namespace {
EpisodeRecord episode(const std::string& route, bool success, double completion, uint64_t seed = 0) {
  EpisodeRecord r;
  r.suite = "hybrid";
  r.route = route;
  r.seed = seed;
  r.outcome = success ? Outcome::success : Outcome::stuck;
  r.completion = completion;
  r.mean_speed = success ? 4.0 : 2.0;
  r.decisions = 10;
  r.time_per_decision_ms = 1.0;
  return r;
}

// `routes` routes, the first `successes` of them succeeded, each `repeats` times alike.
std::vector<EpisodeRecord> run(int routes, int successes, int repeats = 1) {
  std::vector<EpisodeRecord> out;
  for (int i = 0; i < routes; ++i) {
    std::string name = "hybrid-";
    name += std::to_string(i);
    for (int k = 0; k < repeats; ++k) out.push_back(episode(name, i < successes, i < successes ? 1.0 : 0.5, k));
  }
  return out;
}
}  // namespace

TEST(Intervals, FiveOfTenRoutesGiveTheEnumeratedBootstrapInterval) {
  // a resample draws 10 routes with replacement: its success rate is K/10, K ~ Binomial(10, 1/2).
  // P(K <= 1) = 11/1024 = 1.1% and P(K <= 2) = 56/1024 = 5.5%, so the 2.5% quantile is 0.2 and by
  // symmetry the 97.5% one 0.8 (2000 resamples put about 21 below 0.2 and 109 at most at it: the
  // 50th order statistic is 0.2 far beyond chance). The routes' Wilson interval, [0.24, 0.76], lies
  // inside. Completion is 1 or 0.5 per route: 0.5 + K/20, so [0.6, 0.9].
  const Metrics m = compute_metrics(run(10, 5));
  EXPECT_DOUBLE_EQ(m["success_rate"].mean, 0.5);
  EXPECT_DOUBLE_EQ(m["success_rate"].low, 0.2);
  EXPECT_DOUBLE_EQ(m["success_rate"].high, 0.8);
  EXPECT_EQ(m["success_rate"].routes, 10);
  EXPECT_DOUBLE_EQ(m["completion"].mean, 0.75);
  EXPECT_DOUBLE_EQ(m["completion"].low, 0.6);
  EXPECT_DOUBLE_EQ(m["completion"].high, 0.9);
  // every route took the same time per decision: no spread
  EXPECT_DOUBLE_EQ(m["time_per_decision_ms"].low, 1.0);
  EXPECT_DOUBLE_EQ(m["time_per_decision_ms"].high, 1.0);
}

TEST(Intervals, IdenticalRepeatsGiveTheIntervalOfOne) {
  const Metrics one = compute_metrics(run(10, 7));
  const Metrics five = compute_metrics(run(10, 7, 5));
  EXPECT_EQ(five["success_rate"].n, 50);
  EXPECT_EQ(five["success_rate"].routes, 10);
  for (size_t i = 0; i < metric_specs().size(); ++i) {
    EXPECT_EQ(five.estimates[i].mean, one.estimates[i].mean) << metric_specs()[i].key;
    EXPECT_EQ(five.estimates[i].low, one.estimates[i].low) << metric_specs()[i].key;
    EXPECT_EQ(five.estimates[i].high, one.estimates[i].high) << metric_specs()[i].key;
  }
  // the episodes counted as independent would have given the narrower Wilson interval of 35 of 50
  const Estimate pooled = proportion_estimate(35, 50);
  EXPECT_GT(pooled.low, five["success_rate"].low + 0.05);
}

TEST(Intervals, TheSeedIsAUnitOfALearnedRow) {
  // seed A succeeds on all 10 routes, seed B on none: a resample draws two seeds, so its success
  // rate is 0, 0.5 or 1 with probabilities 1/4, 1/2, 1/4 and the percentile interval is [0, 1];
  // the 20 episodes as independent trials would claim [0.30, 0.70]
  const std::vector<EpisodeRecord> a = run(10, 10), b = run(10, 0);
  const Metrics m = compute_metrics(RunRecords{a, b});
  EXPECT_DOUBLE_EQ(m["success_rate"].mean, 0.5);
  EXPECT_DOUBLE_EQ(m["success_rate"].low, 0.0);
  EXPECT_DOUBLE_EQ(m["success_rate"].high, 1.0);
  EXPECT_EQ(m.episodes, 20);
  EXPECT_EQ(m["success_rate"].routes, 10);
}

TEST(Intervals, SeedsThatAgreeDoNotNarrowTheRoutesInterval) {
  // three seeds with the same outcome on each route: the routes are crossed with the seeds, so the
  // interval is the single seed's [0.2, 0.8] (resampling the routes within each seed independently
  // would shrink it, as would the 30 episodes' Wilson interval [0.33, 0.67])
  const std::vector<EpisodeRecord> seed = run(10, 5);
  const Metrics m = compute_metrics(RunRecords{seed, seed, seed});
  EXPECT_DOUBLE_EQ(m["success_rate"].low, 0.2);
  EXPECT_DOUBLE_EQ(m["success_rate"].high, 0.8);
}

TEST(Intervals, AllRoutesAgreeingStillLeavesTheWilsonInterval) {
  // every resample of 8 successful routes is 1: the interval is the routes' Wilson interval
  const Metrics m = compute_metrics(run(8, 8, 3));
  const auto [low, high] = wilson_interval(1.0, 8);
  EXPECT_DOUBLE_EQ(m["success_rate"].low, low);
  EXPECT_DOUBLE_EQ(m["success_rate"].high, high);
  EXPECT_NEAR(low, 0.675592, 1e-5);
  // a mean with no spread between routes has none
  EXPECT_DOUBLE_EQ(m["completion"].low, 1.0);
}

TEST(Intervals, TheBootstrapIsDeterministicAndIgnoresTheRecordOrder) {
  std::vector<EpisodeRecord> records = run(15, 6, 2);
  for (size_t i = 0; i < records.size(); ++i) records[i].completion = 0.3 + 0.7 * static_cast<double>((i * 7) % 11) / 10;
  const Metrics first = compute_metrics(records), again = compute_metrics(records);
  std::vector<EpisodeRecord> reversed(records.rbegin(), records.rend());
  const Metrics backwards = compute_metrics(reversed);
  for (size_t i = 0; i < metric_specs().size(); ++i) {
    EXPECT_EQ(first.estimates[i].low, again.estimates[i].low);
    EXPECT_EQ(first.estimates[i].high, again.estimates[i].high);
    EXPECT_EQ(first.estimates[i].low, backwards.estimates[i].low);
    EXPECT_EQ(first.estimates[i].high, backwards.estimates[i].high);
  }
  // another bootstrap seed draws other resamples: close, as 2000 resamples are, but not the same
  BootstrapOptions other;
  other.seed = 12345;
  const Estimate cp = compute_metrics(records, other)["completion"];
  EXPECT_NEAR(cp.low, first["completion"].low, 0.03);
  EXPECT_NEAR(cp.high, first["completion"].high, 0.03);
  EXPECT_TRUE(cp.low != first["completion"].low || cp.high != first["completion"].high);
}

TEST(Intervals, NoEpisodesNoEstimate) {
  const Metrics m = compute_metrics(std::vector<EpisodeRecord>{});
  EXPECT_EQ(m.episodes, 0);
  EXPECT_EQ(m["success_rate"].n, 0);
  EXPECT_EQ(m["success_rate"].routes, 0);
}

}  // namespace offroad
