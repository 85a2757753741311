// One QdLoop::step() of MAP-Elites (MA) and PGA-ME (MA) on halfcheetah-2x3 (batch B = 8,
// actors 64-64, a 32x32 grid, the published 1000-step episodes), the batch evaluated on
// rank 0 alone (parallel::Evaluator, one thread) and over every process of the MPI job
// (parallel::MpiEvaluator, one thread per rank), side by side in one run:
//
//   mpirun -np 2 build/release/benchmarks/bench_mpi_iteration
//
// (as root, Open MPI also wants OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1).
// Both runs of an algorithm start from the same seed and do the same work iteration by
// iteration (the MPI evaluator's results are those of one process). For each row a fresh
// run is built and initialised (not timed); each benchmark iteration is one step().
//
// Counters per iteration: ranks; sent_B and received_B, the bytes rank 0 sent (commands,
// team vectors, and for PGA-ME the workers' policy-gradient offspring: Q_1, parents and
// their drawn batches) and received (results, with every transition for PGA-ME's replay
// buffer, and the offspring); pg_s, the seconds of the policy-gradient phase; on the MPI
// rows, speedup = (rank 0 alone) / (all ranks). The floor of an MPI iteration is the loop's
// own work on rank 0 (PGA-ME's critic training), plus the slowest rank's share.
//
// Flags (before Google Benchmark's own): --episode_length=N (default 1000), --steps=N (timed
// iterations per row, default 3). The other ranks serve until rank 0's benchmarks end.
#include <benchmark/benchmark.h>
#include <mpi.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/parallel/mpi_evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace {

namespace alg = miqd::algorithm;
using Env = miqd::env::mujoco::MaMuJoCo;
using Archive = miqd::archive::Grid;
using Mpi = miqd::parallel::MpiEvaluator<Env>;

std::size_t g_episode = 1000;
std::size_t g_steps = 3;
constexpr std::size_t kBatch = 8;
constexpr std::size_t kInitTeams = 16;
constexpr std::uint64_t kSeed = 2024;
constexpr double kHalfCheetahOffset = -9.231;  // QDax's per-step offset (miqd-run's)
constexpr int kTagMore = 7199;                  // rank 0 -> workers: serve another loop (1) or end (0)

Env make_env() {
  miqd::env::mujoco::TaskOptions o;
  o.episode_length = g_episode;
  return miqd::env::mujoco::make_task("halfcheetah-2x3", o);
}

alg::LoopParams loop_params() {
  alg::LoopParams p;
  p.batch_size = kBatch;
  p.init_teams = kInitTeams;
  p.threads = 1;
  p.seed = kSeed;
  p.rollout.episode_length = g_episode;
  p.fitness_offset = kHalfCheetahOffset * static_cast<double>(g_episode);
  return p;
}

Archive make_archive() { return Archive({.cells_per_dim = {32, 32}}, 1); }

// Tells every other rank whether to serve another loop.
void tell_workers(int more) {
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  for (int r = 1; r < ranks; ++r) MPI_Send(&more, 1, MPI_INT, r, kTagMore, MPI_COMM_WORLD);
}

std::map<std::string, double>& local_seconds() {
  static std::map<std::string, double> m;
  return m;
}

// The alias `Parts` with its default emitters, evaluated by `Evaluator`.
template <class Parts, class Evaluator>
void step(benchmark::State& state, const std::string& name, bool over_mpi) {
  using Algo = alg::QdLoop<alg::WithEvaluator<Parts, Evaluator>>;
  {
    Algo algo(loop_params(), make_env(), make_archive());
    algo.initialise();
    std::uint64_t sent = 0, received = 0;
    if constexpr (std::is_same_v<Evaluator, Mpi>) {
      sent = algo.evaluator().bytes_sent();
      received = algo.evaluator().bytes_received();
    }
    const auto t0 = std::chrono::steady_clock::now();
    double policy_gradient = 0.0;
    for (auto _ : state) policy_gradient += algo.step().phases[alg::Phase::policy_gradient];
    const double per_step =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / static_cast<double>(g_steps);
    state.counters["pg_s"] = policy_gradient / static_cast<double>(g_steps);
    int ranks = 1;
    if constexpr (std::is_same_v<Evaluator, Mpi>) {
      ranks = algo.evaluator().ranks();
      state.counters["sent_B"] = static_cast<double>(algo.evaluator().bytes_sent() - sent) / static_cast<double>(g_steps);
      state.counters["received_B"] =
          static_cast<double>(algo.evaluator().bytes_received() - received) / static_cast<double>(g_steps);
    }
    state.counters["ranks"] = ranks;
    if (!over_mpi) {
      local_seconds()[name] = per_step;
    } else if (const auto it = local_seconds().find(name); it != local_seconds().end()) {
      state.counters["speedup"] = it->second / per_step;
    }
  }
  if (over_mpi) tell_workers(1);  // the loop's evaluator released them: serve the next one
}

void register_rows() {
  const auto steps = static_cast<benchmark::IterationCount>(g_steps);
  auto add = [&](const std::string& name, auto local, auto mpi) {
    benchmark::RegisterBenchmark((name + "/rank0_alone").c_str(), local)->Iterations(steps)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark((name + "/all_ranks").c_str(), mpi)->Iterations(steps)->Unit(benchmark::kMillisecond)->UseRealTime();
  };
  using Me = alg::MapElitesParts<Env, Archive>;
  using Pga = alg::PgaMapElitesParts<Env, Archive>;
  using Local = miqd::parallel::Evaluator<Env>;
  add("MapElitesMA", [](benchmark::State& s) { step<Me, Local>(s, "me", false); },
      [](benchmark::State& s) { step<Me, Mpi>(s, "me", true); });
  add("PgaMapElitesMA", [](benchmark::State& s) { step<Pga, Local>(s, "pga", false); },
      [](benchmark::State& s) { step<Pga, Mpi>(s, "pga", true); });
}

// Reads and removes this program's flags.
void parse_flags(int& argc, char** argv) {
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--episode_length=", 17) == 0) {
      g_episode = std::strtoul(argv[i] + 17, nullptr, 10);
    } else if (std::strncmp(argv[i], "--steps=", 8) == 0) {
      g_steps = std::strtoul(argv[i] + 8, nullptr, 10);
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
}

}  // namespace

int main(int argc, char** argv) {
  miqd::parallel::MpiSession mpi(argc, argv);
  parse_flags(argc, argv);
  if (mpi.rank() != 0) {
    const Env env = make_env();
    int more = 1;
    while (more != 0) {
      Mpi::serve(env, 1);
      MPI_Recv(&more, 1, MPI_INT, 0, kTagMore, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    }
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  register_rows();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  {
    // The workers are serving (a row's loop released them, or none ran): one more
    // evaluator, destroyed at once, releases them; then they are told to end.
    miqd::parallel::ThreadPool pool(1);
    const Mpi release(make_env(), pool);
  }
  tell_workers(0);
  return 0;
}
