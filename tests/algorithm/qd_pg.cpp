#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "algorithm/toy_setup.hpp"
#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;
using Algo = miqd::algorithm::QdPgMA<CoopPoint>;

Algo make(std::uint64_t seed, std::size_t threads = 1) {
  return Algo(miqd::test::toy_loop(seed, threads), CoopPoint{}, miqd::test::toy_grid(),
              miqd::algorithm::qd_pg_emitters(miqd::test::toy_qd_pg(), miqd::test::toy_qd_pg()));
}

}  // namespace

TEST_CASE("QdPgMA: a quality and a diversity emitter share the batch; both critics train") {
  Algo algo = make(1);
  auto& [quality, diversity] = algo.emitters();
  CHECK(quality.params().reward == miqd::algorithm::PgReward::extrinsic);
  CHECK(diversity.params().reward == miqd::algorithm::PgReward::novelty);
  CHECK_FALSE(diversity.params().inject_greedy_actor);
  CHECK(algo.emitter_counts() == std::vector<std::size_t>{4, 4});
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
  miqd::test::check_threads_and_resume([](std::size_t threads) { return make(7, threads); });
}
