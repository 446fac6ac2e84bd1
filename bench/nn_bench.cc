// Speed of the learned student policy: one action from a 2 x 64 x 64 depth stack plus
// proprioception (the "ti" column of the TADPO row), and one training step on a minibatch of 256,
// each on the fast path (nn/gemm.h) and on the reference path (/reference), plus the GEMM
// crossover between Eigen and OpenBLAS that sets kBlasMinWork.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <Eigen/Core>

#include "core/random.h"
#include "nn/distributions.h"
#include "nn/gemm.h"
#include "nn/layers.h"
#include "nn/normalizer.h"
#include "nn/optim.h"

namespace offroad::nn {
namespace {

// speed, yaw rate, roll, pitch, previous steer and throttle, two body-frame waypoints
constexpr int kProprio = 10;

struct Student {
  Sequential encoder, policy, value;
  DiagonalGaussian dist{2, -0.5};
  RunningNormalizer normalizer{kProprio};
  explicit Student(uint64_t seed) {
    Rng rng(seed);
    encoder = make_cnn_encoder(CnnEncoderConfig{}, rng);
    policy = make_mlp(encoder.output_size() + kProprio, {64, 64}, 2, Activation::kTanh, rng, 0.01);
    value = make_value_head(encoder.output_size() + kProprio, {64, 64}, Activation::kTanh, rng);
  }
  Matrix features(const Matrix& image, const Matrix& proprio, Tape* tape) const {
    Matrix x(encoder.output_size() + kProprio, image.cols());
    x << encoder.forward(image, tape), normalizer.normalize(proprio);
    return x;
  }
};

Matrix random_matrix(int rows, int cols, Rng& rng) {
  Matrix m(rows, cols);
  for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = static_cast<float>(rng.uniform(0.0, 1.0));
  return m;
}

// The deterministic action at evaluation: encoder, normaliser, policy MLP, batch 1.
void BM_StudentInference(benchmark::State& state, ComputePath path) {
  const ScopedComputePath scoped(path);
  Eigen::setNbThreads(1);
  const Student student(1);
  Rng rng(2);
  const Matrix image = random_matrix(2 * 64 * 64, 1, rng), proprio = random_matrix(kProprio, 1, rng);
  for (auto _ : state) {
    const Matrix action = student.policy.forward(student.features(image, proprio, nullptr)).array().tanh().matrix();
    benchmark::DoNotOptimize(action.data());
  }
  state.counters["params"] = double(student.encoder.parameter_count() + student.policy.parameter_count());
}
BENCHMARK_CAPTURE(BM_StudentInference, fast, ComputePath::fast)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_StudentInference, reference, ComputePath::reference)->Unit(benchmark::kMicrosecond);

// One rollout step: as above plus a sampled action, its log-prob and the value.
void BM_StudentRolloutStep(benchmark::State& state) {
  Eigen::setNbThreads(1);
  const Student student(1);
  Rng rng(2);
  const Matrix image = random_matrix(2 * 64 * 64, 1, rng), proprio = random_matrix(kProprio, 1, rng);
  for (auto _ : state) {
    const Matrix x = student.features(image, proprio, nullptr);
    const Matrix mean = student.policy.forward(x);
    const Matrix action = student.dist.sample(mean, rng);
    const RowVector log_prob = student.dist.log_prob(mean, action);
    const Matrix v = student.value.forward(x);
    benchmark::DoNotOptimize(log_prob.data());
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_StudentRolloutStep)->Unit(benchmark::kMicrosecond);

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// One PPO-style update on a minibatch of 256: forward with tapes through encoder and both heads,
// backward of a surrogate-shaped loss, global-norm clip, Adam step. `faults` counts the pages the
// kernel had to hand out per step (0 once the heap keeps the temporaries: core/allocator.h; run
// with OFFROAD_MALLOC_DEFAULTS=1 for glibc's defaults).
void BM_StudentTrainingStep(benchmark::State& state, ComputePath path) {
  const ScopedComputePath scoped(path);
  Eigen::setNbThreads(1);
  Student student(1);
  Rng rng(3);
  const int batch = static_cast<int>(state.range(0));
  const Matrix image = random_matrix(2 * 64 * 64, batch, rng), proprio = random_matrix(kProprio, batch, rng);
  const Matrix actions = random_matrix(2, batch, rng);
  const RowVector advantages = random_matrix(1, batch, rng), returns = random_matrix(1, batch, rng);
  Adam adam(collect_parameters({{"encoder", &student.encoder},
                                {"policy", &student.policy},
                                {"value", &student.value},
                                {"dist", &student.dist}}));
  long faults = 0;
  for (auto _ : state) {
    const long faults_before = minor_faults();
    Tape encoder_tape, policy_tape, value_tape;
    const Matrix x = student.features(image, proprio, &encoder_tape);
    const Matrix mean = student.policy.forward(x, &policy_tape);
    const Matrix v = student.value.forward(x, &value_tape);
    const RowVector log_prob = student.dist.log_prob(mean, actions);
    const RowVector grad_log_prob = (-advantages.array() * log_prob.array().exp() / batch).matrix();
    const Matrix grad_value = ((v.row(0) - returns) / batch).eval();
    adam.zero_grad();
    const Matrix grad_x = student.policy.backward(student.dist.log_prob_backward(mean, actions, grad_log_prob), policy_tape) +
                          student.value.backward(grad_value, value_tape);
    student.encoder.backward_to_parameters(grad_x.topRows(student.encoder.output_size()), encoder_tape);
    clip_grad_norm(adam.parameters(), 0.5);
    adam.step();
    benchmark::ClobberMemory();
    faults += minor_faults() - faults_before;
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
}
BENCHMARK_CAPTURE(BM_StudentTrainingStep, fast, ComputePath::fast)->Arg(256)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StudentTrainingStep, reference, ComputePath::reference)->Arg(256)->Unit(benchmark::kMillisecond);

// One m x k times k x n product, n = m = k = range(0), through OpenBLAS (blas_gemm) and through
// Eigen: where the two lines cross is kBlasMinWork (m n k).
void BM_GemmBlas(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  Rng rng(4);
  const Matrix a = random_matrix(size, size, rng), b = random_matrix(size, size, rng);
  Matrix c(size, size);
  for (auto _ : state) {
    blas_gemm(1.0f, a, false, b, false, 0.0f, c);
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["work"] = double(size) * size * size;
}
void BM_GemmEigen(benchmark::State& state) {
  Eigen::setNbThreads(1);
  const int size = static_cast<int>(state.range(0));
  Rng rng(4);
  const Matrix a = random_matrix(size, size, rng), b = random_matrix(size, size, rng);
  Matrix c(size, size);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
}
BENCHMARK(BM_GemmBlas)->Arg(16)->Arg(24)->Arg(32)->Arg(48)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GemmEigen)->Arg(16)->Arg(24)->Arg(32)->Arg(48)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace offroad::nn
