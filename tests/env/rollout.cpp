#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>

#include <cmath>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "env/test_policies.hpp"
#include "support/seed.hpp"

using miqd::env::CoopPoint;
using miqd::env::CoopPointParams;
using miqd::env::evaluate;
using miqd::env::RolloutOptions;

namespace {

std::vector<float> to_vector(std::span<const float> s) { return {s.begin(), s.end()}; }

void check_column(std::span<const float> got, const std::vector<float>& expected) {
  REQUIRE(got.size() == expected.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    CHECK(got[k] == doctest::Approx(expected[k]).epsilon(1e-6));
  }
}

// Two agents, one coordinate each, x(0) = 0, s = 0.25 (exact in binary), goal 0.5.
CoopPointParams hand_params(std::size_t length, double bound) {
  CoopPointParams p;
  p.reset_noise = 0.0;
  p.step_size = 0.25;
  p.episode_length = length;
  p.bound = bound;
  return p;
}

// Wraps CoopPoint and injects a fault from step `fault_step` on.
struct FaultyEnv {
  enum class Mode { nan_observation, invalid_step, nan_reward, nan_feature };
  CoopPoint inner;
  Mode mode = Mode::nan_observation;
  std::size_t fault_step = 0;  // the fault appears in the result of this step (0-based)
  std::size_t t = 0;
  std::vector<float> nan_buffer = std::vector<float>(8, std::numeric_limits<float>::quiet_NaN());

  std::size_t num_agents() const { return inner.num_agents(); }
  std::size_t observation_size(std::size_t i) const { return inner.observation_size(i); }
  std::size_t action_size(std::size_t i) const { return inner.action_size(i); }
  std::size_t state_size() const { return inner.state_size(); }
  std::size_t feature_size() const { return inner.feature_size(); }
  std::size_t max_episode_steps() const { return inner.max_episode_steps(); }
  void reset(miqd::Rng& rng) {
    inner.reset(rng);
    t = 0;
  }
  miqd::env::StepResult step(std::span<const float> u) {
    auto r = inner.step(u);
    ++t;
    if (t > fault_step && mode == Mode::invalid_step) {
      r.valid = false;
      r.problem = "simulated divergence";
    }
    if (t > fault_step && mode == Mode::nan_reward) r.reward = std::nan("");
    return r;
  }
  bool faulty(Mode m) const { return mode == m && t > fault_step; }
  std::span<const float> observation(std::size_t i) const {
    if (i == 1 && faulty(Mode::nan_observation)) {
      return std::span<const float>(nan_buffer).first(inner.observation_size(i));
    }
    return inner.observation(i);
  }
  std::span<const float> state() const { return inner.state(); }
  std::span<const float> features() const {
    if (faulty(Mode::nan_feature)) return std::span<const float>(nan_buffer).first(2);
    return inner.features();
  }
};
static_assert(miqd::env::Environment<FaultyEnv>);

}  // namespace

TEST_CASE("evaluate: hand-worked 3-step episode, truncated") {
  CoopPoint env(hand_params(3, 1.0));
  miqd::test::ConstantPolicy team;
  team.actions = {{1.0f}, {-0.5f}};
  miqd::Rng rng(11);
  const auto r = evaluate(team, env, rng, {.record_transitions = true});
  REQUIRE(r.valid);
  CHECK(r.problem.empty());
  CHECK(r.steps == 3);
  CHECK_FALSE(r.terminated);

  // x(t) = (0.25 t, -0.125 t), v = (0.25, -0.125), time fraction t / 3.
  // r_1 = r_2 = 0.25 - 0.125 - 0.01 (1 + 0.25) = 0.1125; r_3 = -0.25 - 0.125 - 0.0125.
  CHECK(r.fitness == doctest::Approx(0.1125 + 0.1125 - 0.3875).epsilon(1e-12));
  // phi = (x + 1) / 2: (0.625, 0.4375), (0.75, 0.375), (0.875, 0.3125); mean (0.75, 0.375).
  REQUIRE(r.descriptor.size() == 2);
  CHECK(r.descriptor[0] == doctest::Approx(0.75f));
  CHECK(r.descriptor[1] == doctest::Approx(0.375f));

  const auto& tr = r.transitions;
  CHECK(tr.steps == 3);
  CHECK(tr.num_agents() == 2);
  CHECK(tr.state_size == 5);
  CHECK(tr.observation_size == 6);
  CHECK(tr.action_size == 2);
  CHECK(tr.feature_size == 2);
  CHECK(tr.observation_offset(1) == 3);
  CHECK(tr.action_offset(1) == 1);
  CHECK(tr.states.size() == 15);
  CHECK(tr.observations.size() == 18);
  CHECK(tr.actions.size() == 6);
  CHECK(tr.rewards.size() == 3);
  CHECK(tr.next_states.size() == 15);
  CHECK(tr.next_observations.size() == 18);
  CHECK(tr.dones.size() == 3);
  CHECK(tr.features.size() == 6);

  const float third = 1.0f / 3.0f;
  check_column(tr.state(0), {0, 0, 0, 0, 0});
  check_column(tr.state(1), {0.25f, -0.125f, 0.25f, -0.125f, third});
  check_column(tr.state(2), {0.5f, -0.25f, 0.25f, -0.125f, 2 * third});
  check_column(tr.next_state(2), {0.75f, -0.375f, 0.25f, -0.125f, 1.0f});
  // Raw layout: column t of states starts at t * state_size.
  CHECK(tr.states[5 * 2 + 1] == doctest::Approx(-0.25f));
  check_column(tr.observation(0), {0, 0, 0, 0, 0, 0});
  check_column(tr.next_observation(0), {0.25f, 0.25f, third, -0.125f, -0.125f, third});
  check_column(tr.observation(2), {0.5f, 0.25f, 2 * third, -0.25f, -0.125f, 2 * third});
  for (std::size_t t = 0; t < 3; ++t) {
    check_column(tr.action(t), {1.0f, -0.5f});
    CHECK(tr.dones[t] == 0.0f);
  }
  CHECK(tr.rewards[0] == doctest::Approx(0.1125f));
  CHECK(tr.rewards[2] == doctest::Approx(-0.3875f));
  check_column(tr.feature(0), {0.625f, 0.4375f});
  check_column(tr.feature(2), {0.875f, 0.3125f});
  for (std::size_t t = 0; t + 1 < 3; ++t) {
    CHECK(to_vector(tr.next_state(t)) == to_vector(tr.state(t + 1)));
    CHECK(to_vector(tr.next_observation(t)) == to_vector(tr.observation(t + 1)));
  }
  CHECK_THROWS_AS(static_cast<void>(tr.state(3)), miqd::DimensionError);
}

TEST_CASE("evaluate: a true terminal ends the episode and sets done only there") {
  CoopPoint env(hand_params(10, 0.6));  // x0 = 0.75 > 0.6 at step 3
  miqd::test::ConstantPolicy team;
  team.actions = {{1.0f}, {-0.5f}};
  miqd::Rng rng(12);
  const auto r = evaluate(team, env, rng, {.record_transitions = true});
  REQUIRE(r.valid);
  CHECK(r.terminated);
  CHECK(r.steps == 3);
  CHECK(r.transitions.steps == 3);
  CHECK(to_vector(r.transitions.dones) == std::vector<float>{0.0f, 0.0f, 1.0f});
  CHECK(r.transitions.feature(2)[0] == 1.0f);  // (0.75 + 0.6) / 1.2 clamped to 1
  // The descriptor averages over the 3 steps taken.
  const float mean0 = (r.transitions.feature(0)[0] + r.transitions.feature(1)[0] + 1.0f) / 3;
  CHECK(r.descriptor[0] == doctest::Approx(mean0));
}

TEST_CASE("evaluate: descriptor is the mean of the logged phi; fitness the sum of rewards") {
  CoopPoint env({.num_agents = 3, .dims_per_agent = 2, .reset_noise = 0.2,
                 .terminate_outside = false});
  miqd::Rng prng(miqd::test::seed());
  for (int trial = 0; trial < 10; ++trial) {
    auto team = miqd::test::LinearPolicy::random({5, 5, 5}, {2, 2, 2}, prng, 1.5);
    miqd::Rng rng = prng.split(static_cast<std::uint64_t>(trial));
    const auto r = evaluate(team, env, rng, {.record_transitions = true});
    REQUIRE(r.valid);
    REQUIRE(r.steps == 50);
    const auto& tr = r.transitions;
    double reward_sum = 0;
    for (float x : tr.rewards) reward_sum += x;
    CHECK(r.fitness == doctest::Approx(reward_sum).epsilon(1e-5));
    for (std::size_t k = 0; k < tr.feature_size; ++k) {
      double sum = 0;
      for (std::size_t t = 0; t < tr.steps; ++t) sum += tr.feature(t)[k];
      CHECK(r.descriptor[k] == static_cast<float>(sum / 50.0));
      CHECK(r.descriptor[k] >= 0.0f);
      CHECK(r.descriptor[k] <= 1.0f);
    }
    for (std::size_t t = 0; t + 1 < tr.steps; ++t) {
      CHECK(to_vector(tr.next_state(t)) == to_vector(tr.state(t + 1)));
    }
    for (float d : tr.dones) CHECK(d == 0.0f);
  }
}

TEST_CASE("evaluate: different teams spread their descriptors across the unit square") {
  CoopPoint env;  // default 2-agent task, 2-D position descriptor
  miqd::Rng prng(miqd::test::seed());
  bool quadrant[2][2] = {};
  for (int trial = 0; trial < 200; ++trial) {
    auto team = miqd::test::LinearPolicy::random({3, 3}, {1, 1}, prng, 1.0);
    miqd::Rng rng = prng.split(static_cast<std::uint64_t>(trial));
    const auto r = evaluate(team, env, rng);
    REQUIRE(r.valid);
    quadrant[r.descriptor[0] > 0.5f][r.descriptor[1] > 0.5f] = true;
  }
  CHECK(quadrant[0][0]);
  CHECK(quadrant[0][1]);
  CHECK(quadrant[1][0]);
  CHECK(quadrant[1][1]);
}

TEST_CASE("evaluate: same stream, same result; noise is clipped and drawn from the stream") {
  CoopPoint env({.terminate_outside = false});
  miqd::test::ConstantPolicy team;
  team.actions = {{0.9f}, {-0.9f}};

  // Without noise only the reset draws from the stream.
  miqd::Rng a(21), b(21);
  evaluate(team, env, a);
  CoopPoint probe;
  probe.reset(b);
  CHECK(a == b);

  miqd::Rng c(22), d(22);
  const RolloutOptions noisy{.action_noise = 0.5, .record_transitions = true};
  const auto r1 = evaluate(team, env, c, noisy);
  const auto r2 = evaluate(team, env, d, noisy);
  CHECK(r1.fitness == r2.fitness);
  CHECK(r1.descriptor == r2.descriptor);
  CHECK(r1.transitions.actions == r2.transitions.actions);
  CHECK(r1.transitions.states == r2.transitions.states);

  bool clipped = false, moved = false;
  for (std::size_t t = 0; t < r1.transitions.steps; ++t) {
    const auto u = r1.transitions.action(t);
    for (float x : u) {
      CHECK(x >= -1.0f);
      CHECK(x <= 1.0f);
      clipped |= (x == 1.0f || x == -1.0f);
    }
    moved |= (u[0] != 0.9f);
  }
  CHECK(clipped);
  CHECK(moved);
}

TEST_CASE("evaluate: episode length option and bad options") {
  CoopPoint env;
  miqd::test::ConstantPolicy team;
  team.actions = {{0.1f}, {0.1f}};
  miqd::Rng rng(31);
  CHECK(evaluate(team, env, rng, {.episode_length = 7}).steps == 7);
  CHECK(evaluate(team, env, rng).steps == 50);
  CHECK_THROWS_AS(evaluate(team, env, rng, {.action_noise = -0.1}), miqd::ConfigError);
  CHECK_THROWS_AS(evaluate(team, env, rng, {.action_noise = std::nan("")}),
                  miqd::ConfigError);
}

TEST_CASE("evaluate: a non-finite action from the policy makes the episode invalid") {
  CoopPoint env;
  miqd::test::ConstantPolicy team;
  team.actions = {{0.1f}, {0.1f}};
  team.nan_agent = 1;
  team.nan_step = 2;  // agent 1's third call, step 2
  miqd::Rng rng(41);
  const auto r = evaluate(team, env, rng, {.record_transitions = true});
  CHECK_FALSE(r.valid);
  CHECK(r.problem.find("non-finite action") != std::string::npos);
  CHECK(r.problem.find("agent 1") != std::string::npos);
  CHECK(r.problem.find("step 2") != std::string::npos);
  CHECK(r.fitness == -std::numeric_limits<double>::infinity());
  CHECK(r.steps == 2);
  CHECK(r.transitions.steps == 2);
  CHECK(r.transitions.rewards.size() == 2);
  CHECK(r.descriptor.size() == 2);
}

TEST_CASE("evaluate: non-finite numbers from the environment make the episode invalid") {
  using Mode = FaultyEnv::Mode;
  const std::pair<Mode, const char*> cases[] = {
      {Mode::nan_observation, "non-finite observation of agent 1"},
      {Mode::invalid_step, "simulated divergence"},
      {Mode::nan_reward, "non-finite reward"},
      {Mode::nan_feature, "non-finite feature"},
  };
  for (const auto& [mode, message] : cases) {
    FaultyEnv env{CoopPoint{}, mode, 4};
    miqd::test::ConstantPolicy team;
    team.actions = {{0.1f}, {0.1f}};
    miqd::Rng rng(51);
    const auto r = evaluate(team, env, rng, {.record_transitions = true});
    CAPTURE(message);
    CHECK_FALSE(r.valid);
    CHECK(r.problem.find(message) != std::string::npos);
    CHECK(r.problem.find("step 4") != std::string::npos);
    CHECK(r.steps == 4);  // steps 0..3 completed cleanly
    CHECK(r.transitions.steps == 4);
    for (float x : r.transitions.next_observations) CHECK(std::isfinite(x));
  }
}

TEST_CASE("evaluate: a policy of the wrong action size is a DimensionError") {
  CoopPoint env;
  miqd::Rng rng(61);
  // Declares its sizes: checked before the episode.
  miqd::test::LinearPolicy declared({3, 3}, {2, 1});
  CHECK_THROWS_AS(evaluate(declared, env, rng), miqd::DimensionError);
  miqd::test::LinearPolicy wrong_obs({4, 3}, {1, 1});
  CHECK_THROWS_AS(evaluate(wrong_obs, env, rng), miqd::DimensionError);
  // Does not declare them: its own check on the span fires on the first step.
  miqd::test::ConstantPolicy undeclared;
  undeclared.actions = {{0.1f}, {0.1f, 0.2f}};
  CHECK_THROWS_AS(evaluate(undeclared, env, rng), miqd::DimensionError);
}
