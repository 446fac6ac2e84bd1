#include "offroad/geometry.h"

#include <algorithm>
#include <cstddef>
#include <limits>

namespace offroad {

Polyline::Polyline(std::vector<Vec2> points) : points_(std::move(points)) {
  cumulative_.resize(points_.size());
  double s = 0.0;
  for (size_t i = 0; i < points_.size(); ++i) {
    if (i > 0) s += (points_[i] - points_[i - 1]).norm();
    cumulative_[i] = s;
  }
}

double Polyline::project(Vec2 p) const {
  return project(p, -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
}

double Polyline::project(Vec2 p, double s_min, double s_max) const {
  if (points_.empty()) return 0.0;
  if (points_.size() == 1) return 0.0;
  double best_d2 = std::numeric_limits<double>::infinity();
  double best_s = std::clamp(s_min, 0.0, length());
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    if (cumulative_[i + 1] < s_min || cumulative_[i] > s_max) continue;
    const Vec2 a = points_[i], b = points_[i + 1];
    const Vec2 ab = b - a;
    const double len2 = ab.dot(ab);
    double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    double s = cumulative_[i] + t * (cumulative_[i + 1] - cumulative_[i]);
    s = std::clamp(s, s_min, s_max);
    const Vec2 q = point_at(s);
    const double d2 = (p - q).dot(p - q);
    if (d2 < best_d2) {
      best_d2 = d2;
      best_s = s;
    }
  }
  return best_s;
}

Vec2 Polyline::point_at(double s) const {
  if (points_.empty()) return {};
  if (s <= 0.0 || points_.size() == 1) return points_.front();
  if (s >= length()) return points_.back();
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const size_t i = static_cast<size_t>(it - cumulative_.begin()) - 1;
  const double seg = cumulative_[i + 1] - cumulative_[i];
  const double t = seg > 0 ? (s - cumulative_[i]) / seg : 0.0;
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

Vec2 Polyline::tangent_at(double s) const {
  if (points_.size() < 2) return {1.0, 0.0};
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), std::clamp(s, 0.0, length()));
  size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(it - cumulative_.begin(), 1)) - 1;
  i = std::min(i, points_.size() - 2);
  Vec2 d = points_[i + 1] - points_[i];
  const double n = d.norm();
  return n > 0 ? (1.0 / n) * d : Vec2{1.0, 0.0};
}

double Polyline::lateral_offset(Vec2 p) const {
  const double s = project(p);
  return tangent_at(s).cross(p - point_at(s));
}

std::vector<Vec2> Polyline::resample(double s, double spacing, int count) const {
  std::vector<Vec2> out;
  out.reserve(std::max(count, 0));
  for (int i = 0; i < count; ++i) out.push_back(point_at(s + i * spacing));
  return out;
}

}  // namespace offroad
