// The routes `offroad.make` and `offroad.make_vec` run on (the observation kinds and their env
// configuration are pipeline/observation_kinds.h's, shared with `offroad dataset`).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "learning/driving_env.h"
#include "pipeline/observation_kinds.h"

namespace offroad::python {

/// The routes an env draws from: the suite's route `route` (an id, or an index as decimal digits),
/// or all of them when `route` is empty. InputError naming the suite and the route otherwise.
std::shared_ptr<const std::vector<learning::DrivingRoute>> env_routes(const std::string& suite, const std::string& route);

}  // namespace offroad::python
