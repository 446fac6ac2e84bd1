#include "scenario/route_generator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace offroad {

namespace {

// Grid samples are sqrt(2)/2 cell from the middle of a diagonal edge, and obstacle distance is
// 1-Lipschitz, so this much extra clearance at the samples keeps the whole edge clear.
constexpr double kEdgeClearanceSlack = 0.75;

TraversabilityOptions stricter(TraversabilityOptions o) {
  o.obstacle_clearance_m += 1.0;
  o.max_grade_deg -= 1.5;
  o.max_side_slope_deg -= 1.5;
  o.ditch_clearance_m += 0.5;
  return o;
}

double round_cm(double v) { return std::round(v * 100.0) / 100.0; }

// Evenly spaced points along a polyline, no more than `spacing` apart, ends kept.
std::vector<Vec2> resample(const std::vector<Vec2>& path, double spacing) {
  const Polyline line(path);
  const int n = std::max(1, static_cast<int>(std::ceil(line.length() / spacing - 1e-9)));
  std::vector<Vec2> out;
  for (int i = 0; i <= n; ++i) out.push_back(line.point_at(line.length() * i / n));
  out.back() = path.back();
  return out;
}

double circumradius(Vec2 a, Vec2 b, Vec2 c) {
  const double area2 = std::abs((b - a).cross(c - a));
  if (area2 < 1e-12) return std::numeric_limits<double>::infinity();
  return (b - a).norm() * (c - b).norm() * (c - a).norm() / (2.0 * area2);
}

}  // namespace

double min_turn_radius(const std::vector<Vec2>& path) {
  // circles through points two apart (about 4 m on a 2 m path) see the curve, not the rounding noise
  double r = std::numeric_limits<double>::infinity();
  for (size_t i = 2; i + 2 < path.size(); ++i) r = std::min(r, circumradius(path[i - 2], path[i], path[i + 2]));
  return r;
}

bool segment_hits_obstacle(const TraversabilityMap& map, Vec2 a, Vec2 b, double distance_m) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.25)));
  for (int k = 0; k <= n; ++k) {
    const Vec2 p = a + (static_cast<double>(k) / n) * (b - a);
    if (map.terrain().obstacle_distance(p.x, p.y) < distance_m || map.ditch_at(p, false) > 0.5) return true;
  }
  return false;
}

double segment_steep_length(const TraversabilityMap& map, Vec2 a, Vec2 b) {
  const double len = (b - a).norm();
  if (len == 0) return 0;
  const Vec2 d = (1.0 / len) * (b - a);
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.5)));
  double steep = 0;
  for (int k = 0; k < n; ++k) {
    const Vec2 p = a + (len * (k + 0.5) / n) * d;
    if (!map.heading_ok(map.gradient_at(p), d)) steep += len / n;
  }
  return steep;
}

bool meets_challenge(const TraversabilityMap& map, Vec2 start, Vec2 goal, const RouteOptions& o) {
  auto obstacles = [&] { return segment_hits_obstacle(map, start, goal, o.obstacle_block_distance_m); };
  auto slopes = [&] { return segment_steep_length(map, start, goal) >= o.min_steep_length_m; };
  switch (o.challenge) {
    case RouteChallenge::none: return true;
    case RouteChallenge::obstacles: return obstacles();
    case RouteChallenge::slopes: return slopes();
    case RouteChallenge::any: return obstacles() || slopes();
  }
  return false;
}

RoutePlanner::RoutePlanner(const Terrain& terrain, const RouteOptions& options)
    : terrain_(&terrain),
      options_(options),
      nominal_(terrain, options.traversability),
      strict_(terrain, stricter(options.traversability)) {
  open_.resize(static_cast<size_t>(strict_.nx()) * strict_.ny());
  for (int iy = 0; iy < strict_.ny(); ++iy)
    for (int ix = 0; ix < strict_.nx(); ++ix) open_[strict_.index(ix, iy)] = strict_.passable(ix, iy, kEdgeClearanceSlack);
}

std::vector<Vec2> RoutePlanner::grid_path(Vec2 start, Vec2 goal) const {
  const Heightmap& h = terrain_->heightmap;
  const int nx = strict_.nx(), ny = strict_.ny();
  auto node = [&](Vec2 p) {
    const int ix = std::clamp(static_cast<int>(std::lround((p.x - h.x0) / h.cell)), 0, nx - 1);
    const int iy = std::clamp(static_cast<int>(std::lround((p.y - h.y0) / h.cell)), 0, ny - 1);
    return std::pair{ix, iy};
  };
  const auto [sx, sy] = node(start);
  const auto [gx, gy] = node(goal);
  if (!open_[strict_.index(sx, sy)] || !open_[strict_.index(gx, gy)]) return {};

  const TraversabilityOptions& o = strict_.options();
  const double tan_grade = std::tan(o.max_grade_deg * M_PI / 180), tan_side = std::tan(o.max_side_slope_deg * M_PI / 180);
  // cost per metre: 1 plus penalties for using the slope budget and for passing close to obstacles,
  // so the path keeps a margin where it can instead of grazing every limit
  auto penalty = [&](int ix, int iy, Vec2 d) {
    return traversal_penalty(strict_.gradient(ix, iy), d, strict_.obstacle_distance(ix, iy), tan_grade, tan_side,
                             o.obstacle_clearance_m);
  };

  const size_t n = static_cast<size_t>(nx) * ny;
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<unsigned char> closed(n, 0);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  const int s = static_cast<int>(strict_.index(sx, sy)), g = static_cast<int>(strict_.index(gx, gy));
  // the bindings are copied in by name: clang before 16 cannot capture structured bindings
  auto heuristic = [&, gx = gx, gy = gy](int ix, int iy) { return std::hypot(ix - gx, iy - gy) * h.cell; };
  cost[s] = 0;
  queue.push({heuristic(sx, sy), s});
  while (!queue.empty()) {
    const int k = queue.top().second;
    queue.pop();
    if (closed[k]) continue;
    closed[k] = 1;
    if (k == g) break;
    const int ix = k % nx, iy = k / nx;
    for (const auto& m : kGridMoves) {
      const int jx = ix + m[0], jy = iy + m[1];
      if (jx < 0 || jx >= nx || jy < 0 || jy >= ny) continue;
      const int j = static_cast<int>(strict_.index(jx, jy));
      if (closed[j] || !open_[j]) continue;
      const double len = std::hypot(m[0], m[1]);
      const Vec2 d{m[0] / len, m[1] / len};
      // the bilinear surface of a diagonal step mixes all four corners of its cell
      if (!strict_.heading_ok(strict_.gradient(ix, iy), d) || !strict_.heading_ok(strict_.gradient(jx, jy), d)) continue;
      if (m[0] != 0 && m[1] != 0 &&
          (!strict_.heading_ok(strict_.gradient(jx, iy), d) || !strict_.heading_ok(strict_.gradient(ix, jy), d)))
        continue;
      const double c = cost[k] + len * h.cell * (1.0 + 0.5 * (penalty(ix, iy, d) + penalty(jx, jy, d)));
      if (c < cost[j]) {
        cost[j] = c;
        parent[j] = k;
        queue.push({c + heuristic(jx, jy), j});
      }
    }
  }
  if (!closed[g]) return {};
  std::vector<Vec2> path;
  for (int k = g; k != -1; k = parent[k]) path.push_back(strict_.position(k % nx, k / nx));
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<Vec2> RoutePlanner::shortcut(const std::vector<Vec2>& path) const {
  // greedy: from each kept point, jump to the farthest point the strict map lets us reach straight;
  // stop looking after a run of failures, since feasibility is not monotonic along the path
  std::vector<Vec2> out{path.front()};
  size_t i = 0;
  while (i + 1 < path.size()) {
    size_t best = i + 1;
    int misses = 0;
    for (size_t j = i + 2; j < path.size() && misses < 24; ++j) {
      if (path_is_feasible(strict_, {path[i], path[j]})) {
        best = j;
        misses = 0;
      } else {
        ++misses;
      }
    }
    out.push_back(path[best]);
    i = best;
  }
  return out;
}

std::optional<std::vector<Vec2>> RoutePlanner::smooth(const std::vector<Vec2>& corners) const {
  // relax the points towards their neighbours' midpoint (a discrete curve-shortening flow), keeping
  // each move only if the nominal limits still hold, until the path is gentle everywhere
  std::vector<Vec2> q = resample(corners, options_.path_spacing_m);
  for (int sweep = 0; sweep < 300; ++sweep) {
    if (sweep % 10 == 0 && min_turn_radius(q) >= options_.smooth_turn_radius_m) break;
    double moved = 0;
    for (size_t i = 1; i + 1 < q.size(); ++i) {
      const Vec2 target = q[i] + 0.5 * (0.5 * (q[i - 1] + q[i + 1]) - q[i]);
      if (path_is_feasible(nominal_, {q[i - 1], target, q[i + 1]})) {
        moved = std::max(moved, (target - q[i]).norm());
        q[i] = target;
      }
    }
    if (moved < 1e-3) break;  // pinned against the limits: more sweeps change nothing
  }
  std::vector<Vec2> out = resample(q, options_.path_spacing_m);
  for (auto& p : out) p = {round_cm(p.x), round_cm(p.y)};
  if (min_turn_radius(out) < options_.min_turn_radius_m) return std::nullopt;
  if (!path_is_feasible(nominal_, out)) return std::nullopt;
  return out;
}

std::optional<std::vector<Vec2>> RoutePlanner::plan(Vec2 start, Vec2 goal) const {
  const std::vector<Vec2> grid = grid_path(start, goal);
  if (grid.size() < 2) return std::nullopt;
  return smooth(shortcut(grid));
}

std::optional<Route> random_route(const RoutePlanner& planner, Rng& rng) {
  const RouteOptions& o = planner.options();
  const TraversabilityMap& map = planner.map();
  const Heightmap& h = map.terrain().heightmap;
  const double lo_x = h.x0 + o.map_margin_m, hi_x = h.x_max() - o.map_margin_m;
  const double lo_y = h.y0 + o.map_margin_m, hi_y = h.y_max() - o.map_margin_m;
  if (lo_x >= hi_x || lo_y >= hi_y) return std::nullopt;
  auto snap = [&](Vec2 p) {
    return Vec2{round_cm(h.x0 + std::round((p.x - h.x0) / h.cell) * h.cell),
                round_cm(h.y0 + std::round((p.y - h.y0) / h.cell) * h.cell)};
  };
  auto inside = [&](Vec2 p) { return p.x >= lo_x && p.x <= hi_x && p.y >= lo_y && p.y <= hi_y; };
  // only draws that get as far as planning count as attempts; draws that leave the map or miss the
  // challenge are cheap, and capped separately
  int attempts = 0;
  for (int draw = 0; draw < 50 * o.max_attempts && attempts < o.max_attempts; ++draw) {
    const Vec2 start = snap({rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y)});
    const double heading = rng.uniform(0.0, 2.0 * M_PI);
    // the path is longer than the straight line, so aim the straight distance below the range
    const double distance = rng.uniform(0.9 * o.min_length_m, 0.8 * o.max_length_m);
    const Vec2 goal = snap(start + distance * Vec2{std::cos(heading), std::sin(heading)});
    if (!inside(start) || !inside(goal)) continue;
    // a start already within the goal radius is refused on load (an instant success)
    if ((goal - start).norm() <= o.goal_radius_m) continue;
    if (!meets_challenge(map, start, goal, o)) continue;
    ++attempts;
    const auto path = planner.plan(start, goal);
    if (!path) continue;
    const double length = Polyline(*path).length();
    if (length < o.min_length_m || length > o.max_length_m) continue;
    Route r;
    r.terrain.preset = map.terrain().preset;
    r.terrain.seed = map.terrain().seed;
    const Vec2 first = (*path)[1] - (*path)[0];
    r.start = {path->front().x, path->front().y, std::round(std::atan2(first.y, first.x) * 1e4) / 1e4};
    r.goal = path->back();
    r.goal_radius = o.goal_radius_m;
    r.time_limit_s = std::ceil(o.time_base_s + length / o.time_speed_mps);
    r.reference_path = *path;
    return r;
  }
  return std::nullopt;
}

std::optional<Route> random_route(const Terrain& terrain, const RouteOptions& options, Rng& rng) {
  return random_route(RoutePlanner(terrain, options), rng);
}

}  // namespace offroad
