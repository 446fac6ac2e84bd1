// render_terrain_map: a window of the map shows what the whole map shows there, through the
// projection it returns.
#include <gtest/gtest.h>

#include <algorithm>

#include <opencv2/core.hpp>

#include "offroad/error.h"
#include "terrain/generator.h"
#include "terrain/terrain_map.h"

namespace offroad {
namespace {

TEST(TerrainMap, AWindowMatchesTheWholeMapWhereTheyOverlap) {
  const Terrain terrain = generate_terrain({"obstacles", 4, nlohmann::json::object()});
  const Heightmap& h = terrain.heightmap;
  TerrainMapOptions options;
  options.pixels_per_metre = 2.0;
  options.legend = options.caption = false;
  const TerrainMap whole = render_terrain_map(terrain, nullptr, options);
  EXPECT_EQ(whole.projection.x_left, h.x0);
  EXPECT_EQ(whole.projection.y_top, h.y_max());

  // a window on whole pixels of the full map, off its edges on the west and north
  options.window = MapWindow{h.x0 - 20, h.y_max() - 100, h.x0 + 80, h.y_max() + 10};
  const TerrainMap part = render_terrain_map(terrain, nullptr, options);
  ASSERT_EQ(part.image.size(), cv::Size(200, 220));
  const cv::Point2d origin = whole.projection.pixel({h.x0, h.y_max()});
  const cv::Point2d in_part = part.projection.pixel({h.x0, h.y_max()});
  EXPECT_DOUBLE_EQ(origin.x, 0.0);
  EXPECT_DOUBLE_EQ(in_part.x, 40.0);
  EXPECT_DOUBLE_EQ(in_part.y, 20.0);
  const cv::Rect overlap_in_part(40, 20, 160, 200);
  const cv::Mat a = part.image(overlap_in_part), b = whole.image(cv::Rect(0, 0, 160, 200));
  // the window resamples the relief (cv::remap) where the whole map resizes it: within a few levels
  // (a sampling shifted by one grid cell averages 4), and the obstacles, drawn through the
  // projections, on the same pixels
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_LT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 0.5);
  int far_apart = 0;
  for (int y = 0; y < diff.rows; ++y)
    for (int x = 0; x < diff.cols; ++x) {
      const cv::Vec3b d = diff.at<cv::Vec3b>(y, x);
      far_apart += std::max({d[0], d[1], d[2]}) > 24;
    }
  EXPECT_LT(far_apart, 10);
  // off the heightmap: the neutral grey
  EXPECT_EQ(part.image.at<cv::Vec3b>(100, 10), cv::Vec3b(200, 200, 200));
  EXPECT_EQ(part.image.at<cv::Vec3b>(5, 100), cv::Vec3b(200, 200, 200));

  options.window = MapWindow{0, 0, 0, 10};
  EXPECT_THROW(render_terrain_map(terrain, nullptr, options), InputError);
  options.window = MapWindow{-5000, -5000, 5000, 5000};
  EXPECT_THROW(render_terrain_map(terrain, nullptr, options), InputError);  // 400 megapixels
}

}  // namespace
}  // namespace offroad
