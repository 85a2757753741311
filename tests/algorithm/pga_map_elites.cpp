#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;

miqd::algorithm::LoopParams loop_params(std::uint64_t seed, std::size_t threads = 1) {
  miqd::algorithm::LoopParams p;
  p.batch_size = 8;
  p.init_teams = 32;
  p.threads = threads;
  p.seed = seed;
  p.actor_hidden = {16};
  p.fitness_offset = -6.0;  // CoopPoint's lowest possible return (see map_elites.cpp)
  return p;
}

/// PGA-ME scaled to the toy task: small critic, short training per iteration.
miqd::algorithm::PgEmitterParams small_pg() {
  miqd::algorithm::PgEmitterParams pg;
  pg.critic_steps = 40;
  pg.buffer_capacity = 100000;
  pg.matd3.batch_size = 64;
  pg.matd3.critic.hidden_sizes = {64, 64};
  pg.matd3.critic.learning_rate = 1e-3;
  pg.matd3.actor.learning_rate = 1e-3;
  pg.policy_gradient.steps = 20;
  pg.policy_gradient.batch_size = 64;
  pg.policy_gradient.learning_rate = 3e-3;
  return pg;
}

using Pga = miqd::algorithm::PgaMapElitesMA<CoopPoint>;
using Me = miqd::algorithm::MapElitesMA<CoopPoint>;

miqd::archive::Grid grid() { return miqd::archive::Grid({.cells_per_dim = {10, 10}}, 1); }

Pga make_pga(std::uint64_t seed, std::size_t threads = 1) {
  return Pga(loop_params(seed, threads), CoopPoint{}, grid(),
             miqd::algorithm::pga_me_emitters(small_pg()));
}


}  // namespace

TEST_CASE("PgaMapElitesMA: shares split the batch into GA, PG and the greedy actor") {
  // Without termination every episode lasts exactly 50 steps, so the buffer size is known.
  miqd::env::CoopPointParams task;
  task.terminate_outside = false;
  Pga algo(loop_params(1), CoopPoint(task), grid(), miqd::algorithm::pga_me_emitters(small_pg()));
  const auto& [ga, pg] = algo.emitters();
  CHECK(ga.count(8) == 4);
  CHECK(pg.count(8) == 4);
  CHECK(ga.count(7) + pg.count(7) == 7);
  algo.initialise();
  // Every transition of the 32 initial 50-step episodes is in the buffer...
  CHECK(pg.buffer().size() == 32 * 50);
  CHECK(pg.last_stats().critic_steps == 0);
  algo.step();
  // ... then the critic trained for its 40 steps and all 8 offspring's episodes were added.
  CHECK(pg.last_stats().critic_steps == 40);
  CHECK(pg.buffer().size() == 40 * 50);
}

TEST_CASE("PgaMapElitesMA: thread count does not change the archive; resume is exact") {
  Pga a = make_pga(3, 1), b = make_pga(3, 2);
  a.initialise();
  b.initialise();
  for (int i = 0; i < 3; ++i) {
    a.step();
    b.step();
  }
  CHECK(miqd::test::same_archive(a.archive(), b.archive()));

  std::stringstream state;
  a.save(state);
  Pga c = make_pga(3, 1);
  c.load(state);
  for (int i = 0; i < 2; ++i) {
    a.step();
    c.step();
  }
  CHECK(miqd::test::same_archive(a.archive(), c.archive()));
}

TEST_SUITE("slow") {
TEST_CASE("PgaMapElitesMA beats MapElitesMA on QD-score for the same evaluations") {
  // Same seeds, batch and evaluation budget (32 + 100 x 8 episodes) for both; the mean over
  // 3 seeds is compared. On CoopPoint the policy gradient steers parents towards the goal,
  // so PGA-ME's elites are better and its offspring reach more cells. Measured over seeds
  // 11-18 at this budget: ME 228 +- 14, PGA-ME 278 +- 19 (QD-score, mean +- sd), PGA-ME
  // ahead on every seed. The mean of 3 seeds then has a spread of about 8 (ME) and 11
  // (PGA-ME), so requiring a 10% lead (about 23) sits well inside the measured gap of 50.
  const int iterations = 100;
  double me_total = 0, pga_total = 0;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    Me me(loop_params(seed), CoopPoint{}, grid());
    me.initialise();
    Pga pga = make_pga(seed);
    pga.initialise();
    for (int i = 0; i < iterations; ++i) {
      me.step();
      pga.step();
    }
    CHECK(me.evaluations() == pga.evaluations());
    me_total += me.metrics().qd_score;
    pga_total += pga.metrics().qd_score;
    MESSAGE("seed " << seed << ": ME " << me.metrics().qd_score << ", PGA-ME "
                    << pga.metrics().qd_score);
  }
  CHECK(pga_total > 1.10 * me_total);
}
}
