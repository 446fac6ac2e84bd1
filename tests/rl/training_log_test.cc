// What every algorithm logs the same way: the means over the last finished episodes.
#include "rl/training_log.h"

#include <gtest/gtest.h>

#include <cmath>

namespace offroad::rl {
namespace {

TEST(RecentEpisodes, NaNUntilAnEpisodeFinishesThenTheMeansOfTheNewestWindow) {
  RecentEpisodes recent(3);
  IterationStats stats = blank_iteration_stats();
  stats.success_rate = 0.5;  // whatever was there is replaced
  recent.summarise(stats);
  EXPECT_TRUE(std::isnan(stats.episodic_return));
  EXPECT_TRUE(std::isnan(stats.episodic_length));
  EXPECT_TRUE(std::isnan(stats.success_rate));

  // returns 1..5, lengths 10..50, successes on the odd ones; the window keeps the last three
  for (int i = 1; i <= 5; ++i) recent.add({0, double(i), 10 * i, i % 2 == 1, true});
  recent.summarise(stats);
  EXPECT_DOUBLE_EQ(stats.episodic_return, (3 + 4 + 5) / 3.0);
  EXPECT_DOUBLE_EQ(stats.episodic_length, (30 + 40 + 50) / 3.0);
  EXPECT_DOUBLE_EQ(stats.success_rate, 2 / 3.0);
}

}  // namespace
}  // namespace offroad::rl
