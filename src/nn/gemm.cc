#include "nn/gemm.h"

#include <cblas.h>

#include <atomic>
#include <mutex>

#include "offroad/error.h"

namespace offroad::nn {

namespace {

std::atomic<ComputePath> g_path{ComputePath::fast};

// Debian's libopenblas-dev is the pthread build: it would split a product over its own threads
// (nproc of them), which oversubscribes the cores when two of our threads multiply at once. One
// thread makes every cblas_sgemm run entirely in the calling thread; OpenBLAS guards its buffer
// pool, so concurrent calls from our threads are safe (tests/nn/nn_fast_path_test.cc checks their
// results). Set once, before the first product.
void single_threaded_blas() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}

template <typename Product>
void assign(float alpha, const Product& product, float beta, MatrixRef& c) {
  if (beta == 0.0f) {
    c.noalias() = alpha * product;
    return;
  }
  if (beta != 1.0f) c *= beta;
  c.noalias() += alpha * product;
}

void eigen_gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
                float beta, MatrixRef& c) {
  if (!transpose_a && !transpose_b)
    assign(alpha, a * b, beta, c);
  else if (transpose_a && !transpose_b)
    assign(alpha, a.transpose() * b, beta, c);
  else if (!transpose_a && transpose_b)
    assign(alpha, a * b.transpose(), beta, c);
  else
    assign(alpha, a.transpose() * b.transpose(), beta, c);
}

}  // namespace

ComputePath compute_path() { return g_path.load(std::memory_order_relaxed); }

void set_compute_path(ComputePath path) { g_path.store(path, std::memory_order_relaxed); }

namespace {

void check_shapes(const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
                  const MatrixRef& c) {
  const Eigen::Index m = transpose_a ? a.cols() : a.rows(), k = transpose_a ? a.rows() : a.cols();
  const Eigen::Index kb = transpose_b ? b.cols() : b.rows(), n = transpose_b ? b.rows() : b.cols();
  OFFROAD_CHECK(k == kb && c.rows() == m && c.cols() == n,
                "gemm: " + std::to_string(m) + "x" + std::to_string(k) + " times " + std::to_string(kb) + "x" +
                    std::to_string(n) + " into " + std::to_string(c.rows()) + "x" + std::to_string(c.cols()));
}

void checked_blas_gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b,
                       bool transpose_b, float beta, MatrixRef& c) {
  const Eigen::Index k = transpose_a ? a.rows() : a.cols();
  if (c.size() == 0) return;
  single_threaded_blas();
  // A view with one column may report any outer stride; BLAS wants ld >= the rows.
  const auto ld = [](Eigen::Index stride, Eigen::Index rows) {
    return static_cast<int>(std::max<Eigen::Index>({stride, rows, 1}));
  };
  cblas_sgemm(CblasColMajor, transpose_a ? CblasTrans : CblasNoTrans, transpose_b ? CblasTrans : CblasNoTrans,
              static_cast<int>(c.rows()), static_cast<int>(c.cols()), static_cast<int>(k), alpha, a.data(),
              ld(a.outerStride(), a.rows()), b.data(), ld(b.outerStride(), b.rows()), beta, c.data(),
              ld(c.outerStride(), c.rows()));
}

}  // namespace

void gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
          float beta, MatrixRef c) {
  check_shapes(a, transpose_a, b, transpose_b, c);
  const double work = double(c.rows()) * double(c.cols()) * double(transpose_a ? a.rows() : a.cols());
  if (work < kBlasMinWork)
    eigen_gemm(alpha, a, transpose_a, b, transpose_b, beta, c);
  else
    checked_blas_gemm(alpha, a, transpose_a, b, transpose_b, beta, c);
}

void blas_gemm(float alpha, const ConstMatrixRef& a, bool transpose_a, const ConstMatrixRef& b, bool transpose_b,
               float beta, MatrixRef c) {
  check_shapes(a, transpose_a, b, transpose_b, c);
  checked_blas_gemm(alpha, a, transpose_a, b, transpose_b, beta, c);
}

}  // namespace offroad::nn
