// A small continuous-control task for the learner tests: a 2-D point mass, accelerated by the
// action, must reach a goal. Reward = progress towards the goal (the drop in distance) minus a small
// action cost, plus 1 on arrival (terminated); episodes are truncated after `horizon` steps.
// The observation is (goal - position, velocity); the privileged part repeats it so a scripted
// teacher can read it the way an actor-critic teacher reads privileged inputs.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/random.h"
#include "rl/policy.h"
#include "rl/teacher_buffer.h"
#include "rl/vec_env.h"

namespace offroad::rl::testing {

class PointMassEnv : public Env {
 public:
  static constexpr double kDt = 0.1, kAccel = 3.0, kDamping = 0.97, kGoalRadius = 0.15;
  explicit PointMassEnv(int horizon = 50) : horizon_(horizon) {}
  ObservationLayout layout() const override { return {4, 0, 0, 0, 4}; }
  int action_size() const override { return 2; }
  EnvObservation reset(uint64_t seed) override {
    Rng rng(seed);
    const double angle = rng.uniform(0.0, 2.0 * M_PI), radius = rng.uniform(1.0, 2.0);
    goal_[0] = radius * std::cos(angle);
    goal_[1] = radius * std::sin(angle);
    pos_[0] = pos_[1] = vel_[0] = vel_[1] = 0.0;
    t_ = 0;
    return observe();
  }
  EnvStep step(const std::vector<float>& action) override {
    const double before = distance();
    double cost = 0.0;
    for (int k = 0; k < 2; ++k) {
      const double a = std::clamp(double(action[k]), -1.0, 1.0);
      cost += a * a;
      vel_[k] = kDamping * vel_[k] + kAccel * kDt * a;
      pos_[k] += kDt * vel_[k];
    }
    ++t_;
    EnvStep out;
    out.reward = (before - distance()) - 0.01 * cost;
    if (distance() < kGoalRadius) {
      out.reward += 1.0;
      out.terminated = out.success = true;
    } else if (t_ >= horizon_) {
      out.truncated = true;
    }
    out.observation = observe();
    return out;
  }

 private:
  double distance() const { return std::hypot(goal_[0] - pos_[0], goal_[1] - pos_[1]); }
  EnvObservation observe() const {
    std::vector<float> v = {float(goal_[0] - pos_[0]), float(goal_[1] - pos_[1]), float(vel_[0]), float(vel_[1])};
    return {v, {}, v};
  }
  int horizon_;
  double goal_[2] = {0, 0}, pos_[2] = {0, 0}, vel_[2] = {0, 0};
  int t_ = 0;
};

inline std::unique_ptr<ThreadedVecEnv> make_point_mass_envs(int n, int horizon = 50) {
  std::vector<std::unique_ptr<Env>> envs;
  for (int i = 0; i < n; ++i) envs.push_back(std::make_unique<PointMassEnv>(horizon));
  return std::make_unique<ThreadedVecEnv>(std::move(envs), nullptr);
}

/// A scripted PD teacher on the privileged observation: Gaussian around clip(kp (g - p) - kd v)
/// with a fixed std, and a value estimate of "remaining distance plus the arrival bonus".
class ScriptedPointMassTeacher : public TeacherPolicy {
 public:
  explicit ScriptedPointMassTeacher(double std = 0.3) : std_(std) {}
  static double pd(const ObservationBatch& obs, int k, int j) {
    return std::clamp(2.0 * obs.privileged(k, j) - 1.0 * obs.privileged(2 + k, j), -1.0, 1.0);
  }
  Decision act(const ObservationBatch& obs, Rng& rng) override {
    const int n = obs.size();
    Decision d;
    d.actions.resize(2, n);
    d.log_probs.resize(n);
    for (int j = 0; j < n; ++j) {
      double lp = 0.0;
      for (int k = 0; k < 2; ++k) {
        const double mean = pd(obs, k, j);
        const double a = mean + std_ * rng.normal();
        d.actions(k, j) = float(a);
        const double z = (a - mean) / std_;
        lp += -0.5 * z * z - std::log(std_) - 0.5 * std::log(2.0 * M_PI);
      }
      d.log_probs(j) = float(lp);
    }
    d.values = value(obs);
    return d;
  }
  nn::Matrix mean_action(const ObservationBatch& obs) override {
    nn::Matrix m(2, obs.size());
    for (int j = 0; j < obs.size(); ++j)
      for (int k = 0; k < 2; ++k) m(k, j) = float(pd(obs, k, j));
    return m;
  }
  nn::RowVector value(const ObservationBatch& obs) override {
    nn::RowVector v(obs.size());
    for (int j = 0; j < obs.size(); ++j) v(j) = std::hypot(obs.privileged(0, j), obs.privileged(1, j)) + 0.8f;
    return v;
  }

 private:
  double std_;
};

/// Mean return of any policy's deterministic action (PPO's mean, SAC's tanh(mean)) over `episodes`
/// fixed goals.
inline double evaluate_deterministic(const Policy& policy, int episodes, uint64_t seed) {
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    PointMassEnv env;
    EnvObservation obs = env.reset(derive_seed(seed, {uint64_t(e)}));
    for (;;) {
      ObservationBatch batch = ObservationBatch::zeros(env.layout(), 1);
      batch.set(0, obs);
      const nn::Matrix a = policy.act_deterministic(batch);
      EnvStep step = env.step({a(0, 0), a(1, 0)});
      total += step.reward;
      if (step.terminated || step.truncated) break;
      obs = step.observation;
    }
  }
  return total / episodes;
}

}  // namespace offroad::rl::testing
