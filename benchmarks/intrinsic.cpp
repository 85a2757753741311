// Intrinsic-reward kernels side by side with references in the same program:
//  - Novelty's blocked k-nearest search against a plain per-query scan that sorts every
//    distance (what a first implementation would do); the ratio is the speed-up.
//  - Mine::train (forward + backward on 2n columns, log-mean-exp, Adam) against the bare
//    network work it contains (nn::Mlp forward_batch + backward on the same 2n columns +
//    nn::Adam); the ratio is Mine's bookkeeping overhead.
// Run: build/<dir>/benchmarks/bench_intrinsic
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/rng.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

namespace {

constexpr Eigen::Index kQueries = 256;
constexpr std::size_t kK = 5;

Eigen::MatrixXf uniform_matrix(Eigen::Index rows, Eigen::Index cols, miqd::Rng& rng) {
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  return m;
}

void BM_NoveltyBlocked(benchmark::State& state) {
  const auto dim = static_cast<std::size_t>(state.range(0));
  const auto size = static_cast<Eigen::Index>(state.range(1));
  miqd::Rng rng(1);
  miqd::intrinsic::Novelty<float> nov(dim, {.k = kK, .capacity = static_cast<std::size_t>(size),
                                            .threshold = -1.0});
  nov.add(uniform_matrix(static_cast<Eigen::Index>(dim), size, rng));
  const Eigen::MatrixXf q = uniform_matrix(static_cast<Eigen::Index>(dim), kQueries, rng);
  Eigen::MatrixXf out(1, kQueries);
  for (auto _ : state) {
    nov.novelty(q, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kQueries);
}

// Reference: each query computes every distance into a vector and partially sorts it.
void BM_NoveltyNaiveSort(benchmark::State& state) {
  const auto dim = static_cast<Eigen::Index>(state.range(0));
  const auto size = static_cast<Eigen::Index>(state.range(1));
  miqd::Rng rng(1);
  const Eigen::MatrixXf a = uniform_matrix(dim, size, rng);
  const Eigen::MatrixXf q = uniform_matrix(dim, kQueries, rng);
  Eigen::MatrixXf out(1, kQueries);
  std::vector<float> d(static_cast<std::size_t>(size));
  for (auto _ : state) {
    for (Eigen::Index i = 0; i < kQueries; ++i) {
      for (Eigen::Index j = 0; j < size; ++j) d[static_cast<std::size_t>(j)] = (a.col(j) - q.col(i)).squaredNorm();
      std::partial_sort(d.begin(), d.begin() + kK, d.end());
      float s = 0;
      for (std::size_t j = 0; j < kK; ++j) s += d[j];
      out(0, i) = s / static_cast<float>(kK);
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kQueries);
}

// HalfCheetah 2x3: state 17 + joint action 6 = x of 23, fragment descriptor of 2.
constexpr std::size_t kX = 23, kZ = 2;

void BM_MineTrain(benchmark::State& state) {
  const auto n = static_cast<Eigen::Index>(state.range(0));
  miqd::Rng rng(2);
  miqd::intrinsic::Mine<float> mine(kX, kZ, rng);  // 256-256
  const Eigen::MatrixXf x = uniform_matrix(kX, n, rng);
  const Eigen::MatrixXf z = uniform_matrix(kZ, n, rng);
  for (auto _ : state) benchmark::DoNotOptimize(mine.train(x, z, rng));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * n);
}

// Reference: the network work of one Mine step and nothing else.
void BM_MlpStepReference(benchmark::State& state) {
  const auto n = static_cast<Eigen::Index>(state.range(0));
  miqd::Rng rng(2);
  using miqd::nn::Activation;
  miqd::nn::Mlp<float> net({kX + kZ, 256, 256, 1},
                           {Activation::relu, Activation::relu, Activation::identity});
  miqd::nn::init_uniform_fan_in(net, rng);
  miqd::nn::Adam<float> adam(net.num_parameters(), {.lr = 1e-4});
  const Eigen::MatrixXf in = uniform_matrix(kX + kZ, 2 * n, rng);
  Eigen::MatrixXf dy = Eigen::MatrixXf::Constant(1, 2 * n, 1e-3f);
  Eigen::VectorXf grad(static_cast<Eigen::Index>(net.num_parameters()));
  for (auto _ : state) {
    benchmark::DoNotOptimize(net.forward_batch(in).data());
    net.backward(dy, grad);
    adam.step(net.parameter_span(), grad);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * n);
}

}  // namespace

BENCHMARK(BM_NoveltyBlocked)->Args({2, 10000})->Args({4, 10000})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NoveltyNaiveSort)->Args({2, 10000})->Args({4, 10000})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MineTrain)->Arg(256)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MlpStepReference)->Arg(256)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
