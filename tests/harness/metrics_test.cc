#include <gtest/gtest.h>

#include "harness/metrics.h"

#include <cmath>
#include <set>

#include "../input_error_of.h"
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

TEST(Metrics, HandMadeEpisodes) {
  std::vector<EpisodeRecord> records = {record(Outcome::success, 1.0, 6.0, 0.5), record(Outcome::rollover, 0.4, 4.0, 0.7),
                                        record(Outcome::success, 1.0, 5.0, 0.6), record(Outcome::timeout, 0.8, 2.0, 0.4)};
  for (size_t i = 0; i < records.size(); ++i) records[i].route = std::to_string(i);
  const Metrics m = compute_metrics(records);
  EXPECT_EQ(m.episodes, 4);
  EXPECT_DOUBLE_EQ(m["success_rate"].mean, 0.5);
  EXPECT_DOUBLE_EQ(m["completion"].mean, 0.8);
  EXPECT_DOUBLE_EQ(m["mean_speed"].mean, 4.25);
  EXPECT_NEAR(m["time_per_decision_ms"].mean, 0.55, 1e-12);
  EXPECT_EQ(m.outcomes.at("success"), 2);
  EXPECT_EQ(m.outcomes.at("rollover"), 1);
  EXPECT_EQ(m.outcomes.at("timeout"), 1);
  EXPECT_LE(m["completion"].high, 1.0);
  EXPECT_LT(m["success_rate"].low, 0.5);
  EXPECT_GT(m["success_rate"].high, 0.5);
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

TEST(Metrics, EachSpecEqualsItsHandComputedValue) {
  // three episodes with decisions, one without (its reset threw): ti is over the three only
  std::vector<EpisodeRecord> records = {record(Outcome::success, 1.0, 6.0, 0.5), record(Outcome::stuck, 0.25, 1.0, 2.0),
                                        record(Outcome::success, 1.0, 5.0, 1.1),
                                        record(Outcome::controller_error, 0.0, 0.0, 0.0)};
  records[3].decisions = 0;
  for (size_t i = 0; i < records.size(); ++i) records[i].route = std::to_string(i);
  const Metrics m = compute_metrics(records);
  ASSERT_EQ(m.estimates.size(), metric_specs().size());
  EXPECT_DOUBLE_EQ(m["success_rate"].mean, 0.5);
  EXPECT_EQ(m["success_rate"].n, 4);
  EXPECT_EQ(m["success_rate"].routes, 4);
  // at least the Wilson interval of 2 of 4 routes
  const auto [wilson_low, wilson_high] = wilson_interval(0.5, 4);
  EXPECT_LE(m["success_rate"].low, wilson_low);
  EXPECT_GE(m["success_rate"].high, wilson_high);
  EXPECT_DOUBLE_EQ(m["completion"].mean, 0.5625);
  EXPECT_DOUBLE_EQ(m["mean_speed"].mean, 3.0);
  EXPECT_EQ(m["mean_speed"].n, 4);
  // ti: the mean of 0.5, 2.0 and 1.1 ms; the decision-less episode (and its route) does not count
  EXPECT_NEAR(m["time_per_decision_ms"].mean, 3.6 / 3, 1e-12);
  EXPECT_EQ(m["time_per_decision_ms"].n, 3);
  EXPECT_EQ(m["time_per_decision_ms"].routes, 3);
  // every interval lies in its variable's range, around its mean; the resampled ti values are
  // means of three of 0.5, 2.0 and 1.1: from 0.5 to 2.0
  for (size_t i = 0; i < metric_specs().size(); ++i) {
    const MetricSpec& spec = metric_specs()[i];
    const Estimate& e = m.estimates[i];
    EXPECT_GE(e.low, spec.lower) << spec.key;
    EXPECT_LE(e.high, spec.upper) << spec.key;
    EXPECT_LE(e.low, e.mean) << spec.key;
    EXPECT_GE(e.high, e.mean) << spec.key;
    const Estimate one = compute_metric(spec, {records});
    EXPECT_EQ(one.mean, e.mean) << spec.key;
    EXPECT_EQ(one.low, e.low) << spec.key;
  }
  EXPECT_GE(m["time_per_decision_ms"].low, 0.5);
  EXPECT_LE(m["time_per_decision_ms"].high, 2.0);
  EXPECT_THROW(m["max_speed"], std::logic_error);
}

TEST(Metrics, JsonHasEveryMetricOfTheSpecList) {
  const Metrics m = compute_metrics({record(Outcome::success, 1.0, 6.0, 0.5), record(Outcome::timeout, 0.5, 2.0, 0.25)});
  const nlohmann::json j = to_json(m);
  EXPECT_EQ(j["episodes"], 2);
  EXPECT_EQ(j["outcomes"]["timeout"], 1);
  for (const MetricSpec& spec : metric_specs()) {
    ASSERT_TRUE(j.contains(spec.key)) << spec.key;
    EXPECT_EQ(j[spec.key]["mean"].get<double>(), m[spec.key].mean) << spec.key;
    EXPECT_EQ(j[spec.key]["n"].get<int>(), m[spec.key].n) << spec.key;
  }
  EXPECT_EQ(j.size(), metric_specs().size() + 2);
}

// A record with every field away from its default.
EpisodeRecord full_record() {
  EpisodeRecord r = record(Outcome::damage, 0.3, 3.5, 1.25);
  r.suite = "hybrid";
  r.category = "obstacles";
  r.route = "hybrid-01";
  r.route_index = 3;
  r.controller = "pid";
  r.seed = 18446744073709551615ull;
  r.detail = "hit rock 4 at 5.2 m/s";
  r.route_length_m = 180.5;
  r.corridor_progress_m = 40.5;
  r.min_goal_distance_m = 140.25;
  r.distance_m = 54.25;
  r.duration_s = 15.5;
  r.decisions = 155;
  r.wall_per_decision_ms = 1.5;
  r.wall_time_s = 2.0;
  r.collisions = 2;
  r.max_abs_roll_deg = 12.5;
  r.max_abs_pitch_deg = 7.75;
  r.trajectory = {{1, 2}, {3, 4.5}, {-5.25, 6}};
  return r;
}

TEST(EpisodeRecord, EveryFieldOfTheTableRoundTripsThroughJson) {
  const EpisodeRecord r = full_record();
  const nlohmann::json j = to_json(r);
  std::set<std::string> keys;
  for (const RecordField& field : record_fields()) keys.insert(field.key);
  EXPECT_EQ(keys.size(), record_fields().size()) << "a key declared twice";
  EXPECT_EQ(j.size(), keys.size());
  for (const auto& [key, value] : j.items()) EXPECT_TRUE(keys.count(key)) << key;

  const EpisodeRecord back = record_from_json(j, "episodes.jsonl:1");
  EXPECT_EQ(back.suite, r.suite);
  EXPECT_EQ(back.category, r.category);
  EXPECT_EQ(back.route, r.route);
  EXPECT_EQ(back.route_index, r.route_index);
  EXPECT_EQ(back.controller, r.controller);
  EXPECT_EQ(back.seed, r.seed);
  EXPECT_EQ(back.outcome, r.outcome);
  EXPECT_EQ(back.detail, r.detail);
  EXPECT_EQ(back.completion, r.completion);
  EXPECT_EQ(back.route_length_m, r.route_length_m);
  EXPECT_EQ(back.corridor_progress_m, r.corridor_progress_m);
  EXPECT_EQ(back.min_goal_distance_m, r.min_goal_distance_m);
  EXPECT_EQ(back.distance_m, r.distance_m);
  EXPECT_EQ(back.duration_s, r.duration_s);
  EXPECT_EQ(back.mean_speed, r.mean_speed);
  EXPECT_EQ(back.decisions, r.decisions);
  EXPECT_EQ(back.time_per_decision_ms, r.time_per_decision_ms);
  EXPECT_EQ(back.wall_per_decision_ms, r.wall_per_decision_ms);
  EXPECT_EQ(back.wall_time_s, r.wall_time_s);
  EXPECT_EQ(back.collisions, r.collisions);
  EXPECT_EQ(back.max_abs_roll_deg, r.max_abs_roll_deg);
  EXPECT_EQ(back.max_abs_pitch_deg, r.max_abs_pitch_deg);
  ASSERT_EQ(back.trajectory.size(), r.trajectory.size());
  for (size_t i = 0; i < r.trajectory.size(); ++i) {
    EXPECT_EQ(back.trajectory[i].x, r.trajectory[i].x);
    EXPECT_EQ(back.trajectory[i].y, r.trajectory[i].y);
  }
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(j["outcome"], "damage");
  // the timing fields, and only they, are left out of the deterministic json
  const nlohmann::json d = r.deterministic_json();
  for (const RecordField& field : record_fields()) EXPECT_EQ(d.contains(field.key), !field.timing) << field.key;
  EXPECT_FALSE(d.contains("wall_per_decision_ms"));
}

TEST(EpisodeRecord, ARecordOfAnOlderRunWithoutTheOptionalFieldsReadsWithDefaults) {
  // what episodes.jsonl lines held before wall_per_decision_ms, detail, trajectory, corridor_progress_m
  // and min_goal_distance_m were recorded
  const nlohmann::json older = nlohmann::json::parse(R"({"suite": "slopes", "category": "slopes", "route": "slopes-07",
      "route_index": 6, "controller": "mppi-d+pid", "seed": 2, "outcome": "success", "completion": 1.0,
      "route_length_m": 210.0, "distance_m": 215.5, "duration_s": 40.0, "mean_speed": 5.3875, "decisions": 400,
      "time_per_decision_ms": 12.5, "wall_time_s": 9.0, "collisions": 0, "max_abs_roll_deg": 8.0,
      "max_abs_pitch_deg": 11.0})");
  const EpisodeRecord r = record_from_json(older, "old/episodes.jsonl:7");
  EXPECT_EQ(r.route, "slopes-07");
  EXPECT_EQ(r.outcome, Outcome::success);
  EXPECT_EQ(r.time_per_decision_ms, 12.5);
  EXPECT_EQ(r.wall_per_decision_ms, 0.0);
  EXPECT_EQ(r.detail, "");
  EXPECT_TRUE(r.trajectory.empty());
  // their completion was the older metric's; what the new one is computed from is unknown
  EXPECT_EQ(r.corridor_progress_m, -1.0);
  EXPECT_EQ(r.min_goal_distance_m, -1.0);
  // written again, it has every field
  EXPECT_EQ(to_json(r).size(), record_fields().size());
}

TEST(EpisodeRecord, ABadFieldIsNamedWithItsFile) {
  const nlohmann::json good = to_json(full_record());
  for (const RecordField& field : record_fields()) {
    nlohmann::json missing = good;
    missing.erase(field.key);
    if (field.optional) {
      EXPECT_NO_THROW(record_from_json(missing, "episodes.jsonl:3")) << field.key;
      continue;
    }
    const std::string message = test::input_error_of([&] { record_from_json(missing, "episodes.jsonl:3"); });
    EXPECT_NE(message.find("episodes.jsonl:3"), std::string::npos) << message;
    EXPECT_NE(message.find(field.key), std::string::npos) << message;
  }
  nlohmann::json out_of_range = good;
  out_of_range["completion"] = 1.5;
  const std::string message = test::input_error_of([&] { record_from_json(out_of_range, "episodes.jsonl:3"); });
  EXPECT_NE(message.find("completion"), std::string::npos) << message;
  nlohmann::json none = good;
  none["outcome"] = "none";
  EXPECT_NE(test::input_error_of([&] { record_from_json(none, "episodes.jsonl:3"); }).find("unknown outcome \"none\""),
            std::string::npos);
}

}  // namespace offroad
