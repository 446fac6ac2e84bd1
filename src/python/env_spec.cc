#include "python/env_spec.h"

#include <algorithm>

#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad::python {

ObservationKind parse_observation_kind(const std::string& name) {
  if (name == "student") return ObservationKind::student;
  if (name == "teacher") return ObservationKind::teacher;
  if (name == "state") return ObservationKind::state;
  throw InputError("observation \"" + name + "\": expected student, teacher or state");
}

const char* observation_kind_name(ObservationKind kind) {
  switch (kind) {
    case ObservationKind::student: return "student";
    case ObservationKind::teacher: return "teacher";
    case ObservationKind::state: return "state";
  }
  return "?";
}

learning::DrivingEnvConfig driving_env_config(ObservationKind kind) {
  learning::DrivingEnvConfig config;
  config.observation = kind == ObservationKind::student ? learning::DrivingObservationKind::student
                                                        : learning::DrivingObservationKind::teacher;
  if (kind == ObservationKind::state) {
    config.inputs.dense_source = learning::DenseSource::reference;
    config.inputs.height_patch_size = 1;
  }
  return config;
}

int observation_vector_size(ObservationKind kind, const learning::DrivingEnvConfig& config) {
  const int full = learning::driving_layout(config).vector_size;
  if (kind != ObservationKind::state) return full;
  return full - config.inputs.height_patch_size * config.inputs.height_patch_size;
}

std::shared_ptr<const std::vector<learning::DrivingRoute>> env_routes(const std::string& suite_name,
                                                                       const std::string& route) {
  const Suite suite = load_suite(suite_name);
  std::vector<learning::DrivingRoute> all = learning::routes_from_suite(suite);
  if (route.empty()) return std::make_shared<const std::vector<learning::DrivingRoute>>(std::move(all));
  for (auto& r : all)
    if (r.route.id == route) return std::make_shared<const std::vector<learning::DrivingRoute>>(1, std::move(r));
  if (!route.empty() && std::all_of(route.begin(), route.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
      route.size() < 9) {
    const size_t index = std::stoul(route);
    if (index < all.size())
      return std::make_shared<const std::vector<learning::DrivingRoute>>(1, std::move(all[index]));
  }
  std::string ids;
  for (const auto& r : all) ids += (ids.empty() ? "" : ", ") + r.route.id;
  throw InputError("route \"" + route + "\": suite \"" + suite.name + "\" has no such route (ids: " + ids +
                   "; or an index 0.." + std::to_string(all.size() - 1) + ")");
}

}  // namespace offroad::python
