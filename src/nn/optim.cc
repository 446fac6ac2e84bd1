#include "nn/optim.h"

#include <cmath>

#include "offroad/error.h"

namespace offroad::nn {

std::vector<NamedParameter> collect_parameters(std::initializer_list<std::pair<std::string, Module*>> modules) {
  std::vector<NamedParameter> out;
  for (const auto& [name, module] : modules)
    for (NamedParameter p : module->parameters()) out.push_back({name + "." + p.name, p.parameter});
  return out;
}

Adam::Adam(std::vector<NamedParameter> parameters, const AdamConfig& config)
    : parameters_(std::move(parameters)), config_(config) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InputError("adam: " + what);
  };
  require(config.learning_rate >= 0.0 && std::isfinite(config.learning_rate),
          "learning_rate " + std::to_string(config.learning_rate) + " must be finite and >= 0");
  require(config.beta1 >= 0.0 && config.beta1 < 1.0, "beta1 " + std::to_string(config.beta1) + " must be in [0, 1)");
  require(config.beta2 >= 0.0 && config.beta2 < 1.0, "beta2 " + std::to_string(config.beta2) + " must be in [0, 1)");
  require(config.epsilon > 0.0, "epsilon " + std::to_string(config.epsilon) + " must be > 0");
  for (const auto& p : parameters_) {
    first_moment_.push_back(Eigen::MatrixXd::Zero(p.parameter->value.rows(), p.parameter->value.cols()));
    second_moment_.push_back(first_moment_.back());
  }
}

void Adam::step() {
  ++steps_;
  const double b1 = config_.beta1, b2 = config_.beta2;
  const double correction1 = 1.0 - std::pow(b1, static_cast<double>(steps_));
  const double correction2 = 1.0 - std::pow(b2, static_cast<double>(steps_));
  const double step_size = config_.learning_rate / correction1;
  const double sqrt_correction2 = std::sqrt(correction2);
  for (size_t k = 0; k < parameters_.size(); ++k) {
    Parameter& p = *parameters_[k].parameter;
    OFFROAD_CHECK(p.grad.rows() == p.value.rows() && p.grad.cols() == p.value.cols(),
                  parameters_[k].name + ": gradient shape differs from value");
    const Eigen::MatrixXd g = p.grad.cast<double>();
    first_moment_[k] = b1 * first_moment_[k] + (1.0 - b1) * g;
    second_moment_[k] = b2 * second_moment_[k] + (1.0 - b2) * g.cwiseProduct(g);
    const Eigen::MatrixXd update =
        step_size * first_moment_[k].array() / (second_moment_[k].array().sqrt() / sqrt_correction2 + config_.epsilon);
    p.value = (p.value.cast<double>() - update).cast<float>();
  }
}

void Adam::zero_grad() {
  for (auto& p : parameters_) p.parameter->grad.setZero();
}

void Adam::set_learning_rate(double learning_rate) {
  if (!(learning_rate >= 0.0 && std::isfinite(learning_rate)))
    throw InputError("adam: learning_rate " + std::to_string(learning_rate) + " must be finite and >= 0");
  config_.learning_rate = learning_rate;
}

void Adam::restore(std::vector<Eigen::MatrixXd> first, std::vector<Eigen::MatrixXd> second, long steps,
                   const std::string& source) {
  if (first.size() != parameters_.size() || second.size() != parameters_.size())
    throw InputError(source + ": the optimiser state has " + std::to_string(first.size()) + " moments, the " +
                     "network " + std::to_string(parameters_.size()) + " parameters");
  for (size_t k = 0; k < parameters_.size(); ++k) {
    const Matrix& value = parameters_[k].parameter->value;
    for (const Eigen::MatrixXd* moment : {&first[k], &second[k]})
      if (moment->rows() != value.rows() || moment->cols() != value.cols())
        throw InputError(source + ": the optimiser moment of " + parameters_[k].name + " is " +
                         std::to_string(moment->rows()) + " x " + std::to_string(moment->cols()) + ", the parameter " +
                         std::to_string(value.rows()) + " x " + std::to_string(value.cols()));
  }
  if (steps < 0) throw InputError(source + ": the optimiser's step count " + std::to_string(steps) + " is negative");
  first_moment_ = std::move(first);
  second_moment_ = std::move(second);
  steps_ = steps;
}

double global_grad_norm(const std::vector<NamedParameter>& parameters) {
  double sum = 0.0;
  for (const auto& p : parameters) sum += p.parameter->grad.cast<double>().squaredNorm();
  return std::sqrt(sum);
}

double clip_grad_norm(const std::vector<NamedParameter>& parameters, double max_norm) {
  OFFROAD_CHECK(max_norm > 0.0, "max_norm must be positive");
  const double norm = global_grad_norm(parameters);
  if (norm > max_norm) {
    const double scale = max_norm / norm;
    for (const auto& p : parameters) p.parameter->grad = (p.parameter->grad.cast<double>() * scale).cast<float>();
  }
  return norm;
}

namespace {
template <typename F>
void for_matching(const Module& from, Module& to, F&& f) {
  const auto src = from.parameters();
  const auto dst = to.parameters();
  OFFROAD_CHECK(src.size() == dst.size(), "modules have different numbers of parameters");
  for (size_t i = 0; i < src.size(); ++i) {
    const Matrix& a = src[i].parameter->value;
    Matrix& b = dst[i].parameter->value;
    OFFROAD_CHECK(src[i].name == dst[i].name && a.rows() == b.rows() && a.cols() == b.cols(),
                  "parameter " + src[i].name + " does not match " + dst[i].name);
    f(a, b);
  }
}
}  // namespace

void copy_parameters(const Module& from, Module& to) {
  for_matching(from, to, [](const Matrix& a, Matrix& b) { b = a; });
}

void polyak_update(const Module& from, Module& to, double tau) {
  OFFROAD_CHECK(tau >= 0.0 && tau <= 1.0, "tau must be in [0, 1]");
  const float t = static_cast<float>(tau);
  for_matching(from, to, [t](const Matrix& a, Matrix& b) { b = (1.0f - t) * b + t * a; });
}

}  // namespace offroad::nn
