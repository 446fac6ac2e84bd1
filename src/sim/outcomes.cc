#include "sim/outcomes.h"

#include <cmath>
#include <cstdio>

namespace offroad {

bool is_fault_outcome(Outcome outcome) {
  return outcome == Outcome::controller_error || outcome == Outcome::controller_timeout ||
         outcome == Outcome::sim_unstable;
}

const char* outcome_name(Outcome outcome) {
  switch (outcome) {
    case Outcome::none: return "none";
    case Outcome::success: return "success";
    case Outcome::timeout: return "timeout";
    case Outcome::rollover: return "rollover";
    case Outcome::stuck: return "stuck";
    case Outcome::damage: return "damage";
    case Outcome::out_of_bounds: return "out_of_bounds";
    case Outcome::sim_unstable: return "sim_unstable";
    case Outcome::controller_error: return "controller_error";
    case Outcome::controller_timeout: return "controller_timeout";
  }
  return "none";
}

std::optional<Outcome> outcome_from_name(const std::string& name) {
  for (Outcome o : {Outcome::none, Outcome::success, Outcome::timeout, Outcome::rollover, Outcome::stuck,
                    Outcome::damage, Outcome::out_of_bounds, Outcome::sim_unstable, Outcome::controller_error,
                    Outcome::controller_timeout}) {
    if (name == outcome_name(o)) return o;
  }
  return std::nullopt;
}

namespace {
// the details' numbers, as the World writes its MJCF ones: shortest exact-enough form
std::string shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
}  // namespace

OutcomeRules::OutcomeRules(const Route& route, const Heightmap& map, const Limits& limits)
    : route_(route), map_(map), limits_(limits) {}

void OutcomeRules::reset(double start_progress) {
  progress_history_.clear();
  progress_history_.emplace_back(0.0, start_progress);
}

Judgement OutcomeRules::judge(const VehicleAfterStep& v) {
  const double t = v.time;
  auto& history = progress_history_;
  history.emplace_back(t, v.max_progress);
  // keep the newest entry at least stuck_time_s old, the start of the window
  while (history.size() >= 2 && history[1].first <= t - limits_.stuck_time_s + 1e-9) history.pop_front();

  Judgement j;
  const Vec2 p = v.position;
  const double margin = limits_.edge_margin_m;
  if (std::abs(v.roll) > limits_.rollover_angle || std::abs(v.pitch) > limits_.rollover_angle || v.up_z < 0.3) {
    j.outcome = Outcome::rollover;
    j.detail = "roll " + shortest(std::round(v.roll * 180 / M_PI)) + " deg, pitch " +
               shortest(std::round(v.pitch * 180 / M_PI)) + " deg";
  } else if (p.x < map_.x0 + margin || p.x > map_.x_max() - margin || p.y < map_.y0 + margin ||
             p.y > map_.y_max() - margin) {
    j.outcome = Outcome::out_of_bounds;
    j.detail = "at (" + shortest(std::round(p.x)) + ", " + shortest(std::round(p.y)) + ")";
  } else if ((p - route_.goal).norm() <= route_.goal_radius) {
    j.outcome = Outcome::success;
  } else if (history.front().first <= t - limits_.stuck_time_s + 1e-9 &&
             v.max_progress - history.front().second < limits_.stuck_progress_m) {
    j.outcome = Outcome::stuck;
    j.detail = "progress " + shortest(std::round((v.max_progress - history.front().second) * 100) / 100) + " m in " +
               shortest(limits_.stuck_time_s) + " s";
  } else if (t >= route_.time_limit_s - 1e-9) {
    j.outcome = Outcome::timeout;
  }
  return j;
}

}  // namespace offroad
