// Microbenchmarks of the miqd::nn kernels, next to this machine's own limits.
//
// Cases (float32, each with 1 worker and with 2 workers on 2 cores, one network each):
//   peak/fma           register-resident FMA loop: the fp32 compute ceiling of a core
//   peak/eigen_sgemm   1024^2 Eigen matrix product: what a large, well-shaped GEMM reaches
//   actor/forward      one observation through a 17-64-64-6 actor (relu, relu, tanh)
//   actor/forward_ref  the same network written as plain Eigen members (no miqd wrapper)
//   actor/batch256     the actor on a batch of 256 observations
//   critic/step256     25-256-256-1 relu critic at batch 256: forward, backward (parameter
//                      and input gradients) and one Adam step
//   torch/...          the three network cases through libtorch's C++ API (torch::nn::Linear
//                      layers, torch::optim::Adam), built when CMake finds Debian's
//                      libtorch-dev (MIQD_BENCH_LIBTORCH); one intra-op thread, its BLAS
//                      (OpenBLAS, libopenblas0-pthread) at one thread
// Every case reports heap allocations per iteration ("allocs/iter", counted by replacing
// malloc in this program) and a rate; at the end a table gives the ratios, and with libtorch
// miqd's speedup over it for each shape, against the targets.
//
// Build and run (Release, -march=native comes from the benchmarks' CMake target):
//   cmake -S . -B build/release -DMIQD_BUILD_BENCHMARKS=ON
//   cmake --build build/release --target bench_nn_kernels
//   export GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=268435456
//   build/release/benchmarks/bench_nn_kernels --benchmark_min_time=0.5
// The tunables keep glibc from returning freed blocks to the OS and faulting them back in;
// the miqd kernels allocate nothing per call, but Eigen's GEMM allocates its packing buffers
// per product, so the critic and sgemm rows move with them.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

#include <Eigen/Core>

#if MIQD_BENCH_WITH_TORCH
#include <dlfcn.h>
#include <torch/torch.h>
#endif

#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

// ---- allocation counting -------------------------------------------------------------
// glibc lets a program interpose malloc and friends; forwarding to the __libc_ entry
// points keeps its allocator while counting every call, including Eigen's (which uses
// malloc, not operator new) and libstdc++'s operator new.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

namespace {
std::atomic<std::uint64_t> g_allocations{0};
}

extern "C" {
void* malloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
// libtorch's CPU allocator asks for aligned blocks: count those too.
int posix_memalign(void** p, std::size_t alignment, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  *p = __libc_memalign(alignment, n);
  return *p == nullptr ? ENOMEM : 0;
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, n);
}
void free(void* p) { __libc_free(p); }
}

namespace {

using miqd::nn::Activation;

// Heap allocations (all threads) per iteration of the timed loop.
class AllocationMeter {
 public:
  AllocationMeter() : start_(g_allocations.load()) {}
  void report(benchmark::State& state) const {
    const double n = static_cast<double>(g_allocations.load() - start_);
    // Per thread and per iteration: each thread adds its own share, the harness averages.
    state.counters["allocs/iter"] = benchmark::Counter(
        n / static_cast<double>(state.threads()), benchmark::Counter::kAvgIterations);
  }

 private:
  std::uint64_t start_;
};

void set_flops(benchmark::State& state, double flops_per_iteration) {
  state.counters["GFLOP/s"] = benchmark::Counter(
      flops_per_iteration * static_cast<double>(state.iterations()) * 1e-9,
      benchmark::Counter::kIsRate);
}

// ---- machine limits ------------------------------------------------------------------

// FMA throughput: 16 independent accumulators hide the FMA latency (4 cycles, 2 ports:
// at least 8 chains are needed), and nothing leaves the registers.
void peak_fma(benchmark::State& state) {
  constexpr int inner = 1 << 14;
#if defined(__AVX512F__)
  constexpr int lanes = 16;
  __m512 acc[16];
  for (int k = 0; k < 16; ++k) acc[k] = _mm512_set1_ps(static_cast<float>(k));
  __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-6f);
  benchmark::DoNotOptimize(a);
  benchmark::DoNotOptimize(b);
  for (auto _ : state) {
    for (int i = 0; i < inner; ++i) {
      for (int k = 0; k < 16; ++k) acc[k] = _mm512_fmadd_ps(acc[k], a, b);
    }
  }
  float out = 0;
  alignas(64) float tmp[16];
  for (int k = 0; k < 16; ++k) {
    _mm512_store_ps(tmp, acc[k]);
    for (float t : tmp) out += t;
  }
#elif defined(__AVX2__)
  constexpr int lanes = 8;
  __m256 acc[16];
  for (int k = 0; k < 16; ++k) acc[k] = _mm256_set1_ps(static_cast<float>(k));
  __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-6f);
  benchmark::DoNotOptimize(a);
  benchmark::DoNotOptimize(b);
  for (auto _ : state) {
    for (int i = 0; i < inner; ++i) {
      for (int k = 0; k < 16; ++k) acc[k] = _mm256_fmadd_ps(acc[k], a, b);
    }
  }
  float out = 0;
  alignas(32) float tmp[8];
  for (int k = 0; k < 16; ++k) {
    _mm256_store_ps(tmp, acc[k]);
    for (float t : tmp) out += t;
  }
#else
  constexpr int lanes = 1;
  float acc[16];
  for (int k = 0; k < 16; ++k) acc[k] = static_cast<float>(k);
  float a = 0.999999f, b = 1e-6f;
  benchmark::DoNotOptimize(a);
  for (auto _ : state) {
    for (int i = 0; i < inner; ++i) {
      for (int k = 0; k < 16; ++k) acc[k] = std::fma(acc[k], a, b);
    }
  }
  float out = 0;
  for (float v : acc) out += v;
#endif
  benchmark::DoNotOptimize(out);
  set_flops(state, 2.0 * 16 * lanes * inner);
}
BENCHMARK(peak_fma)->Name("peak/fma")->UseRealTime()->Threads(1)->Threads(2);

void peak_eigen_sgemm(benchmark::State& state) {
  const Eigen::Index n = 1024;
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  c.noalias() = a * b;  // warm-up
  AllocationMeter meter;
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  meter.report(state);
  set_flops(state, 2.0 * static_cast<double>(n) * static_cast<double>(n) * static_cast<double>(n));
}
BENCHMARK(peak_eigen_sgemm)->Name("peak/eigen_sgemm1024")->UseRealTime()->Threads(1)->Threads(2)
    ->Unit(benchmark::kMillisecond);

// ---- actor ---------------------------------------------------------------------------

miqd::nn::Mlp<float> make_actor(std::uint64_t seed) {
  miqd::nn::Mlp<float> actor({17, 64, 64, 6}, {Activation::relu, Activation::relu, Activation::tanh});
  miqd::Rng rng(seed);
  miqd::nn::init_uniform_fan_in(actor, rng);
  return actor;
}

constexpr double actor_flops = 2.0 * (17 * 64 + 64 * 64 + 64 * 6);

void actor_forward(benchmark::State& state) {
  auto actor = make_actor(static_cast<std::uint64_t>(state.thread_index()) + 1);
  Eigen::VectorXf obs = Eigen::VectorXf::Random(17), action(6);
  actor.forward(obs, action);
  AllocationMeter meter;
  for (auto _ : state) {
    actor.forward(obs, action);
    benchmark::DoNotOptimize(action.data());
    benchmark::ClobberMemory();
    obs(0) = action(0);  // a data dependence between calls, as in a rollout
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations());
  set_flops(state, actor_flops);
}
BENCHMARK(actor_forward)->Name("actor/forward")->UseRealTime()->Threads(1)->Threads(2);

// The reference: the same computation on plain Eigen members, no layout or views.
void actor_forward_ref(benchmark::State& state) {
  auto actor = make_actor(static_cast<std::uint64_t>(state.thread_index()) + 1);
  const Eigen::MatrixXf w0 = actor.weight(0), w1 = actor.weight(1), w2 = actor.weight(2);
  const Eigen::VectorXf b0 = actor.bias(0), b1 = actor.bias(1), b2 = actor.bias(2);
  Eigen::VectorXf obs = Eigen::VectorXf::Random(17), h0(64), h1(64), action(6);
  AllocationMeter meter;
  for (auto _ : state) {
    h0.noalias() = w0 * obs;
    h0 += b0;
    h0 = h0.cwiseMax(0.0f);
    h1.noalias() = w1 * h0;
    h1 += b1;
    h1 = h1.cwiseMax(0.0f);
    action.noalias() = w2 * h1;
    action += b2;
    action = action.array().tanh();
    benchmark::DoNotOptimize(action.data());
    benchmark::ClobberMemory();
    obs(0) = action(0);
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations());
  set_flops(state, actor_flops);
}
BENCHMARK(actor_forward_ref)->Name("actor/forward_ref")->UseRealTime()->Threads(1)->Threads(2);

void actor_batch(benchmark::State& state) {
  constexpr Eigen::Index batch = 256;
  auto actor = make_actor(static_cast<std::uint64_t>(state.thread_index()) + 1);
  Eigen::MatrixXf obs = Eigen::MatrixXf::Random(17, batch), actions(6, batch);
  actor.forward_batch(obs, actions);
  AllocationMeter meter;
  for (auto _ : state) {
    actor.forward_batch(obs, actions);
    benchmark::DoNotOptimize(actions.data());
    benchmark::ClobberMemory();
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations() * batch);  // observations
  set_flops(state, actor_flops * batch);
}
BENCHMARK(actor_batch)->Name("actor/batch256")->UseRealTime()->Threads(1)->Threads(2)
    ->Unit(benchmark::kMicrosecond);

// ---- critic --------------------------------------------------------------------------

void critic_step(benchmark::State& state) {
  constexpr Eigen::Index batch = 256;
  miqd::nn::Mlp<float> critic({25, 256, 256, 1},
                              {Activation::relu, Activation::relu, Activation::identity});
  miqd::Rng rng(static_cast<std::uint64_t>(state.thread_index()) + 7);
  miqd::nn::init_uniform_fan_in(critic, rng);
  miqd::nn::Adam<float> adam(critic.num_parameters(), {.lr = 1e-5});
  Eigen::MatrixXf x = Eigen::MatrixXf::Random(25, batch), y = Eigen::MatrixXf::Random(1, batch);
  Eigen::MatrixXf dy(1, batch), dx(25, batch);
  Eigen::VectorXf grad(critic.num_parameters());
  auto step = [&] {
    dy = critic.forward_batch(x) - y;
    dy *= 2.0f / batch;
    critic.backward(dy, grad, dx);
    adam.step(critic.parameter_span(), grad);
  };
  step();
  AllocationMeter meter;
  for (auto _ : state) {
    step();
    benchmark::DoNotOptimize(critic.parameter_span().data());
    benchmark::ClobberMemory();
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations());
  // Forward 2*in*out*batch per layer; backward twice that (weight and input gradients).
  const double forward = 2.0 * batch * (25 * 256 + 256 * 256 + 256 * 1);
  set_flops(state, 3.0 * forward);
}
BENCHMARK(critic_step)->Name("critic/step256")->UseRealTime()->Threads(1)->Threads(2)
    ->Unit(benchmark::kMicrosecond);

// ---- libtorch ------------------------------------------------------------------------
#if MIQD_BENCH_WITH_TORCH

// One intra-op thread for libtorch and one thread for the BLAS it calls. OpenBLAS's
// threads are set through its own entry point, looked up at run time: the program links
// libblas.so.3, whichever library Debian's alternatives point it to.
std::string set_torch_single_threaded() {
  torch::set_num_threads(1);
  using SetThreads = void (*)(int);
  using CoreName = char* (*)();
  auto set_threads = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  auto core_name = reinterpret_cast<CoreName>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (set_threads == nullptr) return "not OpenBLAS (libblas.so.3 is another BLAS)";
  set_threads(1);
  return std::string("OpenBLAS, ") + (core_name != nullptr ? core_name() : "?") + " kernels";
}

// Called by every libtorch case before its first tensor, so that nothing of libtorch runs
// before the miqd cases (which come first) are done.
const std::string& torch_blas() {
  static const std::string blas = set_torch_single_threaded();
  return blas;
}
// The same three networks through libtorch's C++ API, written as a libtorch user would:
// torch::nn::Linear layers in a Sequential, default initialisation, torch::optim::Adam. Each
// benchmark thread builds its own network, as the miqd cases do.
torch::nn::Sequential torch_actor() {
  return torch::nn::Sequential(torch::nn::Linear(17, 64), torch::nn::ReLU(),
                               torch::nn::Linear(64, 64), torch::nn::ReLU(),
                               torch::nn::Linear(64, 6), torch::nn::Tanh());
}

void torch_actor_forward(benchmark::State& state) {
  torch_blas();
  torch::manual_seed(static_cast<std::uint64_t>(state.thread_index()) + 1);
  auto actor = torch_actor();
  torch::NoGradGuard no_grad;
  torch::Tensor obs = torch::rand({1, 17});
  torch::Tensor action = actor->forward(obs);
  AllocationMeter meter;
  for (auto _ : state) {
    action = actor->forward(obs);
    // The data dependence between calls of the miqd case: the next observation reads
    // this action.
    obs.data_ptr<float>()[0] = action.data_ptr<float>()[0];
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations());
  set_flops(state, actor_flops);
}
BENCHMARK(torch_actor_forward)->Name("torch/actor/forward")->UseRealTime()->Threads(1)
    ->Threads(2)->Unit(benchmark::kMicrosecond);

void torch_actor_batch(benchmark::State& state) {
  torch_blas();
  constexpr std::int64_t batch = 256;
  torch::manual_seed(static_cast<std::uint64_t>(state.thread_index()) + 1);
  auto actor = torch_actor();
  torch::NoGradGuard no_grad;
  const torch::Tensor obs = torch::rand({batch, 17});
  torch::Tensor actions = actor->forward(obs);
  AllocationMeter meter;
  for (auto _ : state) {
    actions = actor->forward(obs);
    benchmark::DoNotOptimize(actions.data_ptr<float>());
    benchmark::ClobberMemory();
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations() * batch);
  set_flops(state, actor_flops * batch);
}
BENCHMARK(torch_actor_batch)->Name("torch/actor/batch256")->UseRealTime()->Threads(1)
    ->Threads(2)->Unit(benchmark::kMicrosecond);

// Forward, backward with the parameters' and the input's gradients (the miqd case computes
// dx too: the actor step needs it), and one Adam step.
void torch_critic_step(benchmark::State& state) {
  torch_blas();
  constexpr std::int64_t batch = 256;
  torch::manual_seed(static_cast<std::uint64_t>(state.thread_index()) + 7);
  torch::nn::Sequential critic(torch::nn::Linear(25, 256), torch::nn::ReLU(),
                               torch::nn::Linear(256, 256), torch::nn::ReLU(),
                               torch::nn::Linear(256, 1));
  torch::optim::Adam adam(critic->parameters(), torch::optim::AdamOptions(1e-5));
  const torch::Tensor x = torch::rand({batch, 25}).requires_grad_(true);
  const torch::Tensor y = torch::rand({batch, 1});
  auto step = [&] {
    adam.zero_grad();
    x.mutable_grad() = torch::Tensor();
    torch::Tensor loss = torch::mse_loss(critic->forward(x), y);
    loss.backward();
    adam.step();
  };
  step();
  AllocationMeter meter;
  for (auto _ : state) {
    step();
    benchmark::DoNotOptimize(x.grad().data_ptr<float>());
    benchmark::ClobberMemory();
  }
  meter.report(state);
  state.SetItemsProcessed(state.iterations());
  set_flops(state, 3.0 * 2.0 * batch * (25 * 256 + 256 * 256 + 256 * 1));
}
BENCHMARK(torch_critic_step)->Name("torch/critic/step256")->UseRealTime()->Threads(1)
    ->Threads(2)->Unit(benchmark::kMicrosecond);

#endif  // MIQD_BENCH_WITH_TORCH

// ---- summary -------------------------------------------------------------------------

// Shows the console table as usual and keeps each run's counters for the ratios.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& run : runs) {
      if (run.error_occurred || run.run_type != Run::RT_Iteration) continue;
      Entry e;
      e.ns_per_iter = run.GetAdjustedRealTime() * multiplier(run.time_unit);
      e.cpu_ns_per_iter = run.GetAdjustedCPUTime() * multiplier(run.time_unit);
      for (const auto& [name, counter] : run.counters) e.counters[name] = counter.value;
      results_[run.run_name.function_name + "/t" + std::to_string(run.threads)] = e;
    }
  }

  void print_summary() const {
    auto get = [&](const std::string& key, const std::string& counter) -> double {
      auto it = results_.find(key);
      if (it == results_.end()) return std::nan("");
      if (counter.empty()) return it->second.ns_per_iter;
      if (counter == "cpu") return it->second.cpu_ns_per_iter;
      auto c = it->second.counters.find(counter);
      return c == it->second.counters.end() ? std::nan("") : c->second;
    };
    const double peak1 = get("peak/fma/t1", "GFLOP/s"), peak2 = get("peak/fma/t2", "GFLOP/s");
    // On a shared machine the wall clock also counts other processes' time slices; the
    // "1w cpu" columns rescale the single-worker rate by this thread's own CPU time.
    const double peak1_cpu = peak1 * get("peak/fma/t1", "") / get("peak/fma/t1", "cpu");
    std::printf("\nSummary (GFLOP/s, aggregate over workers; 2w/1w = throughput ratio)\n");
    std::printf("  %-22s %9s %9s %9s %9s %9s %9s %7s\n", "case", "1w", "2w", "1w/peak", "2w/peak",
                "1w cpu", "cpu/peak", "2w/1w");
    for (const char* name : {"peak/fma", "peak/eigen_sgemm1024", "actor/forward",
                             "actor/forward_ref", "actor/batch256", "critic/step256",
                             "torch/actor/forward", "torch/actor/batch256",
                             "torch/critic/step256"}) {
      if (results_.count(std::string(name) + "/t1") == 0) continue;  // filtered out, or no libtorch
      const double g1 = get(std::string(name) + "/t1", "GFLOP/s");
      const double g2 = get(std::string(name) + "/t2", "GFLOP/s");
      const std::string t1 = std::string(name) + "/t1";
      const double g1_cpu = g1 * get(t1, "") / get(t1, "cpu");
      std::printf("  %-22s %9.1f %9.1f %8.0f%% %8.0f%% %9.1f %8.0f%% %7.2f\n", name, g1, g2,
                  100.0 * g1 / peak1, 100.0 * g2 / peak2, g1_cpu, 100.0 * g1_cpu / peak1_cpu,
                  g2 / g1);
    }
    std::printf("  actor/forward: %.0f ns per call (cpu %.0f ns), plain-Eigen reference %.0f ns "
                "(cpu %.0f ns); %.2f allocations per call\n",
                get("actor/forward/t1", ""), get("actor/forward/t1", "cpu"),
                get("actor/forward_ref/t1", ""), get("actor/forward_ref/t1", "cpu"),
                get("actor/forward/t1", "allocs/iter"));
    std::printf("  critic/step256: %.0f us per step (cpu %.0f us); %.2f allocations per step\n",
                get("critic/step256/t1", "") * 1e-3, get("critic/step256/t1", "cpu") * 1e-3,
                get("critic/step256/t1", "allocs/iter"));
    print_against_torch(get, peak1);
  }

  /// Where this run has the libtorch cases: miqd's speedup on each shape (the same FLOPs,
  /// so the ratio of the rates), on 1 worker and on 2, next to the targets.
  template <class Get>
  void print_against_torch(const Get& get, double peak1) const {
    if (!has_torch_results()) return;
    std::printf("\nmiqd against libtorch %s (same run, same shapes; speedup = libtorch time / "
                "miqd time)\n", torch_version_.c_str());
    std::printf("  libtorch: 1 intra-op thread, BLAS: %s\n", torch_blas_.c_str());
    std::printf("  %-16s %11s %11s %9s %9s %9s  %s\n", "shape", "miqd", "libtorch", "speedup",
                "2w speedup", "allocs", "target");
    struct Shape {
      const char* name;
      const char* unit;
      double scale;  // ns to the unit
      const char* target;
    };
    for (const Shape& shape :
         {Shape{"actor/forward", "ns", 1.0, ">= 40x, no allocation per call"},
          Shape{"critic/step256", "us", 1e-3, ">= 1.5x, >= 50% of the FMA peak"},
          Shape{"actor/batch256", "us", 1e-3, ">= 3x"}}) {
      const std::string ours = std::string(shape.name) + "/t1";
      const std::string theirs = std::string("torch/") + shape.name + "/t1";
      const std::string ours2 = std::string(shape.name) + "/t2";
      const std::string theirs2 = std::string("torch/") + shape.name + "/t2";
      const double speedup = get(ours, "GFLOP/s") / get(theirs, "GFLOP/s");
      const double speedup2 = get(ours2, "GFLOP/s") / get(theirs2, "GFLOP/s");
      std::printf("  %-16s %8.1f %-2s %8.1f %-2s %8.1fx %9.1fx %4.1f/%-4.0f  %s", shape.name,
                  get(ours, "") * shape.scale, shape.unit, get(theirs, "") * shape.scale,
                  shape.unit, speedup, speedup2, get(ours, "allocs/iter"),
                  get(theirs, "allocs/iter"), shape.target);
      if (std::string(shape.name) == "critic/step256") {
        std::printf(" (miqd at %.0f%% of the peak)", 100.0 * get(ours, "GFLOP/s") / peak1);
      }
      std::printf("\n");
    }
  }

  bool has_torch_results() const { return results_.count("torch/critic/step256/t1") != 0; }

  void set_torch_description(std::string version, std::string blas) {
    torch_version_ = std::move(version);
    torch_blas_ = std::move(blas);
  }

 private:
  struct Entry {
    double ns_per_iter = 0;
    double cpu_ns_per_iter = 0;
    std::map<std::string, double> counters;
  };
  static double multiplier(benchmark::TimeUnit unit) {
    switch (unit) {
      case benchmark::kNanosecond: return 1.0;
      case benchmark::kMicrosecond: return 1e3;
      case benchmark::kMillisecond: return 1e6;
      case benchmark::kSecond: return 1e9;
    }
    return 1.0;
  }
  std::map<std::string, Entry> results_;
  std::string torch_version_, torch_blas_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
#if MIQD_BENCH_WITH_TORCH
  // After the runs, and only where libtorch ran: a filter without its cases leaves it
  // untouched.
  if (reporter.has_torch_results()) reporter.set_torch_description(TORCH_VERSION, torch_blas());
#endif
  reporter.print_summary();
  benchmark::Shutdown();
  return 0;
}
