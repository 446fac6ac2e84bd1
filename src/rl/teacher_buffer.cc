#include "rl/teacher_buffer.h"

#include <algorithm>

#include "offroad/error.h"

namespace offroad::rl {

ActorCriticTeacher::ActorCriticTeacher(const ActorCritic& network, bool privileged)
    : network_(network), privileged_(privileged) {}

ActorCriticOutput ActorCriticTeacher::evaluate(const ObservationBatch& observations, bool with_value) const {
  if (privileged_) {
    if (observations.privileged.rows() != network_.layout().vector_size)
      throw InputError("teacher: the environment's privileged observation has " +
                       std::to_string(observations.privileged.rows()) + " values, the teacher network expects " +
                       std::to_string(network_.layout().vector_size));
    return network_.forward(network_.normalize(observations.privileged), nn::Matrix(), nullptr, with_value);
  }
  return network_.forward(network_.normalize(observations.vector), observations.image, nullptr, with_value);
}

TeacherPolicy::Decision ActorCriticTeacher::act(const ObservationBatch& observations, Rng& rng) {
  const ActorCriticOutput out = evaluate(observations, true);
  Decision d;
  d.actions = network_.distribution().sample(out.mean, rng);
  d.log_probs = network_.distribution().log_prob(out.mean, d.actions);
  d.values = out.value;
  return d;
}

nn::RowVector ActorCriticTeacher::value(const ObservationBatch& observations) {
  return evaluate(observations, true).value;
}

nn::Matrix ActorCriticTeacher::mean_action(const ObservationBatch& observations) {
  return evaluate(observations, false).mean;
}

TeacherData fill_teacher_buffer(VecEnv& env, TeacherPolicy& teacher, int steps_per_env, double gamma, double lambda,
                                uint64_t seed) {
  const int n = env.num_envs();
  TeacherData data{RolloutBuffer(steps_per_env, n, env.layout(), env.action_size()), {}, {}, {}, {}};
  Rng rng(derive_seed(seed, {hash_name("teacher-actions")}));
  ObservationBatch obs = env.reset_all(derive_seed(seed, {hash_name("teacher-envs")}));
  for (int t = 0; t < steps_per_env; ++t) {
    TeacherPolicy::Decision decision = teacher.act(obs, rng);
    OFFROAD_CHECK(decision.actions.rows() == env.action_size() && decision.actions.cols() == n &&
                      decision.log_probs.cols() == n && decision.values.cols() == n,
                  "teacher decision has the wrong shape");
    VecStep step = env.step(decision.actions.cwiseMax(-1.0f).cwiseMin(1.0f));
    nn::RowVector final_values = nn::RowVector::Zero(n);
    bool any_truncated = false;
    for (int e = 0; e < n; ++e) any_truncated |= step.truncated[e] != 0;
    if (any_truncated) {
      final_values = teacher.value(step.final_observations);
      std::vector<int> columns;
      for (int e = 0; e < n; ++e)
        if (step.truncated[e]) {
          columns.push_back(e);
          data.truncated_samples.push_back(t * n + e);
        }
      data.truncated_final_observations.append(step.final_observations.select(columns));
    }
    data.buffer.add(t, obs, decision.actions, decision.log_probs, decision.values, step, final_values);
    data.episodes.insert(data.episodes.end(), step.finished.begin(), step.finished.end());
    obs = std::move(step.observations);
  }
  data.buffer.compute_advantages(teacher.value(obs), gamma, lambda);
  data.last_observations = std::move(obs);
  return data;
}

NextState next_state(const TeacherData& data, int sample) {
  const RolloutBuffer& b = data.buffer;
  OFFROAD_CHECK(sample >= 0 && sample < b.size(), "teacher sample index out of range");
  if (data.last_observations.size() != b.envs())
    throw InputError("teacher data: no next observations (last_observations has " +
                     std::to_string(data.last_observations.size()) + " columns, expected " + std::to_string(b.envs()) + ")");
  if (b.terminated[sample]) return {};
  if (b.truncated[sample]) {
    const auto it = std::lower_bound(data.truncated_samples.begin(), data.truncated_samples.end(), sample);
    OFFROAD_CHECK(it != data.truncated_samples.end() && *it == sample, "truncated sample without a final observation");
    return {&data.truncated_final_observations, static_cast<int>(it - data.truncated_samples.begin())};
  }
  if (sample + b.envs() < b.size()) return {&b.observations, sample + b.envs()};
  return {&data.last_observations, sample % b.envs()};
}

}  // namespace offroad::rl
