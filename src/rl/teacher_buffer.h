// TADPO's teacher side (docs/method.md, "The TADPO objective"): a frozen teacher policy, the teacher buffer it
// fills once while the *student's* observations are recorded, and the order in which an update
// interleaves teacher and student minibatches (that one in tadpo.h). Every teacher-guided learner
// (TADPO, PPO+BC, BC, DAgger, IQL, SAC+teacher) uses the policy and the buffer declared here; the
// TADPO update itself is PpoTrainer's (trainer.h).
#pragma once

#include <cstdint>
#include <vector>

#include "rl/actor_critic.h"
#include "rl/rollout.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// A policy that acts for the teacher buffer: actions sampled from mu(. | s_teacher), their
/// log-probabilities and the teacher's critic values. It reads whichever observation part it needs
/// (an actor-critic teacher: the privileged vector).
class TeacherPolicy {
 public:
  struct Decision {
    nn::Matrix actions;       ///< action_size x n
    nn::RowVector log_probs;  ///< log mu(a | s_teacher)
    nn::RowVector values;     ///< V_teacher(s_teacher)
  };
  virtual ~TeacherPolicy() = default;
  virtual Decision act(const ObservationBatch& observations, Rng& rng) = 0;
  virtual nn::RowVector value(const ObservationBatch& observations) = 0;
  /// The teacher's deterministic action (its mean, unclipped): the label DAgger trains on.
  virtual nn::Matrix mean_action(const ObservationBatch& observations) = 0;
};

/// A trained actor-critic as a frozen teacher. With `privileged` it reads the observations'
/// privileged part as its vector observation (and no image); otherwise the ordinary parts.
class ActorCriticTeacher : public TeacherPolicy {
 public:
  ActorCriticTeacher(const ActorCritic& network, bool privileged);
  Decision act(const ObservationBatch& observations, Rng& rng) override;
  nn::RowVector value(const ObservationBatch& observations) override;
  nn::Matrix mean_action(const ObservationBatch& observations) override;

 private:
  ActorCriticOutput evaluate(const ObservationBatch& observations, bool with_value) const;
  const ActorCritic& network_;
  bool privileged_;
};

/// The teacher buffer: raw student observations (vector, image) and privileged ones, the teacher's
/// actions, log mu, teacher values, rewards, episode starts, and GAE advantages / lambda-returns
/// computed with the teacher's critic.
///
/// The transitions' next states (for off-policy learners such as IQL): sample i = t * envs + e is
/// followed by sample i + envs unless its episode ended (buffer.terminated / buffer.truncated) or t
/// is the last step; then the next state is the truncated episode's final observation or
/// `last_observations` column e. A terminated sample has no next state (done = 1).
struct TeacherData {
  RolloutBuffer buffer;
  std::vector<EpisodeSummary> episodes;  ///< the teacher's episodes that ended while filling
  ObservationBatch last_observations;    ///< one column per env: the observations after the last step
  std::vector<int> truncated_samples;    ///< buffer indices of the truncated samples, ascending ...
  ObservationBatch truncated_final_observations;  ///< ... and their episodes' final observations
};

/// Where the next state of buffer sample `sample` is stored: column `column` of `*batch` (the
/// buffer's observations, last_observations or truncated_final_observations), or batch null for a
/// terminated sample (done = 1, no next state). Throws InputError if the data has no next states
/// (last_observations empty).
struct NextState {
  const ObservationBatch* batch = nullptr;
  int column = 0;
};
NextState next_state(const TeacherData& data, int sample);

/// Lets the frozen teacher drive `env` for `steps_per_env` steps per env (starting from
/// reset_all(seed)), actions sampled with an Rng seeded from `seed`; the actions sent to the env are
/// clipped to [-1, 1], the stored ones are the samples (whose log mu is stored).
TeacherData fill_teacher_buffer(VecEnv& env, TeacherPolicy& teacher, int steps_per_env, double gamma, double lambda,
                                uint64_t seed);

}  // namespace offroad::rl
