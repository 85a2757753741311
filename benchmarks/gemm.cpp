// The matrix products of the networks' batch passes: the packed AVX-512 kernel
// (include/miqd/nn/detail/gemm_kernel.hpp, what GemmPlan<float> uses where it applies)
// against Eigen 3.4's own blocked kernel with the same persistent buffers (GemmPlan<float,
// false>, the reference), side by side in one run, one thread.
//
// Shapes: every product of a critic step on a batch of 256 (halfcheetah-2x3's 25-256-256-1
// critic: the two hidden layers' forwards, their weight gradients and the input gradient
// of the second hidden layer) and of the actor on 256 observations (17-64-64-6). Products
// with fewer than 32 output rows (the critic's Q row, the input gradient of its first
// layer, the actor's output layer) stay with Eigen in both columns and are not listed.
//
// Build and run (Release, -march=native from the benchmarks' CMake target):
//   cmake --build build/release --target bench_gemm
//   build/release/benchmarks/bench_gemm --benchmark_min_time=0.3
// On a build without AVX-512 both columns are Eigen's kernel (the program says so).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <miqd/nn/detail/gemm.hpp>

namespace {

using miqd::nn::detail::GemmPlan;
using miqd::nn::detail::Op;

struct Shape {
  const char* name;  // where the product occurs
  int m, n, k;
  Op a, b;
};

// C (m x n) = op(A) op(B) over k, as miqd::nn::Mlp calls it.
const std::vector<Shape>& shapes() {
  static const std::vector<Shape> all = {
      {"critic/forward1 W1 X", 256, 256, 25, Op::plain, Op::plain},
      {"critic/forward2 W2 H1", 256, 256, 256, Op::plain, Op::plain},
      {"critic/weight2 dZ2 H1^T", 256, 256, 256, Op::plain, Op::transposed},
      {"critic/weight1 dZ1 X^T", 256, 25, 256, Op::plain, Op::transposed},
      {"critic/input2 W2^T dZ2", 256, 256, 256, Op::transposed, Op::plain},
      {"actor/forward1 W1 O", 64, 256, 17, Op::plain, Op::plain},
      {"actor/forward2 W2 H1", 64, 256, 64, Op::plain, Op::plain},
      {"actor/weight2 dZ2 H1^T", 64, 64, 256, Op::plain, Op::transposed},
      {"actor/weight1 dZ1 O^T", 64, 17, 256, Op::plain, Op::transposed},
      {"actor/input2 W2^T dZ2", 64, 256, 64, Op::transposed, Op::plain},
  };
  return all;
}

template <bool Packed>
void product(benchmark::State& state, const Shape& s) {
  const Eigen::Index a_rows = s.a == Op::plain ? s.m : s.k, a_cols = s.a == Op::plain ? s.k : s.m;
  const Eigen::Index b_rows = s.b == Op::plain ? s.k : s.n, b_cols = s.b == Op::plain ? s.n : s.k;
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(a_rows, a_cols);
  const Eigen::MatrixXf b = Eigen::MatrixXf::Random(b_rows, b_cols);
  Eigen::MatrixXf c(s.m, s.n);
  GemmPlan<float, Packed> plan;
  auto call = [&] {
    if (s.a == Op::plain && s.b == Op::plain) {
      plan.template run<Op::plain, Op::plain>(a.data(), a_rows, a_cols, b.data(), b_rows, b_cols, c, false);
    } else if (s.a == Op::plain) {
      plan.template run<Op::plain, Op::transposed>(a.data(), a_rows, a_cols, b.data(), b_rows, b_cols, c, false);
    } else if (s.b == Op::plain) {
      plan.template run<Op::transposed, Op::plain>(a.data(), a_rows, a_cols, b.data(), b_rows, b_cols, c, false);
    } else {
      plan.template run<Op::transposed, Op::transposed>(a.data(), a_rows, a_cols, b.data(), b_rows, b_cols, c,
                                                        false);
    }
  };
  call();  // sizes the buffers outside the timed loop
  for (auto _ : state) {
    call();
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * s.m * s.n * s.k * static_cast<double>(state.iterations()) * 1e-9,
                                                 benchmark::Counter::kIsRate);
}

// The console table as usual, then the two columns side by side with their ratio.
class SideBySide : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& run : runs) {
      if (run.error_occurred || run.run_type != Run::RT_Iteration) continue;
      const auto it = run.counters.find("GFLOP/s");
      if (it != run.counters.end()) rates_[run.run_name.function_name] = it->second.value;
    }
  }

  void print() const {
    auto rate = [&](const std::string& name) {
      const auto it = rates_.find(name);
      return it == rates_.end() ? std::nan("") : it->second;
    };
    std::printf("\nGFLOP/s, one thread (%s)\n",
                MIQD_NN_GEMM_KERNEL ? "packed: the AVX-512 kernel" : "no AVX-512 in this build: both are Eigen's");
    std::printf("  %-26s %5s %5s %5s %9s %9s %7s\n", "product", "m", "n", "k", "packed", "eigen", "ratio");
    for (const Shape& s : shapes()) {
      const double packed = rate(std::string("packed/") + s.name), eigen = rate(std::string("eigen/") + s.name);
      if (std::isnan(packed) || std::isnan(eigen)) continue;  // filtered out
      std::printf("  %-26s %5d %5d %5d %9.1f %9.1f %6.2fx\n", s.name, s.m, s.n, s.k, packed, eigen, packed / eigen);
    }
  }

 private:
  std::map<std::string, double> rates_;
};

}  // namespace

int main(int argc, char** argv) {
  // Each shape's two columns one after the other, so that both see the same machine state.
  for (const Shape& s : shapes()) {
    benchmark::RegisterBenchmark((std::string("packed/") + s.name).c_str(),
                                 [s](benchmark::State& state) { product<true>(state, s); });
    benchmark::RegisterBenchmark((std::string("eigen/") + s.name).c_str(),
                                 [s](benchmark::State& state) { product<false>(state, s); });
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SideBySide reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print();
  benchmark::Shutdown();
  return 0;
}
