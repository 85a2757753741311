// Run under mpirun with any number of processes: rank 0 runs MAP-Elites (MA), PGA-ME (MA),
// QD-PG (MA), DCG-ME (MA) and MIQD on CoopPoint twice, once evaluating on its own threads and once over every rank
// (parallel::MpiEvaluator: the episodes and the policy-gradient offspring), and requires
// the two saved states (archive, counters, critics, MINE, replay buffers) to be identical
// bytes; the other ranks serve and check that they evaluated their share of the teams and
// computed their share of the offspring.
#include <miqd/algorithm/apportion.hpp>
#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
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

constexpr std::size_t kBatch = 7, kInitTeams = 20, kIterations = 3;

miqd::algorithm::LoopParams loop_params(std::uint64_t seed) {
  miqd::algorithm::LoopParams p;
  p.batch_size = kBatch;  // not a multiple of 2 or 3: uneven shares
  p.init_teams = kInitTeams;
  p.seed = seed;
  p.threads = 2;
  p.actor_hidden = {8};
  return p;
}

miqd::algorithm::PgEmitterParams small_pg() {
  miqd::algorithm::PgEmitterParams pg;
  pg.critic_steps = 10;
  pg.batch_size = 32;
  pg.critic.hidden_sizes = {32, 32};
  pg.policy_gradient.steps = 5;
  pg.policy_gradient.batch_size = 32;
  return pg;
}

miqd::algorithm::MiqdEmitterParams small_miqd() {
  miqd::algorithm::MiqdEmitterParams mi;
  mi.critic_steps = 10;
  mi.batch_size = 32;
  mi.critic.hidden_sizes = {32, 32};
  mi.mine.hidden = {16};
  mi.mine.batch_size = 32;
  mi.policy_gradient.steps = 5;
  mi.policy_gradient.batch_size = 32;
  return mi;
}

miqd::algorithm::DcgEmitterParams small_dcg() {
  miqd::algorithm::DcgEmitterParams dcg;
  dcg.critic_steps = 10;
  dcg.batch_size = 32;
  dcg.critic.hidden_sizes = {32, 32};
  dcg.policy_gradient.steps = 5;
  dcg.policy_gradient.batch_size = 32;
  return dcg;
}

// QD-PG's emitters with QDax's shares on small_pg()'s networks.
auto small_qd_pg() {
  auto quality = small_pg(), diversity = small_pg();
  quality.share = 0.34;
  diversity.share = 0.33;
  return miqd::algorithm::qd_pg_emitters(quality, diversity);
}

// Each gradient emitter's columns of the batch (apportioned by the loop from the shares).
template <class Emitters>
std::vector<std::size_t> columns(const Emitters& emitters) {
  std::vector<double> shares;
  std::apply([&](const auto&... e) { (shares.push_back(e.share()), ...); }, emitters);
  return miqd::algorithm::apportion(kBatch, shares);
}

// The policy-gradient offspring of each call of MpiEvaluator::policy_gradient in an
// iteration: each gradient emitter's columns less its injected actors (PGA-ME's emitter
// and both of QD-PG's: the greedy actor; DCG-ME: its injection share, none by default;
// MIQD: none).
std::vector<std::size_t> pga_offspring() { return {columns(miqd::algorithm::pga_me_emitters(small_pg()))[1] - 1}; }
std::vector<std::size_t> qd_pg_offspring() {
  const auto c = columns(small_qd_pg());
  return {c[0] - 1, c[1] - 1};
}
std::vector<std::size_t> dcg_offspring() {
  const std::size_t c = columns(miqd::algorithm::dcg_me_emitters(small_dcg()))[1];
  const double parts[2] = {1.0 - small_dcg().injection_share, small_dcg().injection_share};
  return {c - miqd::algorithm::apportion(c, parts)[1]};
}
std::vector<std::size_t> miqd_offspring() { return {columns(miqd::algorithm::miqd_emitters(small_miqd()))[1]}; }

template <class Algo>
std::string run(Algo algo) {
  algo.initialise();
  for (std::size_t i = 0; i < kIterations; ++i) algo.step();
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
    // Each loop's evaluator releases the workers when it goes; the offspring of each
    // loop's policy-gradient calls per iteration, in loop order:
    const std::vector<std::size_t> offspring_per_iteration[] = {
        {}, pga_offspring(), qd_pg_offspring(), dcg_offspring(), miqd_offspring()};
    if (mpi.rank() != 0) {
      auto share = [&](std::size_t n) {
        const auto [first, end] = miqd::parallel::mpi_share(n, mpi.rank(), mpi.size());
        return end - first;
      };
      // Each loop evaluates the initial teams and kIterations batches; this rank's share:
      const std::size_t teams = share(kInitTeams) + kIterations * share(kBatch);
      bool ok = true;
      for (const auto& calls : offspring_per_iteration) {
        std::size_t offspring = 0;
        for (const std::size_t n : calls) offspring += kIterations * share(n);
        const miqd::parallel::MpiServed served = Mpi::serve(Env{}, 1);
        std::printf("rank %d evaluated %zu teams (its share: %zu) and computed %zu offspring (its share: %zu)\n",
                    mpi.rank(), served.teams, teams, served.offspring, offspring);
        ok = ok && served.teams == teams && served.offspring == offspring;
      }
      return ok ? 0 : 1;
    }
    std::printf("%d process(es)\n", mpi.size());
    using namespace miqd::algorithm;
    using Grid = miqd::archive::Grid;
    bool ok = same_over_mpi<MapElitesParts<Env>>("MAP-Elites (MA)", 1, [] { return std::tuple<GaEmitter>(); });
    ok = same_over_mpi<PgaMapElitesParts<Env>>("PGA-ME (MA)", 2, [] { return pga_me_emitters(small_pg()); }) && ok;
    ok = same_over_mpi<QdPgParts<Env, Grid>>("QD-PG (MA)", 4, [] { return small_qd_pg(); }) && ok;
    ok = same_over_mpi<DcgMapElitesParts<Env, Grid>>("DCG-ME (MA)", 5, [] { return dcg_me_emitters(small_dcg()); }) && ok;
    ok = same_over_mpi<MiqdParts<Env, Grid>>("MIQD", 3, [] { return miqd_emitters(small_miqd()); }) && ok;
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpi_loop_check: %s\n", e.what());
    return 1;
  }
}
