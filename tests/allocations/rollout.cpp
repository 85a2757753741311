// Counts heap allocations to check that a rollout allocates per episode, never per step.
#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>

#include <cstddef>

#include "env/test_policies.hpp"
#include "support/counting_allocator.hpp"

namespace {

std::size_t allocations_of_episode(std::size_t length, bool record, double noise) {
  miqd::env::CoopPoint env({.terminate_outside = false});
  miqd::test::LinearPolicy team({3, 3}, {1, 1});
  team.biases = {{0.01f}, {-0.01f}};
  miqd::Rng rng(1);
  const miqd::env::RolloutOptions options{
      .episode_length = length, .action_noise = noise, .record_transitions = record};
  const std::size_t before = miqd::test::allocations();
  {
    const auto result = miqd::env::evaluate(team, env, rng, options);
    REQUIRE(result.steps == length);
  }
  return miqd::test::allocations() - before;
}

}  // namespace

TEST_CASE("evaluate: allocations do not grow with the episode length") {
  for (const bool record : {false, true}) {
    for (const double noise : {0.0, 0.3}) {
      CAPTURE(record);
      CAPTURE(noise);
      const std::size_t short_episode = allocations_of_episode(5, record, noise);
      const std::size_t long_episode = allocations_of_episode(2000, record, noise);
      CHECK(short_episode == long_episode);
      CHECK(short_episode > 0);  // the counter does see the rollout's own buffers
    }
  }
}
