// Environments for the on-policy learners: one environment (Env), and N of them stepped together
// (VecEnv) with automatic reset, batched as nn::Matrix (one environment per column).
//
// An observation has up to three parts: a float vector (what the policy normalises), an optional
// image (C x H x W floats, channel-major; not normalised) and an optional privileged vector (what a
// privileged teacher sees in the same state, used to fill TADPO's teacher buffer).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/thread_pool.h"
#include "nn/module.h"

namespace offroad::rl {

/// Sizes of the parts of an observation. A part of size 0 is absent.
struct ObservationLayout {
  int vector_size = 0;
  int image_channels = 0;
  int image_height = 0;
  int image_width = 0;
  int privileged_size = 0;
  int image_size() const { return image_channels * image_height * image_width; }
  bool has_image() const { return image_size() > 0; }
};

/// One environment's observation.
struct EnvObservation {
  std::vector<float> vector;
  std::vector<float> image;
  std::vector<float> privileged;
};

/// What one step of one environment returned.
struct EnvStep {
  EnvObservation observation;  ///< the state after the step (the final state if the episode ended)
  double reward = 0.0;
  bool terminated = false;     ///< the episode ended in a true terminal state (no bootstrapping)
  bool truncated = false;      ///< the episode was cut (time limit): bootstrap from the final state
  bool success = false;        ///< meaningful when the episode ended
};

/// One environment. Implementations own all their state, so different instances may step
/// concurrently from different threads.
class Env {
 public:
  virtual ~Env() = default;
  virtual ObservationLayout layout() const = 0;
  virtual int action_size() const = 0;
  /// Starts an episode; the seed fixes all its randomness.
  virtual EnvObservation reset(uint64_t seed) = 0;
  /// Applies an action (action_size() values, nominally in [-1, 1]).
  virtual EnvStep step(const std::vector<float>& action) = 0;
};

/// A batch of observations, one environment (or sample) per column.
struct ObservationBatch {
  nn::Matrix vector;      ///< vector_size x n
  nn::Matrix image;       ///< image_size x n (empty if the layout has no image)
  nn::Matrix privileged;  ///< privileged_size x n (empty if none)
  int size() const { return static_cast<int>(vector.cols()); }
  /// An n-column batch of zeros for `layout`.
  static ObservationBatch zeros(const ObservationLayout& layout, int n);
  /// Copies `observation` into column `column` (checks the sizes against the batch's rows).
  void set(int column, const EnvObservation& observation);
  /// The columns `columns` of every part, in that order.
  ObservationBatch select(const std::vector<int>& columns) const;
  /// Appends the columns of `other` (same part sizes, or this batch empty) after this batch's.
  void append(const ObservationBatch& other);
};

/// An episode that ended during a VecEnv step.
struct EpisodeSummary {
  int env = 0;
  double episode_return = 0.0;
  int length = 0;
  bool success = false;
  bool terminated = false;
};

/// The result of stepping every environment once.
struct VecStep {
  /// The next observation of every env: after an episode ended, the first observation of the new
  /// episode (the automatic reset).
  ObservationBatch observations;
  std::vector<double> rewards;
  std::vector<uint8_t> terminated;
  std::vector<uint8_t> truncated;
  /// The last observation of each episode that ended this step (column e is meaningful only where
  /// terminated[e] or truncated[e]); used to bootstrap truncated episodes.
  ObservationBatch final_observations;
  std::vector<EpisodeSummary> finished;
};

/// Where one environment of a VecEnv stands, enough to put a fresh one back there exactly by
/// deterministic replay: its current episode's reset seed follows from `seed` and `episodes` as the
/// automatic reset derives it, and `actions` are the ones applied since that reset (action_size per
/// step, in order). Physics, planners and observers are deterministic on one build, so resetting
/// with that seed and stepping those actions reproduces the state bit for bit.
struct EnvReplay {
  uint64_t seed = 0;            ///< the seed the env was last reset with from outside (reset / reset_all)
  uint64_t episodes = 0;        ///< episodes ended since
  double episode_return = 0.0;  ///< of the current episode so far
  int length = 0;               ///< steps of the current episode so far
  std::vector<float> actions;
};

/// N environments stepped together.
class VecEnv {
 public:
  virtual ~VecEnv() = default;
  virtual int num_envs() const = 0;
  virtual ObservationLayout layout() const = 0;
  virtual int action_size() const = 0;
  /// Resets environment `env` with `seed` and returns its first observation.
  virtual EnvObservation reset(int env, uint64_t seed) = 0;
  /// Resets every environment (env i with derive_seed(seed, {i})) and returns the observations.
  virtual ObservationBatch reset_all(uint64_t seed);
  /// Steps every env with its column of `actions` (action_size x num_envs); ended episodes are
  /// reset automatically with seeds derived from the reset seed and the episode count.
  virtual VecStep step(const nn::Matrix& actions) = 0;
  /// Every env's EnvReplay (for a training run's resume state). The default throws InputError: a
  /// VecEnv that does not record its actions cannot be resumed.
  virtual std::vector<EnvReplay> replay_state() const;
  /// Puts every env back where replay_state() saw it and returns the observations there. Throws
  /// InputError if the count differs or a replayed episode ends early (the build or data differ).
  virtual ObservationBatch restore_replay(const std::vector<EnvReplay>& replay);
};

/// A VecEnv over owned Env instances, stepped in parallel on a ThreadPool (or in the calling thread
/// when the pool is null, which is faster for tiny environments).
class ThreadedVecEnv : public VecEnv {
 public:
  /// All envs must have the same layout and action size (InputError otherwise). `pool` may be null
  /// and must outlive this object.
  ThreadedVecEnv(std::vector<std::unique_ptr<Env>> envs, ThreadPool* pool);
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  ObservationLayout layout() const override { return layout_; }
  int action_size() const override { return action_size_; }
  EnvObservation reset(int env, uint64_t seed) override;
  /// On the pool, like step(): envs that render keep their per-thread renderers on the workers
  /// instead of making one more on the calling thread.
  ObservationBatch reset_all(uint64_t seed) override;
  VecStep step(const nn::Matrix& actions) override;
  /// Each env's reset seed, episode count and the actions of its current episode, recorded as it steps.
  std::vector<EnvReplay> replay_state() const override;
  /// Resets each env to its current episode's seed and steps the recorded actions again (on the pool).
  ObservationBatch restore_replay(const std::vector<EnvReplay>& replay) override;
  Env& env(int index) { return *envs_.at(index); }

 private:
  /// An env's EnvReplay, kept up to date by reset() and step().
  using Slot = EnvReplay;
  /// Runs body(i) for every env, on the pool when there is one.
  void for_each_env(const std::function<void(int)>& body);
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<Slot> slots_;
  ThreadPool* pool_;
  ObservationLayout layout_;
  int action_size_ = 0;
};

}  // namespace offroad::rl
