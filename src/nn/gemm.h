// The matrix products of the layers in one place. The fast path (the default) sends products of at
// least kBlasMinWork multiply-adds to OpenBLAS's cblas_sgemm, run single-threaded in the calling
// thread (the library does its own threading: the 2-shard update, the env pool), and smaller ones
// to Eigen; Conv2d then also convolves a chunk of samples with one product per layer and pass. The
// reference path is the original per-sample Eigen code, kept as what the tests compare the fast
// path with (tests/nn/nn_fast_path_test.cc).
#pragma once

#include <Eigen/Core>

#include "nn/module.h"

namespace offroad::nn {

/// Which implementation the layers use for their products.
enum class ComputePath {
  fast,       ///< OpenBLAS for large products, batched convolutions (the default)
  reference,  ///< Eigen products only, convolutions one sample at a time
};
/// The process-wide path (read by every forward and backward pass).
ComputePath compute_path();
/// Switches the path for the whole process; only while no network runs (tests, benchmarks).
void set_compute_path(ComputePath path);

/// Sets a path for its lifetime and restores the previous one.
class ScopedComputePath {
 public:
  explicit ScopedComputePath(ComputePath path) : previous_(compute_path()) { set_compute_path(path); }
  ~ScopedComputePath() { set_compute_path(previous_); }
  ScopedComputePath(const ScopedComputePath&) = delete;
  ScopedComputePath& operator=(const ScopedComputePath&) = delete;

 private:
  ComputePath previous_;
};

/// A column-major float matrix view (a Matrix, a Map or a block of whole columns' rows).
using MatrixRef = Eigen::Ref<Matrix, 0, Eigen::OuterStride<>>;
using ConstMatrixRef = Eigen::Ref<const Matrix, 0, Eigen::OuterStride<>>;

/// Products with fewer multiply-adds (m n k) than this go to Eigen on the fast path: below it
/// OpenBLAS's call overhead outweighs its kernels (measured in bench/nn_bench.cc, BM_Gemm*).
constexpr double kBlasMinWork = 32768;

/// c = alpha op(a) op(b) + beta c, op = transpose or not. `c` must already have the product's
/// shape (OFFROAD_CHECK); beta 0 ignores c's old contents. Used by the fast path only.
/// Safe to call from several threads at once on different outputs.
void gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
          float beta, MatrixRef c);
/// The same product always through OpenBLAS, whatever its size (bench/nn_bench.cc's crossover).
void blas_gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
               float beta, MatrixRef c);

}  // namespace offroad::nn
