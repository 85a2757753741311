#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>
#include <type_traits>

#include "algorithm/toy_setup.hpp"
#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;
using Algo = miqd::algorithm::QdPgMA<CoopPoint>;

Algo make(std::uint64_t seed, std::size_t threads = 1) {
  return Algo(miqd::test::toy_loop(seed, threads), CoopPoint{}, miqd::test::toy_grid(),
              miqd::algorithm::qd_pg_emitters(miqd::test::toy_qd_pg(0.34), miqd::test::toy_qd_pg(0.33)));
}

}  // namespace

TEST_CASE("QdPgMA: quality, diversity and genetic emitters share the batch; both critics train") {
  Algo algo = make(1);
  auto& [quality, diversity, ga] = algo.emitters();
  static_assert(std::is_same_v<std::remove_cvref_t<decltype(quality)>::reward_type, miqd::intrinsic::None<float>>);
  static_assert(std::is_same_v<std::remove_cvref_t<decltype(diversity)>::reward_type, miqd::intrinsic::Novelty<float>>);
  CHECK(quality.params().inject_greedy_actor);
  CHECK_FALSE(diversity.params().inject_greedy_actor);
  CHECK(ga.share() == 0.33);
  CHECK(algo.emitter_counts() == std::vector<std::size_t>{3, 3, 2});
  algo.initialise();
  CHECK(quality.buffer().size() == diversity.buffer().size());
  // Only the diversity critic's transitions carry fd_t, the descriptor its novelty scores.
  CHECK(quality.buffer().layout().fragment_descriptor_size == 0);
  CHECK(diversity.buffer().layout().fragment_descriptor_size == 2);
  CHECK(diversity.intrinsic().size() > 1);
  algo.step();
  CHECK(quality.last_stats().critic_steps == 40);
  CHECK(diversity.last_stats().critic_steps == 40);
  CHECK(std::isfinite(diversity.last_stats().critic_loss));
  // The novelty of fragment descriptors varies from transition to transition.
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(2);
  diversity.buffer().sample(batch, 256, rng);
  miqd::MatrixX<float> novelty(1, 256);
  auto reward = diversity.intrinsic();
  reward.rewards(batch, miqd::MatrixX<float>(), novelty);
  CHECK(novelty.minCoeff() >= 0.0f);
  CHECK(novelty.maxCoeff() - novelty.minCoeff() > 1e-4f);
}

TEST_CASE("QdPgMA: thread count does not change the archive; resume is exact") {
  miqd::test::check_threads_and_resume([](std::size_t threads) { return make(7, threads); });
}
