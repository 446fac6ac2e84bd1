#include "rl/vec_env.h"

#include <algorithm>

#include "core/random.h"
#include "offroad/error.h"

namespace offroad::rl {

namespace {

void copy_column(nn::Matrix& into, int column, const std::vector<float>& values, const char* part) {
  OFFROAD_CHECK(static_cast<Eigen::Index>(values.size()) == into.rows(),
                std::string("observation ") + part + " has " + std::to_string(values.size()) + " values, expected " +
                    std::to_string(into.rows()));
  if (!values.empty()) std::copy(values.begin(), values.end(), into.col(column).data());
}

}  // namespace

ObservationBatch ObservationBatch::zeros(const ObservationLayout& layout, int n) {
  ObservationBatch batch;
  batch.vector = nn::Matrix::Zero(layout.vector_size, n);
  batch.image = nn::Matrix::Zero(layout.image_size(), n);
  batch.privileged = nn::Matrix::Zero(layout.privileged_size, n);
  return batch;
}

void ObservationBatch::set(int column, const EnvObservation& observation) {
  copy_column(vector, column, observation.vector, "vector");
  copy_column(image, column, observation.image, "image");
  copy_column(privileged, column, observation.privileged, "privileged");
}

ObservationBatch ObservationBatch::select(const std::vector<int>& columns) const {
  ObservationBatch out;
  const int n = static_cast<int>(columns.size());
  out.vector.resize(vector.rows(), n);
  out.image.resize(image.rows(), n);
  out.privileged.resize(privileged.rows(), n);
  for (int k = 0; k < n; ++k) {
    const int c = columns[k];
    OFFROAD_CHECK(c >= 0 && c < vector.cols(), "observation column out of range");
    out.vector.col(k) = vector.col(c);
    if (image.rows() > 0) out.image.col(k) = image.col(c);
    if (privileged.rows() > 0) out.privileged.col(k) = privileged.col(c);
  }
  return out;
}

void ObservationBatch::append(const ObservationBatch& other) {
  if (vector.cols() == 0 && image.cols() == 0 && privileged.cols() == 0) {
    *this = other;
    return;
  }
  const auto grow = [](nn::Matrix& into, const nn::Matrix& from, const char* part) {
    OFFROAD_CHECK(into.rows() == from.rows(), std::string("appended observations differ in their ") + part + " size");
    const Eigen::Index old = into.cols();
    into.conservativeResize(Eigen::NoChange, old + from.cols());
    into.rightCols(from.cols()) = from;
  };
  OFFROAD_CHECK(other.vector.cols() == other.image.cols() || other.image.rows() == 0, "ragged observation batch");
  grow(vector, other.vector, "vector");
  grow(image, other.image, "image");
  grow(privileged, other.privileged, "privileged");
}

ObservationBatch VecEnv::reset_all(uint64_t seed) {
  ObservationBatch batch = ObservationBatch::zeros(layout(), num_envs());
  for (int i = 0; i < num_envs(); ++i) batch.set(i, reset(i, derive_seed(seed, {static_cast<uint64_t>(i)})));
  return batch;
}

ThreadedVecEnv::ThreadedVecEnv(std::vector<std::unique_ptr<Env>> envs, ThreadPool* pool)
    : envs_(std::move(envs)), slots_(envs_.size()), pool_(pool) {
  if (envs_.empty()) throw InputError("vec env: at least one environment is required");
  layout_ = envs_[0]->layout();
  action_size_ = envs_[0]->action_size();
  for (size_t i = 1; i < envs_.size(); ++i) {
    const ObservationLayout l = envs_[i]->layout();
    if (l.vector_size != layout_.vector_size || l.image_size() != layout_.image_size() ||
        l.privileged_size != layout_.privileged_size || envs_[i]->action_size() != action_size_)
      throw InputError("vec env: environment " + std::to_string(i) + " has a different observation layout or action size");
  }
}

std::vector<EnvReplay> VecEnv::replay_state() const {
  throw InputError("this environment does not record its actions, so a run on it cannot be resumed");
}

ObservationBatch VecEnv::restore_replay(const std::vector<EnvReplay>&) {
  throw InputError("this environment does not record its actions, so a run on it cannot be resumed");
}

EnvObservation ThreadedVecEnv::reset(int env, uint64_t seed) {
  Slot& slot = slots_.at(env);
  slot = Slot{seed, 0, 0.0, 0, {}};
  return envs_[env]->reset(seed);
}

void ThreadedVecEnv::for_each_env(const std::function<void(int)>& body) {
  if (pool_) {
    pool_->parallel_for(envs_.size(), [&](size_t i, int) { body(static_cast<int>(i)); });
  } else {
    for (int i = 0; i < num_envs(); ++i) body(i);
  }
}

ObservationBatch ThreadedVecEnv::reset_all(uint64_t seed) {
  if (!pool_) return VecEnv::reset_all(seed);
  ObservationBatch batch = ObservationBatch::zeros(layout(), num_envs());
  for_each_env([&](int i) { batch.set(i, reset(i, derive_seed(seed, {static_cast<uint64_t>(i)}))); });
  return batch;
}

std::vector<EnvReplay> ThreadedVecEnv::replay_state() const { return slots_; }

ObservationBatch ThreadedVecEnv::restore_replay(const std::vector<EnvReplay>& replay) {
  const int n = num_envs();
  if (static_cast<int>(replay.size()) != n)
    throw InputError("env replay: the state has " + std::to_string(replay.size()) + " envs, the run " +
                     std::to_string(n));
  for (int i = 0; i < n; ++i) {
    const EnvReplay& r = replay[i];
    if (r.length < 0 || r.actions.size() != static_cast<size_t>(r.length) * action_size_)
      throw InputError("env replay: env " + std::to_string(i) + " has " + std::to_string(r.actions.size()) +
                       " action values for " + std::to_string(r.length) + " steps of " +
                       std::to_string(action_size_));
  }
  ObservationBatch batch = ObservationBatch::zeros(layout(), n);
  std::vector<std::string> failures(n);
  for_each_env([&](int i) {
    const EnvReplay& r = replay[i];
    EnvObservation observation = envs_[i]->reset(r.episodes == 0 ? r.seed : derive_seed(r.seed, {r.episodes}));
    for (int t = 0; t < r.length; ++t) {
      const std::vector<float> action(r.actions.begin() + static_cast<long>(t) * action_size_,
                                      r.actions.begin() + static_cast<long>(t + 1) * action_size_);
      EnvStep step = envs_[i]->step(action);
      if (step.terminated || step.truncated) {
        failures[i] = "env replay: env " + std::to_string(i) + "'s episode ended after " + std::to_string(t + 1) +
                      " of its " + std::to_string(r.length) +
                      " recorded steps (the state was written by another build or with other data)";
        return;
      }
      observation = std::move(step.observation);
    }
    batch.set(i, observation);
  });
  for (const std::string& failure : failures)
    if (!failure.empty()) throw InputError(failure);
  slots_ = replay;
  return batch;
}

VecStep ThreadedVecEnv::step(const nn::Matrix& actions) {
  const int n = num_envs();
  OFFROAD_CHECK(actions.rows() == action_size_ && actions.cols() == n, "actions must be action_size x num_envs");
  VecStep out;
  out.observations = ObservationBatch::zeros(layout_, n);
  out.final_observations = ObservationBatch::zeros(layout_, n);
  out.rewards.assign(n, 0.0);
  out.terminated.assign(n, 0);
  out.truncated.assign(n, 0);
  std::vector<EpisodeSummary> finished(n);
  std::vector<uint8_t> ended(n, 0);

  // Each index writes only its own column and slot, so the workers share nothing.
  auto body = [&](size_t index, int) {
    const int i = static_cast<int>(index);
    std::vector<float> action(actions.col(i).data(), actions.col(i).data() + action_size_);
    EnvStep result = envs_[i]->step(action);
    Slot& slot = slots_[i];
    slot.episode_return += result.reward;
    ++slot.length;
    slot.actions.insert(slot.actions.end(), action.begin(), action.end());
    out.rewards[i] = result.reward;
    out.terminated[i] = result.terminated;
    out.truncated[i] = result.truncated && !result.terminated;
    if (result.terminated || result.truncated) {
      out.final_observations.set(i, result.observation);
      finished[i] = EpisodeSummary{i, slot.episode_return, slot.length, result.success, result.terminated};
      ended[i] = 1;
      ++slot.episodes;
      slot.episode_return = 0.0;
      slot.length = 0;
      slot.actions.clear();
      out.observations.set(i, envs_[i]->reset(derive_seed(slot.seed, {slot.episodes})));
    } else {
      out.observations.set(i, result.observation);
    }
  };
  for_each_env([&](int i) { body(i, 0); });
  for (int i = 0; i < n; ++i)
    if (ended[i]) out.finished.push_back(finished[i]);
  return out;
}

}  // namespace offroad::rl
