// n GymEnvs stepped together on C++ threads (the Python package's VecEnv, `offroad.make_vec`): one
// call steps every env in parallel, fills one (n x size) observation block and resets an ended
// episode at once (Gymnasium's same-step autoreset: its final observation and info are kept).
// No Python here: module.cc binds it and releases the GIL around reset() and step().
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/thread_pool.h"
#include "python/gym_env.h"

namespace offroad::python {

/// The result of one step of every env, env e in row e.
struct VecResult {
  std::vector<float> vectors;       ///< n x vector_size, row-major
  std::vector<float> images;        ///< n x image_size (empty without an image)
  std::vector<double> rewards;
  std::vector<uint8_t> terminated, truncated;
  /// For the envs whose episode ended in this step: their last observation and info (the
  /// observation rows above hold the next episode's first one).
  std::vector<int> ended;
  std::vector<rl::EnvObservation> final_observations;
  std::vector<EnvInfo> final_infos;
};

class GymVecEnv {
 public:
  /// `n` envs on `threads` workers (at most n; 0: one per core, at most n).
  GymVecEnv(const std::string& suite, const std::string& route, ObservationKind kind, int n, int threads);
  int num_envs() const { return static_cast<int>(envs_.size()); }
  rl::ObservationLayout layout() const { return envs_.front()->layout(); }
  /// Resets env e with derive_seed(seed, {e}); later episodes of env e are seeded from that and
  /// their count. Only the observation rows of the result are filled.
  VecResult reset(uint64_t seed);
  /// `actions`: n x 2 (steer, throttle), row-major. Throws InputError before reset().
  VecResult step(const float* actions);
  EnvInfo info(int env) const { return envs_.at(env)->info(); }

 private:
  void put(VecResult& result, int env, const rl::EnvObservation& observation) const;

  std::vector<std::unique_ptr<GymEnv>> envs_;
  std::vector<uint64_t> seeds_, episodes_;
  std::unique_ptr<ThreadPool> pool_;
  bool started_ = false;
};

}  // namespace offroad::python
