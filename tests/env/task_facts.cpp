#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/env/task_facts.hpp>

namespace {

// An environment's size queries only, with a declared box and lowest reward.
struct Declared {
  std::size_t f = 2;
  std::vector<double> lower = {-2.0, 0.0}, upper = {2.0, 5.0};
  double lowest = -0.5;
  std::size_t feature_size() const { return f; }
  std::vector<double> descriptor_lower() const { return lower; }
  std::vector<double> descriptor_upper() const { return upper; }
  double lowest_step_reward() const { return lowest; }
};
struct Silent {
  std::size_t feature_size() const { return 3; }
};

}  // namespace

TEST_CASE("descriptor_box: the declared box, checked, or the unit box") {
  const auto unit = miqd::env::descriptor_box(Silent{});
  CHECK(unit.lower == std::vector<double>{0, 0, 0});
  CHECK(unit.upper == std::vector<double>{1, 1, 1});
  CHECK(unit.unit());
  const auto box = miqd::env::descriptor_box(Declared{});
  CHECK(box.lower == std::vector<double>{-2.0, 0.0});
  CHECK(box.upper == std::vector<double>{2.0, 5.0});
  CHECK_FALSE(box.unit());
  Declared wrong_size;
  wrong_size.f = 3;
  CHECK_THROWS_WITH_AS(miqd::env::descriptor_box(wrong_size), doctest::Contains("2/2 values for a feature size of 3"),
                       miqd::ConfigError);
  Declared empty_dimension;
  empty_dimension.upper = {2.0, 0.0};
  CHECK_THROWS_WITH_AS(miqd::env::descriptor_box(empty_dimension), doctest::Contains("dimension 1"), miqd::ConfigError);
  CHECK(miqd::env::descriptor_box(miqd::env::CoopPoint{}).unit());  // its features are in [0, 1]
}

TEST_CASE("lowest_step_reward and fitness_offset: min(0, lowest x steps), 0 when undeclared") {
  CHECK_FALSE(miqd::env::lowest_step_reward(Silent{}).has_value());
  CHECK(miqd::env::fitness_offset(Silent{}, 100) == 0.0);
  CHECK(*miqd::env::lowest_step_reward(Declared{}) == -0.5);
  CHECK(miqd::env::fitness_offset(Declared{}, 100) == -50.0);
  Declared positive;
  positive.lowest = 0.25;  // an episode that ends after one step returns 0.25, a full one 25
  CHECK(miqd::env::fitness_offset(positive, 100) == 0.0);
  // CoopPoint: each of the n d coordinates moves at most s = 0.05 away and pays at most c = 0.01.
  CHECK(miqd::env::lowest_step_reward(miqd::env::CoopPoint{}) == doctest::Approx(-0.12).epsilon(1e-12));
  miqd::env::CoopPoint three({.num_agents = 3, .dims_per_agent = 2, .step_size = 0.1, .action_cost = 0.02});
  CHECK(miqd::env::lowest_step_reward(three) == doctest::Approx(-0.72).epsilon(1e-12));
}

TEST_CASE("CoopPoint's lowest_step_reward bounds every step's reward (extreme actions, by the engine)") {
  miqd::env::CoopPoint env({.num_agents = 2, .episode_length = 200, .terminate_outside = false});
  miqd::Rng rng(3);
  env.reset(rng);
  const double lowest = env.lowest_step_reward();
  double worst = 0.0;
  // Full speed away from the goal (0.5): the worst case the bound is worked out for.
  for (int t = 0; t < 200; ++t) {
    const std::vector<float> u = {-1.0f, -1.0f};
    worst = std::min(worst, env.step(u).reward);
  }
  CHECK(worst >= lowest - 1e-12);
  CHECK(worst == doctest::Approx(lowest).epsilon(1e-9));  // and it is reached
}
