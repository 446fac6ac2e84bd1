// The fast path (nn/gemm.h: OpenBLAS products, batched convolutions) against the reference path
// (the per-sample Eigen code): the same outputs and gradients, to float tolerance, for Conv2d,
// Linear and the student's encoder, and OpenBLAS called from two threads at once.
#include <gtest/gtest.h>

#include <thread>

#include "gradient_check.h"
#include "nn/gemm.h"
#include "nn/layers.h"

namespace offroad::nn {
namespace {

using testing::random_matrix;

/// Relative float tolerance: |a - b| <= kTolerance * (1 + max |b|) entry-wise. A product of a few
/// hundred terms in a different order differs by ~1e-6 relative; a wrong index by O(1).
constexpr double kTolerance = 2e-5;

void expect_close(const std::string& what, const Matrix& fast, const Matrix& reference) {
  ASSERT_EQ(fast.rows(), reference.rows()) << what;
  ASSERT_EQ(fast.cols(), reference.cols()) << what;
  const double scale = 1.0 + (reference.size() ? reference.cwiseAbs().maxCoeff() : 0.0f);
  const double error = fast.size() ? (fast - reference).cwiseAbs().maxCoeff() : 0.0f;
  EXPECT_LE(error, kTolerance * scale) << what << ": max error " << error << " at scale " << scale;
}

struct Pass {
  Matrix output, grad_input;
  std::vector<Matrix> parameter_grads;
};

/// Forward and backward of `layer` on `path`, from zeroed gradients.
Pass run(Layer& layer, const Matrix& input, const Matrix& grad_output, ComputePath path) {
  const ScopedComputePath scoped(path);
  layer.zero_grad();
  Tape tape;
  Pass pass;
  pass.output = layer.forward(input, &tape);
  pass.grad_input = layer.backward(grad_output, tape);
  for (const NamedParameter& p : layer.parameters()) pass.parameter_grads.push_back(p.parameter->grad);
  return pass;
}

void expect_same_passes(Layer& layer, int batch, uint64_t seed) {
  Rng rng(seed);
  const Matrix input = random_matrix(layer.input_size(), batch, rng);
  const Matrix grad_output = random_matrix(layer.output_size(), batch, rng);
  const Pass fast = run(layer, input, grad_output, ComputePath::fast);
  const Pass reference = run(layer, input, grad_output, ComputePath::reference);
  const std::string what = layer.describe().dump() + " batch " + std::to_string(batch);
  expect_close(what + " output", fast.output, reference.output);
  expect_close(what + " input gradient", fast.grad_input, reference.grad_input);
  const std::vector<NamedParameter> parameters = layer.parameters();
  ASSERT_EQ(fast.parameter_grads.size(), parameters.size());
  for (size_t i = 0; i < parameters.size(); ++i) {
    EXPECT_GT(reference.parameter_grads[i].norm(), 0.0f) << what << " " << parameters[i].name;
    expect_close(what + " " + parameters[i].name, fast.parameter_grads[i], reference.parameter_grads[i]);
  }
}

TEST(FastPath, IsTheDefault) { EXPECT_EQ(compute_path(), ComputePath::fast); }

TEST(FastPath, Conv2dMatchesTheReferenceForStridesPaddingAndChunks) {
  // The encoder's three shapes, and padded / odd ones; batches of 1, one partial chunk and more
  // than one chunk (the fast path stacks 64 samples per product).
  const Conv2dShape shapes[] = {{2, 64, 64, 16, 8, 4, 0}, {16, 15, 15, 32, 4, 2, 0}, {32, 6, 6, 32, 3, 1, 0},
                                {3, 9, 7, 5, 3, 2, 1},    {2, 6, 6, 4, 5, 1, 2},     {1, 5, 5, 2, 2, 3, 1}};
  uint64_t seed = 1;
  for (const Conv2dShape& shape : shapes) {
    Conv2d conv(shape);
    Rng rng(seed);
    conv.init_uniform(rng);
    for (int batch : {1, 5, 70}) {
      if (batch == 70 && shape.height == 64) batch = 66;  // two chunks, kept small
      expect_same_passes(conv, batch, ++seed);
    }
  }
}

TEST(FastPath, LinearMatchesTheReferenceAboveAndBelowTheBlasThreshold) {
  uint64_t seed = 100;
  for (const auto& [in, out] : {std::pair{4, 3}, std::pair{138, 64}, std::pair{512, 128}}) {
    Linear linear(in, out);
    Rng rng(seed);
    linear.init_uniform(rng);
    for (int batch : {1, 7, 256}) expect_same_passes(linear, batch, ++seed);
  }
}

TEST(FastPath, StudentEncoderMatchesTheReference) {
  Rng rng(7);
  Sequential encoder = make_cnn_encoder(CnnEncoderConfig{}, rng);
  expect_same_passes(encoder, 40, 8);
}

TEST(FastPath, AReferenceTapeIsRejectedByTheFastBackward) {
  // A tape holds what its own path's backward needs; mixing paths is a programming error, caught.
  Conv2d conv({1, 6, 6, 2, 3, 1, 0});
  Rng rng(3);
  conv.init_uniform(rng);
  const Matrix input = random_matrix(conv.input_size(), 3, rng);
  Tape tape;
  {
    const ScopedComputePath scoped(ComputePath::reference);
    conv.forward(input, &tape);
  }
  EXPECT_THROW(conv.backward(random_matrix(conv.output_size(), 3, rng), tape), std::exception);
}

TEST(Gemm, AllTransposesMatchEigenAndTwoThreadsAtOnceGiveTheSerialResults) {
  Rng rng(11);
  const Matrix a = random_matrix(90, 70, rng), b = random_matrix(70, 80, rng), c0 = random_matrix(90, 80, rng);
  const Matrix at = a.transpose(), bt = b.transpose();
  const Matrix expected = 0.5f * c0 + 2.0f * a * b;
  for (int mode = 0; mode < 4; ++mode) {
    Matrix c = c0;
    gemm(2.0f, mode & 1 ? at : a, mode & 1, mode & 2 ? bt : b, mode & 2, 0.5f, c);
    expect_close("gemm mode " + std::to_string(mode), c, expected);
  }
  // Two threads, each many products into its own output: each result equals the serial one bit
  // for bit (OpenBLAS runs single-threaded in each caller and shares no output).
  Matrix serial[2];
  const Matrix x[2] = {random_matrix(200, 150, rng), random_matrix(120, 150, rng)};
  const Matrix y = random_matrix(150, 100, rng);
  for (int t = 0; t < 2; ++t) {
    serial[t].resize(x[t].rows(), 100);
    blas_gemm(1.0f, x[t], false, y, false, 0.0f, serial[t]);
  }
  bool same[2] = {true, true};
  std::thread threads[2];
  for (int t = 0; t < 2; ++t)
    threads[t] = std::thread([&, t] {
      Matrix out(x[t].rows(), 100);
      for (int r = 0; r < 200; ++r) {
        blas_gemm(1.0f, x[t], false, y, false, 0.0f, out);
        same[t] = same[t] && out == serial[t];
      }
    });
  for (std::thread& thread : threads) thread.join();
  EXPECT_TRUE(same[0]);
  EXPECT_TRUE(same[1]);
}

TEST(Gemm, RejectsMismatchedShapes) {
  Matrix c(3, 3);
  EXPECT_THROW(gemm(1.0f, Matrix(3, 4), false, Matrix(5, 3), false, 0.0f, c), std::exception);
}

}  // namespace
}  // namespace offroad::nn
