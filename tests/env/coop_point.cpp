#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "env/test_policies.hpp"
#include "support/seed.hpp"

using miqd::env::CoopPoint;
using miqd::env::CoopPointFeature;
using miqd::env::CoopPointParams;

static_assert(miqd::env::Environment<CoopPoint>);

namespace {

CoopPointParams deterministic_start() {
  CoopPointParams p;
  p.reset_noise = 0.0;
  return p;
}

std::vector<float> to_vector(std::span<const float> s) { return {s.begin(), s.end()}; }

// The constant optimal team of the start `rng` gives: the optimal actions depend on the
// reset state, so a copy of the stream resets `env` first (which leaves optimal_return()
// for that start).
miqd::test::ConstantPolicy optimal_team(CoopPoint& env, const miqd::Rng& rng) {
  miqd::Rng probe = rng;
  env.reset(probe);
  const std::size_t steps = env.params().episode_length;
  miqd::test::ConstantPolicy team;
  team.actions.resize(env.num_agents());
  for (std::size_t a = 0; a < env.num_agents(); ++a) {
    for (std::size_t j = 0; j < env.action_size(a); ++j) {
      team.actions[a].push_back(
          static_cast<float>(env.optimal_action(a * env.action_size(a) + j, steps)));
    }
  }
  return team;
}

}  // namespace

TEST_CASE("CoopPoint: sizes follow agents and dimensions") {
  CoopPoint env({.num_agents = 3, .dims_per_agent = 2, .episode_length = 17});
  CHECK(env.num_agents() == 3);
  CHECK(env.coordinates() == 6);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(env.observation_size(i) == 5);
    CHECK(env.action_size(i) == 2);
    CHECK(env.observation(i).size() == 5);
  }
  CHECK(env.state_size() == 13);
  CHECK(env.state().size() == 13);
  CHECK(env.feature_size() == 6);
  CHECK(env.features().size() == 6);
  CHECK(env.max_episode_steps() == 17);
}

TEST_CASE("CoopPoint: bad parameters are a ConfigError naming the field") {
  auto bad = [](CoopPointParams p) { CHECK_THROWS_AS(CoopPoint{p}, miqd::ConfigError); };
  CoopPointParams p;
  p.num_agents = 0;
  bad(p);
  p = {};
  p.dims_per_agent = 0;
  bad(p);
  p = {};
  p.episode_length = 0;
  bad(p);
  p = {};
  p.step_size = 0.0;
  bad(p);
  p = {};
  p.action_cost = -1.0;
  bad(p);
  p = {};
  p.goal = 1.0;  // on the boundary of the default box
  bad(p);
  p = {};
  p.reset_noise = 2.0;
  bad(p);
  p = {};
  p.step_size = std::numeric_limits<double>::quiet_NaN();
  bad(p);
  try {
    CoopPoint env({.action_cost = -0.5});
    FAIL("no exception");
  } catch (const miqd::ConfigError& e) {
    CHECK(std::string(e.what()).find("action_cost") != std::string::npos);
  }
}

TEST_CASE("CoopPoint: reset is deterministic by seed and stays within the noise") {
  CoopPoint a({.num_agents = 3, .dims_per_agent = 2, .reset_noise = 0.1});
  CoopPoint b = a;
  miqd::Rng ra(miqd::test::seed()), rb(miqd::test::seed()), rc(miqd::test::seed() + 1);
  a.reset(ra);
  b.reset(rb);
  CHECK(to_vector(a.state()) == to_vector(b.state()));
  CHECK(ra == rb);
  CoopPoint c = a;
  c.reset(rc);
  CHECK(to_vector(a.state()) != to_vector(c.state()));
  for (double x : a.position()) {
    CHECK(std::abs(x) <= 0.1);
  }
  // Velocities and the time fraction start at zero.
  for (std::size_t j = 6; j < 13; ++j) CHECK(a.state()[j] == 0.0f);
}

TEST_CASE("CoopPoint: reward, observations, state and features of two hand-worked steps") {
  CoopPoint env(deterministic_start());  // 2 agents, 1 dim, s = 0.05, c = 0.01, g = 0.5
  miqd::Rng rng(1);
  env.reset(rng);
  CHECK(env.features()[0] == doctest::Approx(0.5));  // phi of the reset state x = 0

  // u = (0.5, -1): x = (0.025, -0.05);
  // r = (0.5 - 0.475) + (0.5 - 0.55) - 0.01 (0.25 + 1) = -0.0375.
  std::vector<float> u = {0.5f, -1.0f};
  auto r = env.step(u);
  CHECK(r.valid);
  CHECK_FALSE(r.terminated);
  CHECK(r.reward == doctest::Approx(-0.0375).epsilon(1e-9));

  // u = (2, 0) is clipped to (1, 0): x0 = 0.075; r = (0.475 - 0.425) - 0.01 = 0.04.
  u = {2.0f, 0.0f};
  r = env.step(u);
  CHECK(r.reward == doctest::Approx(0.04).epsilon(1e-9));
  CHECK(env.position()[0] == doctest::Approx(0.075));
  CHECK(env.position()[1] == doctest::Approx(-0.05));
  CHECK(env.time() == 2);

  const std::vector<float> o0 = to_vector(env.observation(0));
  const std::vector<float> o1 = to_vector(env.observation(1));
  REQUIRE(o0.size() == 3);
  CHECK(o0[0] == doctest::Approx(0.075f));
  CHECK(o0[1] == doctest::Approx(0.05f));
  CHECK(o0[2] == doctest::Approx(2.0f / 50.0f));
  CHECK(o1[0] == doctest::Approx(-0.05f));
  CHECK(o1[1] == doctest::Approx(0.0f));
  CHECK(o1[2] == doctest::Approx(2.0f / 50.0f));

  const std::vector<float> s = to_vector(env.state());
  const std::vector<float> s_expected = {0.075f, -0.05f, 0.05f, 0.0f, 0.04f};
  REQUIRE(s.size() == s_expected.size());
  for (std::size_t k = 0; k < s.size(); ++k) CHECK(s[k] == doctest::Approx(s_expected[k]));

  // Position mapped from [-1, 1] to [0, 1].
  CHECK(env.features()[0] == doctest::Approx((0.075 + 1.0) / 2.0));
  CHECK(env.features()[1] == doctest::Approx((1.0 - 0.05) / 2.0));
}

TEST_CASE("CoopPoint: upper-half features are indicators of x_j > 0") {
  CoopPointParams p = deterministic_start();
  p.feature = CoopPointFeature::upper_half;
  CoopPoint env(p);
  miqd::Rng rng(2);
  env.reset(rng);
  CHECK(to_vector(env.features()) == std::vector<float>{0.0f, 0.0f});  // x = 0 is not > 0
  std::vector<float> u = {1.0f, -1.0f};
  env.step(u);
  CHECK(to_vector(env.features()) == std::vector<float>{1.0f, 0.0f});
}

TEST_CASE("CoopPoint: leaving the box terminates exactly at the step that crosses it") {
  CoopPointParams p = deterministic_start();
  p.step_size = 0.25;  // exact in binary: x = 0.25, 0.5, 0.75, 1.0
  p.bound = 0.9;
  CoopPoint env(p);
  miqd::Rng rng(3);
  env.reset(rng);
  std::vector<float> u = {1.0f, 0.0f};
  for (int t = 1; t <= 3; ++t) CHECK_FALSE(env.step(u).terminated);
  CHECK(env.step(u).terminated);
  CHECK(env.features()[0] == 1.0f);  // clamped to the unit box

  p.terminate_outside = false;
  CoopPoint free(p);
  free.reset(rng);
  for (int t = 1; t <= 6; ++t) CHECK_FALSE(free.step(u).terminated);
}

TEST_CASE("CoopPoint: a non-finite action is reported, not applied; a wrong size throws") {
  CoopPoint env;
  miqd::Rng rng(4);
  env.reset(rng);
  const std::vector<float> before = to_vector(env.state());
  std::vector<float> u = {0.1f, std::numeric_limits<float>::infinity()};
  const auto r = env.step(u);
  CHECK_FALSE(r.valid);
  CHECK(r.problem.find("agent 1") != std::string::npos);
  CHECK(to_vector(env.state()) == before);
  std::vector<float> wrong = {0.1f, 0.2f, 0.3f};
  CHECK_THROWS_AS(env.step(wrong), miqd::DimensionError);
}

TEST_CASE("CoopPoint: copies are independent") {
  CoopPoint a;
  miqd::Rng rng(5);
  a.reset(rng);
  CoopPoint b = a;
  std::vector<float> u = {1.0f, 1.0f};
  b.step(u);
  CHECK(a.time() == 0);
  CHECK(b.time() == 1);
  CHECK(a.position()[0] != b.position()[0]);
}

TEST_CASE("CoopPoint: closed-form optimum by hand in each regime") {
  struct Case {
    double cost;
    std::size_t steps;
    double speed;   // m* = min(1, s / 2c, D / sT) with s = 0.05, D = 0.5
    double total;   // 2 coordinates x T (s m - c m^2)
  };
  const Case cases[] = {
      {0.01, 50, 0.2, 2 * 50 * (0.05 * 0.2 - 0.01 * 0.04)},      // distance-bound: 0.96
      {0.1, 20, 0.25, 2 * 20 * (0.05 * 0.25 - 0.1 * 0.0625)},    // cost-bound: 0.25
      {0.001, 5, 1.0, 2 * 5 * (0.05 - 0.001)},                   // saturated: 0.49
      {0.0, 50, 0.2, 1.0},                                       // no cost: the distance
  };
  for (const Case& c : cases) {
    CoopPointParams p = deterministic_start();
    p.action_cost = c.cost;
    p.episode_length = c.steps;
    CoopPoint env(p);
    miqd::Rng rng(6);
    env.reset(rng);
    CHECK(env.optimal_speed(0, c.steps) == doctest::Approx(c.speed));
    CHECK(env.optimal_action(1, c.steps) == doctest::Approx(c.speed));  // goal is above
    CHECK(env.optimal_return(c.steps) == doctest::Approx(c.total).epsilon(1e-12));
  }
}

TEST_CASE("CoopPoint: the hand-coded optimal team reaches the closed-form optimum") {
  const double costs[] = {0.01, 0.1, 0.001, 0.0};
  const std::size_t lengths[] = {50, 20, 5, 50};
  for (int k = 0; k < 4; ++k) {
    CoopPointParams p;
    p.num_agents = 2;
    p.dims_per_agent = 2;
    p.start = -0.2;  // distances around 0.7, below the goal
    p.reset_noise = 0.1;
    p.action_cost = costs[k];
    p.episode_length = lengths[k];
    CoopPoint env(p);
    for (std::uint64_t s = 0; s < 5; ++s) {
      miqd::Rng rng(miqd::test::seed(), s);
      miqd::test::ConstantPolicy team = optimal_team(env, rng);
      const double best = env.optimal_return(p.episode_length);
      const auto result = miqd::env::evaluate(team, env, rng);
      REQUIRE(result.valid);
      CHECK(result.steps == p.episode_length);
      CHECK(result.fitness == doctest::Approx(best).epsilon(1e-6));

      // No team does better: faster or slower constant teams, noisy versions of the
      // optimum and random linear teams.
      for (const float factor : {0.8f, 0.95f, 1.05f, 1.25f}) {
        miqd::test::ConstantPolicy scaled = team;
        for (auto& a : scaled.actions)
          for (float& x : a) x *= factor;
        miqd::Rng r1(miqd::test::seed(), s);
        const auto other = miqd::env::evaluate(scaled, env, r1);
        CHECK(other.fitness <= best + 1e-9);
        // Strictly worse unless the action saturates at 1 (then faster is not possible).
        if (factor < 1.0f || env.optimal_speed(0, p.episode_length) < 0.9) {
          CHECK(other.fitness < best - 1e-7);
        }
      }
      // Noisy optima: each trial is its own episode (own reset, own action noise), compared
      // with the optimum of its own start. No episode may beat it, and the noise must cost
      // return on average: the mean shortfall over the trials is more than 4 of its
      // standard errors above 0 (so neither a noise-free rollout, shortfall 0, nor one
      // episode repeated, standard error 0 but checked below, passes).
      constexpr int trials = 20;
      double sum = 0, sum_sq = 0;
      for (std::uint64_t trial = 0; trial < trials; ++trial) {
        miqd::Rng r2 = rng.split(trial + 1);
        miqd::test::ConstantPolicy optimum = optimal_team(env, r2);
        const double trial_best = env.optimal_return(p.episode_length);
        const auto noisy = miqd::env::evaluate(optimum, env, r2, {.action_noise = 0.05});
        CHECK(noisy.fitness <= trial_best + 1e-9);
        const double shortfall = trial_best - noisy.fitness;
        sum += shortfall;
        sum_sq += shortfall * shortfall;
        miqd::Rng noise = rng.split(trials + trial + 1);
        auto linear = miqd::test::LinearPolicy::random({5, 5}, {2, 2}, noise, 2.0);
        miqd::Rng r3(miqd::test::seed(), s);
        CHECK(miqd::env::evaluate(linear, env, r3).fitness <= best + 1e-9);
      }
      const double mean = sum / trials;
      const double sd = std::sqrt((sum_sq - trials * mean * mean) / (trials - 1));
      CHECK(sd > 0);
      CHECK(mean > 4.0 * sd / std::sqrt(trials));
    }
  }
}
