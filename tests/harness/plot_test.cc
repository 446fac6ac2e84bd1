// The figures' drawing primitives (harness/plot.h): a series lands where its data says, breaks at a
// missing value, stays inside its axes; ticks are round; a measured legend is the height it draws;
// a written PNG reads back as the image.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../temp_dir.h"
#include "harness/plot.h"
#include "offroad/error.h"

namespace offroad {
namespace {

// Whether the pixel at `p` (rounded) or one next to it has `colour`: antialiasing blends the edges.
bool has_colour_near(const cv::Mat& image, cv::Point2d p, const cv::Scalar& colour) {
  const cv::Vec3b want(static_cast<uchar>(colour[0]), static_cast<uchar>(colour[1]), static_cast<uchar>(colour[2]));
  const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const cv::Vec3b c = image.at<cv::Vec3b>(y + dy, x + dx);
      if (std::abs(c[0] - want[0]) + std::abs(c[1] - want[1]) + std::abs(c[2] - want[2]) <= 6) return true;
    }
  return false;
}

int pixels_of(const cv::Mat& image, const cv::Scalar& colour) {
  cv::Mat mask;
  cv::inRange(image, colour - cv::Scalar(3, 3, 3), colour + cv::Scalar(3, 3, 3), mask);
  return cv::countNonZero(mask);
}

TEST(Plot, TwentyFourRowsGetTwentyFourDistinctColours) {
  for (size_t i = 0; i < 24; ++i)  // the bundled table has 21 rows
    for (size_t j = 0; j < i; ++j) {
      const cv::Scalar a = plot::colour(i), b = plot::colour(j);
      EXPECT_GT(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]), 60) << i << " vs " << j;
    }
}

TEST(Plot, ASeriesIsDrawnWhereItsDataSaysAndBreaksAtAMissingValue) {
  cv::Mat image(300, 400, CV_8UC3, plot::kWhite);
  const plot::Axes axes{{50, 40, 300, 200}, 10.0, -1.0, 1.0, 2.0, 0.5};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // y = 0.5 from x 0 to 4, missing at 5, then y = -0.5 from 6 to 10
  const plot::Series series{{0, 2, 4, 5, 6, 8, 10}, {0.5, 0.5, 0.5, nan, -0.5, -0.5, -0.5}};
  const cv::Scalar red(0, 0, 255);
  plot::draw_series(image, axes, series, red, 3);

  EXPECT_EQ(axes.at(0, 1.0), cv::Point2d(50, 40));     // the top left corner is (0, y_hi)
  EXPECT_EQ(axes.at(10, -1.0), cv::Point2d(350, 240)); // the bottom right is (x_max, y_lo)
  for (double x : {0.5, 1.0, 3.0, 3.9}) EXPECT_TRUE(has_colour_near(image, axes.at(x, 0.5), red)) << x;
  for (double x : {6.1, 7.0, 9.5}) EXPECT_TRUE(has_colour_near(image, axes.at(x, -0.5), red)) << x;
  // nothing joins the two runs across the missing value, nor is drawn where the data is not
  EXPECT_FALSE(has_colour_near(image, axes.at(5, 0.0), red));
  EXPECT_FALSE(has_colour_near(image, axes.at(2, -0.5), red));
  EXPECT_FALSE(has_colour_near(image, axes.at(8, 0.5), red));
  // a lone finite point between missing values is still a dot
  cv::Mat dot(300, 400, CV_8UC3, plot::kWhite);
  plot::draw_series(dot, axes, {{3, 4, 5}, {nan, 0.0, nan}}, red, 3);
  EXPECT_TRUE(has_colour_near(dot, axes.at(4, 0.0), red));
}

TEST(Plot, ASeriesStaysInsideItsAxes) {
  cv::Mat image(300, 400, CV_8UC3, plot::kWhite);
  const plot::Axes axes{{100, 100, 100, 100}, 1.0, 0.0, 1.0, 0.5, 0.5};
  const cv::Scalar blue(255, 0, 0);
  plot::draw_series(image, axes, {{0, 1}, {-5, 5}}, blue, 3);  // far beyond y_lo and y_hi
  EXPECT_GT(pixels_of(image(axes.plot), blue), 0);
  EXPECT_EQ(pixels_of(image, blue), pixels_of(image(axes.plot), blue));
}

TEST(Plot, AxesTicksAreRoundAndLabelledShort) {
  EXPECT_DOUBLE_EQ(plot::nice_step(1.0, 5), 0.2);
  EXPECT_DOUBLE_EQ(plot::nice_step(9.0, 5), 2.0);
  EXPECT_DOUBLE_EQ(plot::nice_step(2.2e6, 5), 5e5);
  EXPECT_DOUBLE_EQ(plot::nice_step(3.0, 3), 1.0);
  EXPECT_EQ(plot::tick_label(1.5e6, 5e5), "1.5M");
  EXPECT_EQ(plot::tick_label(250000, 50000), "250k");
  EXPECT_EQ(plot::tick_label(0.6000000001, 0.2), "0.6");
  EXPECT_EQ(plot::tick_label(500, 100), "500");

  cv::Mat image(300, 400, CV_8UC3, plot::kWhite);
  const plot::Axes axes{{60, 40, 300, 200}, 10.0, 0.0, 1.0, 2.0, 0.5};
  plot::draw_axes(image, axes, "title", "x");
  // a grid line at every x tick (0, 2, ..., 10): the frame at the ends, grey between
  for (double x : {2.0, 4.0, 6.0, 8.0})
    EXPECT_TRUE(has_colour_near(image, axes.at(x, 0.25), plot::kGridLine)) << x;
  EXPECT_TRUE(has_colour_near(image, axes.at(0, 0.25), plot::kInk));
  EXPECT_TRUE(has_colour_near(image, axes.at(10, 0.25), plot::kInk));
  EXPECT_FALSE(has_colour_near(image, axes.at(3, 0.25), plot::kGridLine));
}

TEST(Plot, AMeasuredLegendIsTheHeightItDrawsAndWrapsToItsWidth) {
  std::vector<plot::LegendEntry> entries;
  for (int i = 0; i < 12; ++i)
    entries.push_back({"entry " + std::to_string(i), [i](cv::Mat& m, cv::Point p) {
                         cv::rectangle(m, p, p + cv::Point(24, 14), plot::colour(i), cv::FILLED);
                       }});
  const int one_line = plot::flow_legend(nullptr, {entries[0]}, {10, 10}, 1000);
  const int narrow = plot::flow_legend(nullptr, entries, {10, 10}, 200);
  EXPECT_GT(narrow, 3 * one_line);
  cv::Mat image(narrow + 40, 240, CV_8UC3, plot::kWhite);
  EXPECT_EQ(plot::flow_legend(&image, entries, {10, 10}, 200), narrow);
  // the last entry's swatch sits on the last line, inside the width
  EXPECT_GT(pixels_of(image(cv::Rect(0, 10 + narrow - one_line, 240, one_line)), plot::colour(11)), 0);
  EXPECT_EQ(pixels_of(image(cv::Rect(215, 0, 25, image.rows)), plot::colour(11)), 0);
}

TEST(Plot, APngWrittenReadsBackAsTheImage) {
  const auto dir = test::temp_dir("plot/png");
  cv::Mat image(20, 30, CV_8UC3, plot::kWhite);
  cv::line(image, {0, 0}, {29, 19}, plot::colour(2), 2);
  plot::write_png(image, dir / "nested" / "line.png");
  const cv::Mat back = cv::imread((dir / "nested" / "line.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  EXPECT_THROW(plot::write_png(cv::Mat(), dir / "empty.png"), std::exception);
}

}  // namespace
}  // namespace offroad
