#include "python/gym_vec_env.h"

#include <algorithm>
#include <thread>

#include "core/random.h"
#include "offroad/error.h"

namespace offroad::python {

GymVecEnv::GymVecEnv(const std::string& suite, const std::string& route, ObservationKind kind, int n, int threads) {
  if (n < 1) throw InputError("make_vec: n must be at least 1, got " + std::to_string(n));
  if (threads < 0) throw InputError("make_vec: threads must be 0 (one per core) or more, got " + std::to_string(threads));
  for (int e = 0; e < n; ++e) envs_.push_back(std::make_unique<GymEnv>(suite, route, kind));
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, n);
  // the workers own the envs' renderers (one OpenGL context per thread), so the caller only waits
  if (threads > 1) pool_ = std::make_unique<ThreadPool>(threads, ThreadPool::Caller::waits);
  seeds_.assign(n, 0);
  episodes_.assign(n, 0);
}

void GymVecEnv::put(VecResult& result, int env, const rl::EnvObservation& observation) const {
  const rl::ObservationLayout layout = envs_[env]->layout();
  std::copy(observation.vector.begin(), observation.vector.end(), result.vectors.begin() + size_t(env) * layout.vector_size);
  if (layout.has_image())
    std::copy(observation.image.begin(), observation.image.end(), result.images.begin() + size_t(env) * layout.image_size());
}

namespace {
VecResult sized(int n, const rl::ObservationLayout& layout) {
  VecResult result;
  result.vectors.resize(size_t(n) * layout.vector_size);
  if (layout.has_image()) result.images.resize(size_t(n) * layout.image_size());
  result.rewards.assign(n, 0.0);
  result.terminated.assign(n, 0);
  result.truncated.assign(n, 0);
  return result;
}
}  // namespace

VecResult GymVecEnv::reset(uint64_t seed) {
  const int n = num_envs();
  VecResult result = sized(n, layout());
  auto body = [&](size_t e, int) {
    seeds_[e] = derive_seed(seed, {uint64_t(e)});
    episodes_[e] = 0;
    put(result, int(e), envs_[e]->reset(seeds_[e]));
  };
  if (pool_) pool_->parallel_for(n, body);
  else for (int e = 0; e < n; ++e) body(e, 0);
  started_ = true;
  return result;
}

VecResult GymVecEnv::step(const float* actions) {
  if (!started_) throw InputError("step() before reset()");
  const int n = num_envs();
  VecResult result = sized(n, layout());
  std::vector<rl::EnvObservation> finals(n);
  std::vector<EnvInfo> final_infos(n);
  auto body = [&](size_t e, int) {
    rl::EnvStep step = envs_[e]->step(actions[2 * e], actions[2 * e + 1]);
    result.rewards[e] = step.reward;
    result.terminated[e] = step.terminated;
    result.truncated[e] = step.truncated;
    if (step.terminated || step.truncated) {
      final_infos[e] = envs_[e]->info();
      finals[e] = std::move(step.observation);
      put(result, int(e), envs_[e]->reset(derive_seed(seeds_[e], {++episodes_[e]})));
    } else {
      put(result, int(e), step.observation);
    }
  };
  if (pool_) pool_->parallel_for(n, body);
  else for (int e = 0; e < n; ++e) body(e, 0);
  for (int e = 0; e < n; ++e) {
    if (!result.terminated[e] && !result.truncated[e]) continue;
    result.ended.push_back(e);
    result.final_observations.push_back(std::move(finals[e]));
    result.final_infos.push_back(std::move(final_infos[e]));
  }
  return result;
}

}  // namespace offroad::python
