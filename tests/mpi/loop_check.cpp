// Run under mpirun with any number of processes: rank 0 runs MAP-Elites (MA) and PGA-ME
// (MA) on CoopPoint twice, once evaluating on its own threads and once over every rank
// (parallel::MpiEvaluator), and requires the two saved states (archive, counters, critic,
// replay buffer) to be identical bytes; the other ranks serve the evaluations and check
// that they evaluated their share.
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/parallel/mpi_evaluator.hpp>

#include <cstdio>
#include <exception>
#include <sstream>
#include <string>
#include <tuple>

namespace {

using Env = miqd::env::CoopPoint;
using Mpi = miqd::parallel::MpiEvaluator<Env>;

miqd::algorithm::LoopParams loop_params(std::uint64_t seed) {
  miqd::algorithm::LoopParams p;
  p.batch_size = 7;  // not a multiple of 2 or 3: uneven shares
  p.init_teams = 20;
  p.seed = seed;
  p.threads = 2;
  p.actor_hidden = {8};
  return p;
}

miqd::algorithm::PgEmitterParams small_pg() {
  miqd::algorithm::PgEmitterParams pg;
  pg.critic_steps = 10;
  pg.matd3.batch_size = 32;
  pg.matd3.critic.hidden_sizes = {32, 32};
  pg.policy_gradient.steps = 5;
  pg.policy_gradient.batch_size = 32;
  return pg;
}

template <class Algo>
std::string run(Algo algo) {
  algo.initialise();
  for (int i = 0; i < 3; ++i) algo.step();
  std::ostringstream os;
  algo.save(os);
  return os.str();
}

template <class Parts, class MakeEmitters>
bool same_over_mpi(const char* name, std::uint64_t seed, MakeEmitters make_emitters) {
  using namespace miqd::algorithm;
  auto grid = [] { return miqd::archive::Grid({.cells_per_dim = {8, 8}}, 1); };
  const std::string local = run(QdLoop<Parts>(loop_params(seed), Env{}, grid(), make_emitters()));
  const std::string spread =
      run(QdLoop<WithEvaluator<Parts, Mpi>>(loop_params(seed), Env{}, grid(), make_emitters()));
  const bool same = local == spread;
  std::printf("%s: %zu-byte state %s over MPI\n", name, local.size(), same ? "identical" : "DIFFERS");
  return same;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    miqd::parallel::MpiSession mpi(argc, argv);
    constexpr int kMpiLoops = 2;  // each loop's evaluator releases the workers when it goes
    if (mpi.rank() != 0) {
      // Each loop evaluates 20 initial teams and 3 batches of 7; this rank's share of each:
      std::size_t expected = 0;
      for (const std::size_t n : {20, 7, 7, 7}) {
        const auto [first, end] = miqd::parallel::mpi_share(n, mpi.rank(), mpi.size());
        expected += end - first;
      }
      bool ok = true;
      for (int i = 0; i < kMpiLoops; ++i) {
        const std::size_t evaluated = Mpi::serve(Env{}, 1);
        std::printf("rank %d evaluated %zu teams of loop %d (its share: %zu)\n", mpi.rank(), evaluated, i, expected);
        ok = ok && evaluated == expected;
      }
      return ok ? 0 : 1;
    }
    std::printf("%d process(es)\n", mpi.size());
    using namespace miqd::algorithm;
    bool ok = same_over_mpi<MapElitesParts<Env>>("MAP-Elites (MA)", 1, [] { return std::tuple<GaEmitter>(); });
    ok = same_over_mpi<PgaMapElitesParts<Env>>("PGA-ME (MA)", 2, [] { return pga_me_emitters(small_pg()); }) && ok;
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpi_loop_check: %s\n", e.what());
    return 1;
  }
}
