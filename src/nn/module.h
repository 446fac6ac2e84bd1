// The building blocks every network shares: the tensor type, parameters and the tape.
//
// Layout: a batch is a float matrix with one sample per column (Eigen is column-major, so each
// sample's features are contiguous, and an image sample is its C x H x W values, channel-major).
// Modules hold parameters and their accumulated gradients but no activations: the activations that
// backward() needs go into a caller-owned Tape, so one network can run const forward passes from
// several threads at once (each with its own tape, or none for inference).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace offroad::nn {

/// A batch of samples (rows = features, columns = samples), or a parameter tensor.
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
/// One value per sample (1 x batch).
using RowVector = Eigen::Matrix<float, 1, Eigen::Dynamic>;

/// A trainable tensor and the gradient accumulated into it by backward passes.
struct Parameter {
  Matrix value;
  Matrix grad;
  /// Sets the value (and a zero gradient of the same shape).
  void reset(int rows, int cols) {
    value = Matrix::Zero(rows, cols);
    grad = Matrix::Zero(rows, cols);
  }
};

/// A parameter with its path inside a module, e.g. "encoder.2.weight".
struct NamedParameter {
  std::string name;
  Parameter* parameter;
};
struct ConstNamedParameter {
  std::string name;
  const Parameter* parameter;
};

/// What one forward pass saved for its backward pass. Containers keep one child tape per child.
struct Tape {
  std::vector<Matrix> saved;
  std::vector<Tape> children;
  int batch = 0;
};

/// Anything that owns parameters: layers, containers, distribution heads.
class Module {
 public:
  virtual ~Module() = default;

  /// All parameters in a fixed order, named by their path (the order and names are stable across
  /// builds of the same architecture; optimisers and checkpoints rely on that).
  std::vector<NamedParameter> parameters();
  std::vector<ConstNamedParameter> parameters() const;
  /// The parameters alone, in parameters() order: what code that copies values or adds gradients
  /// between two modules of one architecture (the update's shard replicas) lists once and keeps.
  std::vector<Parameter*> parameter_storage();
  /// Sets every gradient to zero.
  void zero_grad();
  /// Total number of scalars in all parameters.
  long parameter_count() const;
  /// A JSON description of the architecture (types and sizes, no values), stored in checkpoints
  /// and compared on load.
  virtual nlohmann::json describe() const = 0;
  /// Calls `visit(name, parameter)` for every parameter, names prefixed by `prefix`. Composite
  /// modules delegate to their parts with "part." prefixes.
  virtual void visit_parameters(const std::string& prefix,
                                const std::function<void(const std::string&, Parameter&)>& visit) = 0;
};

}  // namespace offroad::nn
