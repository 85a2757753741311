// One real iteration of every gradient algorithm on halfcheetah-2x3, on 1 and 2 threads
// side by side: PGA-ME, QD-PG, DCG-ME and MIQD (MA), each the library's alias built as
// miqd-run builds it (the emitters' published shares and defaults, a 32x32 grid on the two
// feet contacts, batch B = 8, actors 64-64, the QD-score offset of HalfCheetah), after
// `init_teams` random teams have filled the archive and the replay buffers.
//
// For every (algorithm, threads) pair a fresh run is built and initialised (not timed), then
// each benchmark iteration is one QdLoop::step(). Since a run's results do not depend on
// its thread count, the 1- and 2-thread runs do exactly the same work, iteration by
// iteration. The 2-thread row reports `speedup` = (1-thread time) / (2-thread time).
//
// Counters, seconds per iteration, measured after the timed steps on the same run (so on
// a later iteration's state, with the emitters' own code on a pool of the same size):
//   train_s  every emitter's prepare() (critic / MATD3 / MINE training),
//   emit_s   every emitter's emit() (PG offspring, GA, CEM, injected actors),
//   eval_s   evaluating the batch (episodes with transitions recorded);
// and train_x, emit_x, eval_x their 1-thread / 2-thread ratios on the 2-thread rows.
//
// Flags (before Google Benchmark's own): --episode_length=N (default 1000, the published
// setting; a smaller N shortens evaluation and buffer filling, not training), --init_teams=N
// (default 16), --steps=N (timed iterations per row, default 2).
//
// Run: build/release/benchmarks/bench_iteration_phases, with
// GLIBC_TUNABLES=glibc.malloc.trim_threshold=268435456 to steady the timings.
// On 2 cores with the defaults the whole program takes a few minutes.
#include <benchmark/benchmark.h>

#include <miqd/algorithm/context.hpp>
#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace {

namespace alg = miqd::algorithm;
using Env = miqd::env::mujoco::MaMuJoCo;
using Archive = miqd::archive::Grid;

std::size_t g_episode = 1000;
std::size_t g_init_teams = 16;
std::size_t g_steps = 2;
constexpr std::size_t kBatch = 8;
constexpr std::uint64_t kSeed = 2024;
constexpr double kHalfCheetahOffset = -9.231;  // QDax's per-step offset (miqd-run's)

Env make_env() {
  miqd::env::mujoco::TaskOptions o;
  o.episode_length = g_episode;
  return miqd::env::mujoco::make_task("halfcheetah-2x3", o);
}

alg::LoopParams loop_params(std::size_t threads) {
  alg::LoopParams p;
  p.batch_size = kBatch;
  p.init_teams = g_init_teams;
  p.threads = threads;
  p.seed = kSeed;
  p.rollout.episode_length = g_episode;
  p.fitness_offset = kHalfCheetahOffset * static_cast<double>(g_episode);
  return p;
}

Archive make_archive(const Env& env) {
  const auto dims = env.feature_size();
  const auto per_dim = static_cast<std::size_t>(
      std::lround(std::pow(1024.0, 1.0 / static_cast<double>(dims))));
  return Archive({.cells_per_dim = std::vector<std::size_t>(dims, per_dim)}, 1);
}

template <class Algo, class Emitters>
Algo build(std::size_t threads, Emitters emitters) {
  Env env = make_env();
  Archive a = make_archive(env);
  return Algo(loop_params(threads), std::move(env), std::move(a), std::move(emitters));
}

// The four aliases as miqd-run's with_algorithm() builds them with default settings.
struct PgaMe {
  static constexpr const char* name = "PgaMapElitesMA";
  using Algo = alg::PgaMapElitesMA<Env, Archive>;
  static Algo make(std::size_t threads) {
    return build<Algo>(threads, alg::pga_me_emitters());
  }
};
struct QdPg {
  static constexpr const char* name = "QdPgMA";
  using Algo = alg::QdPgMA<Env, Archive>;
  static Algo make(std::size_t threads) {
    alg::PgEmitterParams quality, diversity;
    quality.share = 0.34;
    diversity.share = 0.33;
    alg::GaEmitterParams ga;
    ga.share = 0.33;
    return build<Algo>(threads, alg::qd_pg_emitters(quality, diversity, ga));
  }
};
struct DcgMe {
  static constexpr const char* name = "DcgMapElitesMA";
  using Algo = alg::DcgMapElitesMA<Env, Archive>;
  static Algo make(std::size_t threads) {
    alg::DcgEmitterParams dcg;
    dcg.reward_offset = -kHalfCheetahOffset;  // miqd-run: -fitness_offset / episode length
    return build<Algo>(threads, alg::dcg_me_emitters(dcg));
  }
};
struct Miqd {
  static constexpr const char* name = "Miqd";
  using Algo = alg::Miqd<Env, Archive>;
  static Algo make(std::size_t threads) {
    return build<Algo>(threads, alg::miqd_emitters());
  }
};

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Times {
  double step = 0, train = 0, emit = 0, eval = 0;
};
std::map<std::string, Times>& one_thread_times() {
  static std::map<std::string, Times> m;
  return m;
}

// Every emitter's prepare() and emit() once, as step() calls them, then the batch's
// evaluation, on a pool of `threads`.
template <class Algo>
Times phases(Algo& algo, std::size_t threads) {
  using Context = typename Algo::context_type;
  miqd::parallel::ThreadPool pool(threads);
  Context ctx{algo.archive(), algo.layout(), algo.environment(), pool, algo.params().rollout,
              algo.iteration() + 1};
  typename Algo::batch_type batch(static_cast<Eigen::Index>(algo.layout().num_parameters()),
                                  static_cast<Eigen::Index>(kBatch));
  Times t;
  miqd::Rng rng(kSeed, 999);
  std::size_t first = 0, k = 0;
  std::apply(
      [&](auto&... e) {
        (
            [&] {
              miqd::Rng r = rng.split(k);
              auto t0 = Clock::now();
              e.prepare(ctx, r);
              t.train += seconds_since(t0);
              const std::size_t n = algo.emitter_counts()[k++];
              t0 = Clock::now();
              e.emit(ctx, r, batch, first, n);
              t.emit += seconds_since(t0);
              first += n;
            }(),
            ...);
      },
      algo.emitters());
  miqd::parallel::Evaluator<Env> evaluator(algo.environment(), pool);
  miqd::env::RolloutOptions options = algo.params().rollout;
  options.record_transitions = true;
  const auto size = algo.layout().num_parameters();
  const auto t0 = Clock::now();
  auto results = evaluator.evaluate(
      kBatch,
      [&](std::size_t j) {
        return miqd::nn::TeamPolicy<float>(
            algo.layout(),
            std::span<const float>(batch.col(static_cast<Eigen::Index>(j)).data(), size));
      },
      miqd::Rng(kSeed, 1000), options);
  t.eval = seconds_since(t0);
  benchmark::DoNotOptimize(results.data());
  return t;
}

template <class Case>
void BM_Iteration(benchmark::State& state) {
  const auto threads = static_cast<std::size_t>(state.range(0));
  auto algo = Case::make(threads);
  algo.initialise();
  Times t;
  std::size_t steps = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto stats = algo.step();
    t.step += seconds_since(t0);
    ++steps;
    benchmark::DoNotOptimize(stats.metrics.qd_score);
  }
  t.step /= static_cast<double>(steps);
  const Times p = phases(algo, threads);
  t.train = p.train;
  t.emit = p.emit;
  t.eval = p.eval;
  state.counters["train_s"] = t.train;
  state.counters["emit_s"] = t.emit;
  state.counters["eval_s"] = t.eval;
  if (threads == 1) {
    one_thread_times()[Case::name] = t;
  } else if (const auto it = one_thread_times().find(Case::name); it != one_thread_times().end()) {
    const Times& one = it->second;
    state.counters["speedup"] = one.step / t.step;
    state.counters["train_x"] = one.train / t.train;
    state.counters["emit_x"] = one.emit / t.emit;
    state.counters["eval_x"] = one.eval / t.eval;
  }
}

template <class Case>
void register_case() {
  const std::string name = std::string("iteration/") + Case::name;
  benchmark::RegisterBenchmark(name.c_str(), BM_Iteration<Case>)
      ->ArgName("threads")
      ->Arg(1)
      ->Arg(2)
      ->Iterations(static_cast<benchmark::IterationCount>(g_steps))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
}

// Removes and applies this program's own --name=value flags.
void parse_own_flags(int& argc, char** argv) {
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    auto take = [&](const char* flag, std::size_t& value) {
      const std::size_t len = std::strlen(flag);
      if (std::strncmp(argv[i], flag, len) != 0) return false;
      value = static_cast<std::size_t>(std::strtoull(argv[i] + len, nullptr, 10));
      return true;
    };
    if (take("--episode_length=", g_episode) || take("--init_teams=", g_init_teams) ||
        take("--steps=", g_steps)) {
      continue;
    }
    argv[out++] = argv[i];
  }
  argc = out;
  if (g_episode == 0) g_episode = 1;
  if (g_init_teams == 0) g_init_teams = 1;
  if (g_steps == 0) g_steps = 1;
}

}  // namespace

int main(int argc, char** argv) {
  parse_own_flags(argc, argv);
  register_case<PgaMe>();
  register_case<QdPg>();
  register_case<DcgMe>();
  register_case<Miqd>();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("episode_length", std::to_string(g_episode));
  benchmark::AddCustomContext("init_teams", std::to_string(g_init_teams));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
