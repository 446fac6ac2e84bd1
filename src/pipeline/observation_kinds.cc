#include "pipeline/observation_kinds.h"

#include "offroad/error.h"

namespace offroad {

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

}  // namespace offroad
