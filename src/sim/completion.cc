#include "sim/completion.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace offroad {

CompletionTracker::CompletionTracker(Polyline path, Vec2 goal, double goal_radius)
    : path_(std::move(path)), goal_(goal), goal_radius_(goal_radius), half_width_(goal_radius),
      stretch_(std::min(2.0 * goal_radius, path_.length())) {
  if (path_.points().size() < 2) throw std::invalid_argument("CompletionTracker: a path needs two points");
}

void CompletionTracker::reset(Vec2 position) {
  along_ = path_.project(position, 0.0, kProgressWindowAhead);
  corridor_progress_ = 0.0;
  min_goal_distance_ = std::numeric_limits<double>::infinity();
  update(position);
}

void CompletionTracker::update(Vec2 position) {
  along_ = path_.project(position, along_ - kProgressWindowBack, along_ + kProgressWindowAhead);
  if ((position - path_.point_at(along_)).norm() <= half_width_) corridor_progress_ = std::max(corridor_progress_, along_);
  min_goal_distance_ = std::min(min_goal_distance_, (position - goal_).norm());
}

double CompletionTracker::completion(Outcome outcome) const {
  if (outcome == Outcome::success) return 1.0;
  const double length = path_.length();
  if (!(length > 0)) return 0.0;
  // the goal credit: 0 at `stretch_` metres from the goal, 1 at its radius (a step, for a stretch
  // no longer than the radius: a route that starts inside its goal radius)
  const double span = stretch_ - goal_radius_;
  const double credit = span > 0 ? std::clamp((stretch_ - min_goal_distance_) / span, 0.0, 1.0)
                                 : (min_goal_distance_ <= goal_radius_ ? 1.0 : 0.0);
  const double along = std::min(corridor_progress_, length - stretch_);
  return std::clamp((along + stretch_ * credit) / length, 0.0, kFailureCompletionCap);
}

}  // namespace offroad
