#include <gtest/gtest.h>

#include "harness/metrics.h"
#include "offroad/error.h"

namespace offroad {

namespace {
EpisodeRecord record(Outcome outcome, double completion, double speed, double tpd_ms) {
  EpisodeRecord r;
  r.outcome = outcome;
  r.completion = completion;
  r.mean_speed = speed;
  r.decisions = 100;
  r.time_per_decision_ms = tpd_ms;
  return r;
}
}  // namespace

TEST(Metrics, WilsonIntervalMatchesReferenceValues) {
  const Estimate e = proportion_estimate(8, 10);
  EXPECT_DOUBLE_EQ(e.mean, 0.8);
  EXPECT_NEAR(e.low, 0.490162, 1e-5);
  EXPECT_NEAR(e.high, 0.943318, 1e-5);
  const Estimate none = proportion_estimate(0, 8);
  EXPECT_DOUBLE_EQ(none.low, 0.0);
  EXPECT_NEAR(none.high, 0.324408, 1e-5);
  const Estimate all = proportion_estimate(15, 15);
  EXPECT_NEAR(all.low, 0.796117, 1e-5);
  EXPECT_DOUBLE_EQ(all.high, 1.0);
}

TEST(Metrics, StudentTIntervalAndClamping) {
  const Estimate e = mean_estimate({0.2, 0.5, 0.9, 1.0});
  EXPECT_NEAR(e.mean, 0.65, 1e-12);
  EXPECT_NEAR(e.low, 0.061758, 1e-4);
  EXPECT_NEAR(e.high, 1.238242, 1e-4);
  const Estimate clamped = mean_estimate({0.2, 0.5, 0.9, 1.0}, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(clamped.high, 1.0);
  const Estimate single = mean_estimate({3.0});
  EXPECT_DOUBLE_EQ(single.low, 3.0);
  EXPECT_DOUBLE_EQ(single.high, 3.0);
}

TEST(Metrics, HandMadeEpisodes) {
  std::vector<EpisodeRecord> records = {record(Outcome::success, 1.0, 6.0, 0.5), record(Outcome::rollover, 0.4, 4.0, 0.7),
                                        record(Outcome::success, 1.0, 5.0, 0.6), record(Outcome::timeout, 0.8, 2.0, 0.4)};
  const Metrics m = compute_metrics(records);
  EXPECT_EQ(m.episodes, 4);
  EXPECT_DOUBLE_EQ(m.success_rate.mean, 0.5);
  EXPECT_DOUBLE_EQ(m.completion.mean, 0.8);
  EXPECT_DOUBLE_EQ(m.mean_speed.mean, 4.25);
  EXPECT_NEAR(m.time_per_decision_ms.mean, 0.55, 1e-12);
  EXPECT_EQ(m.outcomes.at("success"), 2);
  EXPECT_EQ(m.outcomes.at("rollover"), 1);
  EXPECT_EQ(m.outcomes.at("timeout"), 1);
  EXPECT_LE(m.completion.high, 1.0);
  EXPECT_LT(m.success_rate.low, 0.5);
  EXPECT_GT(m.success_rate.high, 0.5);
}

TEST(EpisodeRecord, JsonRoundTripAndDeterministicFieldsExcludeTiming) {
  EpisodeRecord r = record(Outcome::damage, 0.3, 3.5, 1.25);
  r.route = "hybrid-01";
  r.suite = "hybrid";
  r.category = "hybrid";
  r.controller = "pid";
  r.seed = 7;
  r.detail = "hit a boulder";
  r.trajectory = {{1, 2}, {3, 4.5}};
  r.wall_time_s = 2.0;
  const EpisodeRecord back = record_from_json(to_json(r), "episodes.jsonl:1");
  EXPECT_EQ(to_json(back), to_json(r));
  EpisodeRecord other = r;
  other.time_per_decision_ms = 99;
  other.wall_time_s = 5;
  EXPECT_EQ(other.deterministic_json(), r.deterministic_json());
  auto broken = to_json(r);
  broken["outcome"] = "exploded";
  EXPECT_THROW(record_from_json(broken, "episodes.jsonl:1"), InputError);
}

}  // namespace offroad
