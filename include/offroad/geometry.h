// Small planar geometry types shared by scenarios, controllers and the harness.
#pragma once

#include <cmath>
#include <vector>

namespace offroad {

/// A point or vector in the world's horizontal plane (x east, y north), metres.
struct Vec2 {
  double x = 0.0;
  double y = 0.0;
  friend Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
  friend Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
  friend Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
  friend bool operator==(Vec2 a, Vec2 b) = default;
  double norm() const { return std::hypot(x, y); }
  double dot(Vec2 o) const { return x * o.x + y * o.y; }
  double cross(Vec2 o) const { return x * o.y - y * o.x; }
};

/// A planar pose: position and heading (radians, counter-clockwise from +x).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
  Vec2 position() const { return {x, y}; }
  /// Expresses a world point in this pose's frame (x forward, y left).
  Vec2 to_local(Vec2 world) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    const Vec2 d = world - position();
    return {c * d.x + s * d.y, -s * d.x + c * d.y};
  }
  /// Maps a point in this pose's frame to the world.
  Vec2 to_world(Vec2 local) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * local.x - s * local.y, y + s * local.x + c * local.y};
  }
};

/// Wraps an angle to [-pi, pi).
inline double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

/// A polyline with cumulative arc length: projection of a point onto it, and points at an arc length.
class Polyline {
 public:
  Polyline() = default;
  explicit Polyline(std::vector<Vec2> points);

  const std::vector<Vec2>& points() const { return points_; }
  bool empty() const { return points_.empty(); }
  /// Total arc length, metres.
  double length() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  /// Arc length of the closest point on the polyline to p.
  double project(Vec2 p) const;
  /// Like project(), but searches only segments whose arc length lies in [s_min, s_max]; used to
  /// track progress without jumping to a far part of a route that passes close to itself.
  double project(Vec2 p, double s_min, double s_max) const;
  /// The point at arc length s (clamped to [0, length]).
  Vec2 point_at(double s) const;
  /// The unit tangent direction at arc length s.
  Vec2 tangent_at(double s) const;
  /// Signed lateral offset of p from the polyline at its projection (positive left of the direction).
  double lateral_offset(Vec2 p) const;
  /// Points every `spacing` metres from arc length s, `count` of them.
  std::vector<Vec2> resample(double s, double spacing, int count) const;

 private:
  std::vector<Vec2> points_;
  std::vector<double> cumulative_;
};

}  // namespace offroad
