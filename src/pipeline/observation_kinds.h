// The observation kinds offered beyond the C++ learners (the Python package's envs and controllers,
// `offroad dataset`; docs/python.md) and the driving-env configuration each one observes through.
//
// The three kinds are the C++ training env's (learning/driving_env.h) observations:
//  - "teacher": the privileged teacher vector (DrivingObservationConfig's defaults: MPPI-d guidance,
//    the exact height patch);
//  - "student": the student vector and its onboard depth-image stack;
//  - "state": the vehicle state and the route ahead without perception: proprioception, the
//    reference path's dense points and the goal - the teacher vector's first values, from an env
//    whose dense guidance is the reference path and whose height patch is one sample, which the
//    state leaves out. Cheap (no planner, no camera): what a quick RL experiment starts from.
#pragma once

#include <string>

#include "learning/driving_env.h"

namespace offroad {

enum class ObservationKind { student, teacher, state };

/// "student", "teacher" or "state"; InputError naming the value otherwise.
ObservationKind parse_observation_kind(const std::string& name);
const char* observation_kind_name(ObservationKind kind);

/// The training env's configuration for `kind` (the reward and world options are the defaults).
learning::DrivingEnvConfig driving_env_config(ObservationKind kind);
/// The length of the observation vector of `kind` under `config` (the state: a prefix of the
/// teacher vector).
int observation_vector_size(ObservationKind kind, const learning::DrivingEnvConfig& config);

}  // namespace offroad
