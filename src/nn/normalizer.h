// A running mean / variance of observations, used to standardise network inputs. It is part of the
// policy: checkpoints store it, and a policy evaluated without it sees different inputs.
#pragma once

#include <Eigen/Core>

#include "core/json_reader.h"
#include "nn/module.h"

namespace offroad::nn {

class RunningNormalizer {
 public:
  /// `size` features; normalised values are clipped to [-clip, clip]. Starts at mean 0, variance 1
  /// and count 0 (the first update replaces them).
  explicit RunningNormalizer(int size, double clip = 10.0, double epsilon = 1e-8);

  int size() const { return static_cast<int>(mean_.size()); }
  /// Merges a batch (size x n, one sample per column) into the statistics with the parallel
  /// (Chan et al.) update, which is exact for any split into batches.
  void update(const Matrix& batch);
  /// clip((x - mean) / sqrt(var + epsilon)), per column. Safe to call from several threads.
  Matrix normalize(const Matrix& x) const;

  const Eigen::VectorXd& mean() const { return mean_; }
  /// Population variance.
  const Eigen::VectorXd& variance() const { return variance_; }
  double count() const { return count_; }
  double clip() const { return clip_; }
  double epsilon() const { return epsilon_; }

  nlohmann::json to_json() const;
  /// Replaces the statistics from to_json() output; throws InputError naming the field if it is
  /// malformed or its size differs from size().
  void load_json(const JsonField& field);

 private:
  Eigen::VectorXd mean_, variance_;
  double count_ = 0.0;
  double clip_, epsilon_;
};

}  // namespace offroad::nn
