#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;
using Algo = miqd::algorithm::QdPgMA<CoopPoint>;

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
  pg.novelty.threshold = 0.02;
  return pg;
}

miqd::archive::Grid grid() { return miqd::archive::Grid({.cells_per_dim = {10, 10}}, 1); }

Algo make(std::uint64_t seed, std::size_t threads = 1) {
  return Algo(loop_params(seed, threads), CoopPoint{}, grid(),
              miqd::algorithm::qd_pg_emitters(small_pg(), small_pg()));
}

}  // namespace

TEST_CASE("QdPgMA: a quality and a diversity emitter share the batch; both critics train") {
  Algo algo = make(1);
  auto& [quality, diversity] = algo.emitters();
  CHECK(quality.params().reward == miqd::algorithm::PgReward::extrinsic);
  CHECK(diversity.params().reward == miqd::algorithm::PgReward::novelty);
  CHECK_FALSE(diversity.params().inject_greedy_actor);
  CHECK(quality.count(8) + diversity.count(8) == 8);
  algo.initialise();
  CHECK(quality.buffer().size() == diversity.buffer().size());
  algo.step();
  CHECK(quality.last_stats().critic_steps == 40);
  CHECK(diversity.last_stats().critic_steps == 40);
  CHECK(std::isfinite(diversity.last_stats().critic_loss));
  // The two critics learn different rewards, so their losses differ.
  CHECK(quality.last_stats().critic_loss != diversity.last_stats().critic_loss);
}

TEST_CASE("QdPgMA: thread count does not change the archive; resume is exact") {
  Algo a = make(7, 1), b = make(7, 2);
  a.initialise();
  b.initialise();
  for (int i = 0; i < 3; ++i) {
    a.step();
    b.step();
  }
  CHECK(miqd::test::same_archive(a.archive(), b.archive()));
  std::stringstream state;
  a.save(state);
  Algo c = make(7, 1);
  c.load(state);
  for (int i = 0; i < 2; ++i) {
    a.step();
    c.step();
  }
  CHECK(miqd::test::same_archive(a.archive(), c.archive()));
}
