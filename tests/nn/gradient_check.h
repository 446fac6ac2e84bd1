// Finite-difference checks shared by the learning tests.
//
// Why float tolerances suffice: the networks run in float, so each output carries a relative
// rounding error of about 1e-7 times the (small) depth of the computation. The probe losses below
// are sums of O(10) such outputs times fixed weights, accumulated in double, so a loss value is off
// by ~1e-6 at most; a central difference with step h = 1e-2 divides that by 2h, giving ~5e-5, and
// its truncation error is h^2/6 |f'''| ~ 2e-5 for the O(1) curvatures here. A tolerance of
// 2e-3 + 1e-2 |g| is therefore far above the noise yet far below the size of any real mistake
// (a wrong sign, a missing term or a transposed index changes gradients by O(|g|)).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "core/random.h"
#include "nn/layers.h"

namespace offroad::nn::testing {

inline constexpr double kStep = 1e-2;

inline bool gradient_close(double analytic, double numeric) {
  return std::abs(analytic - numeric) <= 2e-3 + 1e-2 * std::abs(numeric);
}

inline Matrix random_matrix(int rows, int cols, Rng& rng, double scale = 1.0) {
  Matrix m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = static_cast<float>(scale * rng.normal());
  return m;
}

/// sum(weights .* m), in double.
inline double weighted_sum(const Matrix& m, const Matrix& weights) {
  return (m.cast<double>().array() * weights.cast<double>().array()).sum();
}

/// Central difference of `loss` with respect to every entry of `x` (or every `stride`-th), compared
/// with `analytic`.
inline void expect_gradient(const std::string& what, Matrix& x, const Matrix& analytic,
                            const std::function<double()>& loss, int stride = 1) {
  ASSERT_EQ(x.rows(), analytic.rows()) << what;
  ASSERT_EQ(x.cols(), analytic.cols()) << what;
  int checked = 0, failed = 0;
  for (Eigen::Index k = 0; k < x.size(); k += stride) {
    const float saved = x.data()[k];
    x.data()[k] = saved + static_cast<float>(kStep);
    const double plus = loss();
    x.data()[k] = saved - static_cast<float>(kStep);
    const double minus = loss();
    x.data()[k] = saved;
    // The step actually taken in float, not the nominal one.
    const double h = (double(saved + float(kStep)) - double(saved - float(kStep))) / 2.0;
    const double numeric = (plus - minus) / (2.0 * h);
    ++checked;
    if (!gradient_close(analytic.data()[k], numeric)) {
      if (++failed <= 5)
        ADD_FAILURE() << what << "[" << k << "]: analytic " << analytic.data()[k] << ", numeric " << numeric;
    }
  }
  EXPECT_EQ(failed, 0) << what << ": " << failed << " of " << checked << " entries differ";
  EXPECT_GT(checked, 0);
}

/// Checks dL/dinput and dL/dparameters of a layer for L = sum(weights .* layer(input)).
inline void check_layer_gradients(Layer& layer, Matrix input, uint64_t seed, int stride = 1) {
  Rng rng(seed);
  const Matrix weights = random_matrix(layer.output_size(), static_cast<int>(input.cols()), rng);
  layer.zero_grad();
  Tape tape;
  layer.forward(input, &tape);
  const Matrix grad_input = layer.backward(weights, tape);
  auto loss = [&] { return weighted_sum(layer.forward(input), weights); };
  expect_gradient("input", input, grad_input, loss, stride);
  for (const NamedParameter& p : layer.parameters()) {
    const Matrix analytic = p.parameter->grad;
    expect_gradient(p.name, p.parameter->value, analytic, loss, stride);
  }
}

}  // namespace offroad::nn::testing
