// Top-down map of a terrain: hillshade over a hypsometric tint, with the no-go areas, obstacles and
// (optionally) a route drawn on top.
#include "terrain/terrain_map.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "offroad/error.h"
#include "terrain/traversability.h"

namespace offroad {

namespace {

// Colours are BGR, as OpenCV wants them.
const cv::Scalar kBoulder(105, 105, 110), kLog(40, 75, 125), kFence(30, 30, 200), kWall(70, 70, 70);
const cv::Scalar kSteep(170, 60, 190), kDitch(140, 60, 20), kPath(0, 215, 255), kStart(40, 190, 40),
    kGoal(40, 40, 225);
const cv::Vec3f kOffMap(200, 200, 200);

cv::Vec3f tint(double t) {
  // low green -> tan -> brown -> pale grey, BGR
  static const cv::Vec3f stops[] = {{70, 140, 80}, {120, 190, 200}, {70, 115, 160}, {215, 215, 220}};
  t = std::clamp(t, 0.0, 1.0) * 3.0;
  const int i = std::min(static_cast<int>(t), 2);
  const float f = static_cast<float>(t - i);
  return stops[i] * (1.0f - f) + stops[i + 1] * f;
}

void blend(cv::Vec3f& pixel, const cv::Scalar& colour, float alpha) {
  for (int c = 0; c < 3; ++c) pixel[c] = (1 - alpha) * pixel[c] + alpha * static_cast<float>(colour[c]);
}

// Shaded relief at grid resolution, north up (row 0 is the largest y).
cv::Mat relief_grid(const Terrain& terrain, const TraversabilityMap& trav) {
  const Heightmap& h = terrain.heightmap;
  const double zmin = h.min_height(), zmax = h.max_height();
  const double zrange = std::max(zmax - zmin, 1.0);
  const TraversabilityOptions& limits = trav.options();
  const double tan_any = std::hypot(std::tan(limits.max_grade_deg * M_PI / 180), std::tan(limits.max_side_slope_deg * M_PI / 180));
  cv::Mat grid(h.ny, h.nx, CV_32FC3);
  const double az = 135.0 * M_PI / 180.0, alt = 45.0 * M_PI / 180.0;  // light from the north-west
  const double lx = std::cos(alt) * std::cos(az), ly = std::cos(alt) * std::sin(az), lz = std::sin(alt);
  for (int iy = 0; iy < h.ny; ++iy)
    for (int ix = 0; ix < h.nx; ++ix) {
      const Vec2 g = trav.gradient(ix, iy);
      const double shade = std::max(0.0, (-g.x * lx - g.y * ly + lz) / std::sqrt(g.x * g.x + g.y * g.y + 1)) / lz;
      cv::Vec3f c = tint((h.at(ix, iy) - zmin) / zrange) * static_cast<float>(0.35 + 0.65 * shade);
      if (g.norm() > tan_any) blend(c, kSteep, 0.35f);
      if (trav.is_ditch(ix, iy)) blend(c, kDitch, 0.6f);
      grid.at<cv::Vec3f>(h.ny - 1 - iy, ix) = c;
    }
  return grid;
}

// The grid stretched over a window of the world. The whole map is a plain resize (the nx x ny
// samples spread over the map's extent); a window samples that same stretched image at its own
// pixel centres, so a window's pixels match the whole map's wherever the two grids line up.
cv::Mat sample_relief(const cv::Mat& grid, const Heightmap& h, const MapProjection& proj, int width, int height,
                      bool whole_map) {
  cv::Mat big;
  if (whole_map) {
    cv::resize(grid, big, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  } else {
    const double s = proj.pixels_per_metre, map_w = h.x_max() - h.x0, map_h = h.y_max() - h.y0;
    cv::Mat map_x(1, width, CV_32FC1), map_y(height, 1, CV_32FC1);
    for (int u = 0; u < width; ++u)
      map_x.at<float>(0, u) = static_cast<float>((proj.x_left + (u + 0.5) / s - h.x0) / map_w * h.nx - 0.5);
    for (int v = 0; v < height; ++v)
      map_y.at<float>(v, 0) = static_cast<float>((h.y_max() - (proj.y_top - (v + 0.5) / s)) / map_h * h.ny - 0.5);
    cv::Mat xs, ys;
    cv::repeat(map_x, height, 1, xs);
    cv::repeat(map_y, 1, width, ys);
    cv::remap(grid, big, xs, ys, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    // off the heightmap there is no terrain to show
    for (int v = 0; v < height; ++v) {
      const double y = proj.y_top - (v + 0.5) / s;
      for (int u = 0; u < width; ++u) {
        const double x = proj.x_left + (u + 0.5) / s;
        if (!h.contains(x, y)) big.at<cv::Vec3f>(v, u) = kOffMap;
      }
    }
  }
  cv::Mat image;
  big.convertTo(image, CV_8UC3);
  return image;
}

void draw_obstacles(cv::Mat& image, const std::vector<Obstacle>& obstacles, const MapProjection& proj, int shift) {
  const double s = proj.pixels_per_metre;
  auto rect = [&](const Obstacle& o, double half_along, double half_across) {
    const double c = std::cos(o.yaw), sn = std::sin(o.yaw);
    // at least one pixel thick, so thin fences stay visible at small scales
    half_across = std::max(half_across, 0.6 / s);
    std::vector<cv::Point> pts;
    for (const auto& [a, b] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}})
      pts.push_back(proj.fixed_point({o.x + c * a * half_along - sn * b * half_across, o.y + sn * a * half_along + c * b * half_across}, shift));
    return pts;
  };
  for (const auto& o : obstacles) {
    if (o.shape == Obstacle::Shape::sphere) {
      const cv::Point centre = proj.fixed_point({o.x, o.y}, shift);
      const int radius = static_cast<int>(o.size[0] * s * (1 << shift));
      cv::circle(image, centre, radius, kBoulder, cv::FILLED, cv::LINE_AA, shift);
      cv::circle(image, centre, radius, cv::Scalar(30, 30, 30), 1, cv::LINE_AA, shift);
    } else {
      const bool box = o.shape == Obstacle::Shape::box;
      const auto pts = box ? rect(o, o.size[0], o.size[1]) : rect(o, o.size[1], o.size[0]);
      const cv::Scalar colour = o.kind == "fence" ? kFence : o.kind == "log" ? kLog : kWall;
      cv::fillConvexPoly(image, pts, colour, cv::LINE_AA, shift);
    }
  }
}

void draw_route(cv::Mat& image, const Route& route, const MapProjection& proj, int shift) {
  const double s = proj.pixels_per_metre;
  auto px = [&](Vec2 p) { return proj.fixed_point(p, shift); };
  std::vector<cv::Point> line;
  for (const auto& p : route.reference_path) line.push_back(px(p));
  const int thick = std::max(2, static_cast<int>(std::lround(0.6 * s)));
  cv::polylines(image, line, false, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA, shift);
  cv::polylines(image, line, false, kPath, thick, cv::LINE_AA, shift);
  const Vec2 start = route.start.position();
  const int r_start = static_cast<int>(2.5 * s * (1 << shift));
  cv::circle(image, px(start), r_start, kStart, cv::FILLED, cv::LINE_AA, shift);
  cv::circle(image, px(start), r_start, cv::Scalar(0, 0, 0), 1, cv::LINE_AA, shift);
  const Vec2 tip = start + 8.0 * Vec2{std::cos(route.start.yaw), std::sin(route.start.yaw)};
  cv::arrowedLine(image, px(start), px(tip), kStart, std::max(2, thick), cv::LINE_AA, shift, 0.35);
  cv::circle(image, px(route.goal), static_cast<int>(route.goal_radius * s * (1 << shift)), kGoal, std::max(2, thick),
             cv::LINE_AA, shift);
  cv::circle(image, px(route.goal), static_cast<int>(1.2 * s * (1 << shift)), kGoal, cv::FILLED, cv::LINE_AA, shift);
}

// A scale bar (a round length near a fifth of the map) and a caption line, bottom left.
void draw_caption(cv::Mat& image, const Terrain& terrain, const Route* route, double map_width, double s) {
  const int width = image.cols, height = image.rows;
  double bar = 10;
  for (double c : {10.0, 20.0, 25.0, 50.0, 100.0, 200.0, 250.0, 500.0})
    if (c <= map_width / 4) bar = c;
  const int bar_px = static_cast<int>(std::lround(bar * s));
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double font_scale = std::clamp(width / 1400.0, 0.35, 0.8);
  const int x0 = 12, y0 = height - 14;
  cv::rectangle(image, cv::Point(x0 - 6, y0 - 28), cv::Point(x0 + bar_px + 70, y0 + 8), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image, cv::Point(x0, y0 - 6), cv::Point(x0 + bar_px, y0), cv::Scalar(0, 0, 0), cv::FILLED);
  cv::rectangle(image, cv::Point(x0 + bar_px / 2, y0 - 6), cv::Point(x0 + bar_px, y0), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image, cv::Point(x0, y0 - 6), cv::Point(x0 + bar_px, y0), cv::Scalar(0, 0, 0), 1);
  char text[256];
  std::snprintf(text, sizeof text, "%g m", bar);
  cv::putText(image, text, cv::Point(x0 + bar_px + 8, y0), font, font_scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const Heightmap& h = terrain.heightmap;
  std::snprintf(text, sizeof text, "%s seed %llu  z %.1f..%.1f m%s%s", terrain.preset.c_str(),
                static_cast<unsigned long long>(terrain.seed), static_cast<double>(h.min_height()),
                static_cast<double>(h.max_height()), route ? "  route " : "", route ? route->id.c_str() : "");
  cv::putText(image, text, cv::Point(x0, y0 - 14), font, font_scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

// The terrain classes and obstacle kinds, top left.
void draw_legend(cv::Mat& image) {
  const auto legend = terrain_map_key(false);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double font_scale = std::clamp(image.cols / 1400.0, 0.35, 0.8);
  const int line_h = static_cast<int>(22 * font_scale / 0.6);
  const int rows = static_cast<int>(legend.size());
  cv::rectangle(image, cv::Point(6, 6), cv::Point(static_cast<int>(140 * font_scale / 0.6), 12 + line_h * rows),
                cv::Scalar(255, 255, 255), cv::FILLED);
  for (int i = 0; i < rows; ++i) {
    const int y = 12 + line_h * i;
    cv::rectangle(image, cv::Point(12, y + 2), cv::Point(12 + line_h - 6, y + line_h - 4), legend[i].second, cv::FILLED);
    cv::putText(image, legend[i].first, cv::Point(12 + line_h, y + line_h - 6), font, font_scale, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
}

}  // namespace

cv::Point MapProjection::fixed_point(Vec2 world, int shift) const {
  const cv::Point2d p = pixel(world);
  return {static_cast<int>(std::lround(p.x * (1 << shift))), static_cast<int>(std::lround(p.y * (1 << shift)))};
}

std::vector<std::pair<std::string, cv::Scalar>> terrain_map_key(bool with_route) {
  std::vector<std::pair<std::string, cv::Scalar>> key = {{"too steep", kSteep}, {"ditch", kDitch}, {"boulder", kBoulder},
                                                         {"log", kLog},         {"fence", kFence}, {"wall", kWall}};
  if (with_route) {
    key.emplace_back("reference path", kPath);
    key.emplace_back("start", kStart);
    key.emplace_back("goal", kGoal);
  }
  return key;
}

TerrainMap render_terrain_map(const Terrain& terrain, const Route* route, const TerrainMapOptions& options) {
  const double s = options.pixels_per_metre;
  if (!(s > 0.05 && s <= 20))
    throw InputError("terrain map: pixels_per_metre " + std::to_string(s) + " out of range (0.05, 20]");
  const Heightmap& h = terrain.heightmap;
  const MapWindow window = options.window.value_or(MapWindow{h.x0, h.y0, h.x_max(), h.y_max()});
  if (!(window.x_max > window.x_min && window.y_max > window.y_min))
    throw InputError("terrain map: empty window x " + std::to_string(window.x_min) + ".." + std::to_string(window.x_max) +
                     ", y " + std::to_string(window.y_min) + ".." + std::to_string(window.y_max));
  const double width_d = std::round((window.x_max - window.x_min) * s), height_d = std::round((window.y_max - window.y_min) * s);
  if (width_d < 1 || height_d < 1 || width_d * height_d > 64.0 * (1 << 20))
    throw InputError("terrain map: a " + std::to_string(width_d) + " x " + std::to_string(height_d) +
                     " pixel image is out of range (1 pixel to 64 megapixels)");
  const int width = static_cast<int>(width_d), height = static_cast<int>(height_d);

  TerrainMap map;
  map.projection = {window.x_min, window.y_max, s};
  const TraversabilityMap trav(terrain, TraversabilityOptions{});
  map.image = sample_relief(relief_grid(terrain, trav), h, map.projection, width, height, !options.window.has_value());
  const int shift = 4;  // sub-pixel drawing
  draw_obstacles(map.image, terrain.obstacles, map.projection, shift);
  if (route) draw_route(map.image, *route, map.projection, shift);
  if (options.caption) draw_caption(map.image, terrain, route, window.x_max - window.x_min, s);
  if (options.legend) draw_legend(map.image);
  return map;
}

}  // namespace offroad
