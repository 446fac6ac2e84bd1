#include "offroad/controller.h"

#include <algorithm>
#include <cmath>

namespace offroad {

Action clamp_action(const Action& action) {
  // std::clamp would return a NaN unchanged too, but only by the accident of its comparisons
  auto clamp = [](double v) { return std::isnan(v) ? v : std::clamp(v, -1.0, 1.0); };
  return {clamp(action.steer), clamp(action.throttle)};
}

Action Controller::act(const Observation& observation) {
  const Action decided = decide(observation);
  if (!std::isfinite(decided.steer) || !std::isfinite(decided.throttle))
    throw NonFiniteAction("non-finite action (steer " + std::to_string(decided.steer) + ", throttle " +
                          std::to_string(decided.throttle) + ")");
  return clamp_action(decided);
}

}  // namespace offroad
