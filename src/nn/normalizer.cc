#include "nn/normalizer.h"

#include <cmath>

#include "offroad/error.h"

namespace offroad::nn {

RunningNormalizer::RunningNormalizer(int size, double clip, double epsilon)
    : mean_(Eigen::VectorXd::Zero(size)), variance_(Eigen::VectorXd::Ones(size)), clip_(clip), epsilon_(epsilon) {
  OFFROAD_CHECK(size > 0, "normaliser size must be positive");
  if (!(clip > 0.0)) throw InputError("normaliser: clip " + std::to_string(clip) + " must be > 0");
  if (!(epsilon > 0.0)) throw InputError("normaliser: epsilon " + std::to_string(epsilon) + " must be > 0");
}

void RunningNormalizer::update(const Matrix& batch) {
  OFFROAD_CHECK(batch.rows() == size(), "normaliser batch has " + std::to_string(batch.rows()) +
                                            " rows, expected " + std::to_string(size()));
  const double m = static_cast<double>(batch.cols());
  if (m == 0) return;
  const Eigen::MatrixXd x = batch.cast<double>();
  const Eigen::VectorXd batch_mean = x.rowwise().mean();
  const Eigen::VectorXd batch_var = (x.colwise() - batch_mean).array().square().rowwise().sum() / m;
  const double total = count_ + m;
  const Eigen::VectorXd delta = batch_mean - mean_;
  const Eigen::VectorXd m2 = variance_ * count_ + batch_var * m + delta.cwiseProduct(delta) * (count_ * m / total);
  mean_ += delta * (m / total);
  variance_ = m2 / total;
  count_ = total;
}

Matrix RunningNormalizer::normalize(const Matrix& x) const {
  OFFROAD_CHECK(x.rows() == size(), "normaliser input has " + std::to_string(x.rows()) + " rows, expected " +
                                        std::to_string(size()));
  const Eigen::ArrayXd inv_std = (variance_.array() + epsilon_).rsqrt();
  Matrix out(x.rows(), x.cols());
  for (Eigen::Index n = 0; n < x.cols(); ++n)
    out.col(n) = ((x.col(n).cast<double>().array() - mean_.array()) * inv_std).cwiseMax(-clip_).cwiseMin(clip_)
                     .cast<float>()
                     .matrix();
  return out;
}

nlohmann::json RunningNormalizer::to_json() const {
  // nlohmann writes doubles with round-trip precision, so a loaded normaliser is bit-identical.
  return {{"size", size()},
          {"count", count_},
          {"clip", clip_},
          {"epsilon", epsilon_},
          {"mean", std::vector<double>(mean_.data(), mean_.data() + mean_.size())},
          {"variance", std::vector<double>(variance_.data(), variance_.data() + variance_.size())}};
}

void RunningNormalizer::load_json(const JsonField& field) {
  const long long n = field["size"].integer(1, 1 << 28);
  if (n != size())
    field["size"].fail("normaliser has " + std::to_string(n) + " features in the file but " +
                       std::to_string(size()) + " in the network");
  const JsonField mean = field["mean"], variance = field["variance"];
  if (static_cast<long long>(mean.size()) != n) mean.fail("expected " + std::to_string(n) + " values");
  if (static_cast<long long>(variance.size()) != n) variance.fail("expected " + std::to_string(n) + " values");
  Eigen::VectorXd new_mean(n), new_variance(n);
  for (long long i = 0; i < n; ++i) {
    new_mean(i) = mean.at(i).number();
    new_variance(i) = variance.at(i).number(0.0);
  }
  const double clip = field["clip"].number(0.0), epsilon = field["epsilon"].number(0.0);
  if (!(clip > 0.0)) field["clip"].fail("must be > 0");
  if (!(epsilon > 0.0)) field["epsilon"].fail("must be > 0");
  mean_ = new_mean;
  variance_ = new_variance;
  count_ = field["count"].number(0.0);
  clip_ = clip;
  epsilon_ = epsilon;
}

}  // namespace offroad::nn
