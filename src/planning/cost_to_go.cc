#include "planning/cost_to_go.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>

#include "offroad/error.h"
#include "planning/planning_model.h"
#include "terrain/traversability.h"

namespace offroad {

CostToGo::CostToGo(const TerrainGrid& grid, Vec2 goal, const CostToGoOptions& o) : goal_(goal) {
  if (!(o.forbidden_factor >= 1.0) || !(o.spacing_m > 0) || !(o.obstacle_clearance_m >= 0) ||
      !(o.max_grade_deg > 0 && o.max_grade_deg < 90) || !(o.max_side_slope_deg > 0 && o.max_side_slope_deg < 90))
    throw InputError("cost-to-go: options out of range (forbidden_factor >= 1, spacing > 0, limits in (0, 90) deg)");
  if (!std::isfinite(goal.x) || !std::isfinite(goal.y)) throw InputError("cost-to-go: the goal is not finite");
  const int stride = std::max(1, static_cast<int>(std::lround(o.spacing_m / grid.cell())));
  spacing_ = grid.cell() * stride;
  inv_spacing_ = 1.0f / spacing_;
  x0_ = grid.x0();
  y0_ = grid.y0();
  nx_ = (grid.nx() - 1) / stride + 1;
  ny_ = (grid.ny() - 1) / stride + 1;
  const size_t n = static_cast<size_t>(nx_) * ny_;

  // the grid's channels at the nodes
  std::vector<Vec2> gradient(n);
  std::vector<float> clearance(n);
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const TerrainGrid::Sample s = grid.at(x0_ + ix * spacing_, y0_ + iy * spacing_);
      gradient[static_cast<size_t>(iy) * nx_ + ix] = {s.grad_x, s.grad_y};
      clearance[static_cast<size_t>(iy) * nx_ + ix] = s.obstacle_distance;
    }
  const double tan_grade = std::tan(o.max_grade_deg * M_PI / 180), tan_side = std::tan(o.max_side_slope_deg * M_PI / 180);
  const double tan_any = std::hypot(tan_grade, tan_side);
  std::vector<unsigned char> open(n);
  for (size_t k = 0; k < n; ++k) open[k] = clearance[k] >= o.obstacle_clearance_m && gradient[k].norm() <= tan_any;
  auto heading_ok = [&](size_t k, Vec2 d) { return heading_within(gradient[k], d, tan_grade, tan_side); };
  auto penalty = [&](size_t k, Vec2 d) {
    return traversal_penalty(gradient[k], d, clearance[k], tan_grade, tan_side, o.obstacle_clearance_m);
  };

  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<unsigned char> closed(n, 0);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  const int gx = std::clamp(static_cast<int>(std::lround((goal.x - x0_) * inv_spacing_)), 0, nx_ - 1);
  const int gy = std::clamp(static_cast<int>(std::lround((goal.y - y0_) * inv_spacing_)), 0, ny_ - 1);
  const int g = gy * nx_ + gx;
  // the goal node's value is its distance from the goal itself, so the field is continuous there
  cost[g] = std::hypot(x0_ + gx * spacing_ - goal.x, y0_ + gy * spacing_ - goal.y);
  queue.push({cost[g], g});
  while (!queue.empty()) {
    const int k = queue.top().second;
    queue.pop();
    if (closed[k]) continue;
    closed[k] = 1;
    const int ix = k % nx_, iy = k / nx_;
    for (const auto& m : kGridMoves) {
      const int jx = ix + m[0], jy = iy + m[1];
      if (jx < 0 || jx >= nx_ || jy < 0 || jy >= ny_) continue;
      const int j = jy * nx_ + jx;
      if (closed[j]) continue;
      const double len = std::hypot(m[0], m[1]);
      const Vec2 d{m[0] / len, m[1] / len};  // the rule is symmetric in the direction of travel
      bool allowed = open[k] && open[j] && heading_ok(k, d) && heading_ok(j, d);
      if (allowed && m[0] != 0 && m[1] != 0) {
        const size_t a = static_cast<size_t>(iy) * nx_ + jx, b = static_cast<size_t>(jy) * nx_ + ix;
        allowed = heading_ok(a, d) && heading_ok(b, d);
      }
      const double metres = len * spacing_;
      const double c = cost[k] + (allowed ? metres * (1.0 + 0.5 * (penalty(k, d) + penalty(j, d)))
                                          : metres * o.forbidden_factor);
      if (c < cost[j]) {
        cost[j] = c;
        queue.push({c, j});
      }
    }
  }
  value_.resize(n);
  for (size_t k = 0; k < n; ++k) value_[k] = static_cast<float>(cost[k]);
}

float CostToGo::at(float x, float y) const {
  const float u = std::clamp((x - x0_) * inv_spacing_, 0.0f, nx_ - 1.001f);
  const float v = std::clamp((y - y0_) * inv_spacing_, 0.0f, ny_ - 1.001f);
  const int ix = static_cast<int>(u), iy = static_cast<int>(v);
  const float fx = u - ix, fy = v - iy;
  const float* row = value_.data() + static_cast<size_t>(iy) * nx_ + ix;
  const float a = row[0] + fx * (row[1] - row[0]);
  const float b = row[nx_] + fx * (row[nx_ + 1] - row[nx_]);
  return a + fy * (b - a);
}

}  // namespace offroad
