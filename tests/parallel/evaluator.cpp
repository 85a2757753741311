#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>

#include <cstring>
#include <vector>

#include "env/test_policies.hpp"
#include "support/seed.hpp"

using miqd::env::CoopPoint;
using miqd::env::EpisodeResult;
using miqd::parallel::Evaluator;

namespace {

// A batch of random linear teams for the default 2-agent CoopPoint.
std::vector<miqd::test::LinearPolicy> make_teams(std::size_t n, std::uint64_t seed) {
  miqd::Rng rng(seed);
  std::vector<miqd::test::LinearPolicy> teams;
  for (std::size_t i = 0; i < n; ++i)
    teams.push_back(miqd::test::LinearPolicy::random({3, 3}, {1, 1}, rng, 2.0));
  return teams;
}

// Bitwise equality of doubles (== would also accept -0.0 for 0.0).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_identical(const EpisodeResult& a, const EpisodeResult& b) {
  CHECK(same_bits(a.fitness, b.fitness));
  CHECK(a.descriptor == b.descriptor);
  CHECK(a.valid == b.valid);
  CHECK(a.problem == b.problem);
  CHECK(a.steps == b.steps);
  CHECK(a.terminated == b.terminated);
  const auto& x = a.transitions;
  const auto& y = b.transitions;
  CHECK(x.steps == y.steps);
  CHECK(x.states == y.states);
  CHECK(x.observations == y.observations);
  CHECK(x.actions == y.actions);
  CHECK(x.rewards == y.rewards);
  CHECK(x.next_states == y.next_states);
  CHECK(x.next_observations == y.next_observations);
  CHECK(x.dones == y.dones);
  CHECK(x.features == y.features);
}

}  // namespace

TEST_CASE("Evaluator: bit-identical for 1, 2 and 8 threads and equal to serial evaluate") {
  // Noise, terminations (random teams often leave the box) and recorded transitions.
  const CoopPoint prototype({.reset_noise = 0.2});
  const std::size_t batch = 13;
  auto teams = make_teams(batch, miqd::test::seed());
  const miqd::Rng root(miqd::test::seed(), 7);
  const miqd::env::RolloutOptions options{.action_noise = 0.2, .record_transitions = true};
  auto make_policy = [&](std::size_t i) -> miqd::test::LinearPolicy& { return teams[i]; };

  std::vector<EpisodeResult> serial;
  CoopPoint env = prototype;
  bool some_terminated = false, some_truncated = false;
  for (std::size_t i = 0; i < batch; ++i) {
    miqd::Rng rng = root.split(i);
    serial.push_back(miqd::env::evaluate(teams[i], env, rng, options));
    some_terminated |= serial.back().terminated;
    some_truncated |= !serial.back().terminated;
  }
  CHECK(some_terminated);
  CHECK(some_truncated);

  for (std::size_t threads : {1, 2, 8}) {
    CAPTURE(threads);
    Evaluator<CoopPoint> evaluator(prototype, threads);
    CHECK(evaluator.num_threads() == threads);
    // Twice: the worker environments' previous episodes must not leak into the next.
    for (int repeat = 0; repeat < 2; ++repeat) {
      const auto results = evaluator.evaluate(batch, make_policy, root, options);
      REQUIRE(results.size() == batch);
      for (std::size_t i = 0; i < batch; ++i) check_identical(results[i], serial[i]);
    }
  }
}

TEST_CASE("Evaluator: explicit per-team streams, shared pool, policies built per team") {
  const CoopPoint prototype;
  const std::size_t batch = 9;
  auto teams = make_teams(batch, miqd::test::seed() + 1);
  std::vector<miqd::Rng> rngs;
  for (std::size_t i = 0; i < batch; ++i) rngs.emplace_back(miqd::test::seed(), 100 + i);
  const std::vector<miqd::Rng> before = rngs;

  miqd::parallel::ThreadPool pool(3);
  Evaluator<CoopPoint> evaluator(prototype, pool);
  CHECK(evaluator.num_threads() == 3);
  // make_policy returns by value: a fresh copy per team.
  const auto results = evaluator.evaluate(
      batch, [&](std::size_t i) { return teams[i]; }, std::span<const miqd::Rng>(rngs),
      {.action_noise = 0.1});
  CHECK(rngs == before);  // the caller's streams are copied, not advanced
  CoopPoint env = prototype;
  for (std::size_t i = 0; i < batch; ++i) {
    miqd::Rng rng = rngs[i];
    const auto expected = miqd::env::evaluate(teams[i], env, rng, {.action_noise = 0.1});
    check_identical(results[i], expected);
  }
  CHECK_THROWS_AS(evaluator.evaluate(batch + 1, [&](std::size_t i) { return teams[i % batch]; },
                                     std::span<const miqd::Rng>(rngs)),
                  miqd::DimensionError);
}

TEST_CASE("Evaluator: an invalid team is reported in its slot, the others are unaffected") {
  const CoopPoint prototype;
  Evaluator<CoopPoint> evaluator(prototype, 2);
  std::vector<miqd::test::ConstantPolicy> teams(5);
  for (auto& t : teams) t.actions = {{0.3f}, {0.2f}};
  teams[3].nan_agent = 0;
  teams[3].nan_step = 10;
  const miqd::Rng root(3);
  const auto results =
      evaluator.evaluate(5, [&](std::size_t i) { return teams[i]; }, root);
  for (std::size_t i = 0; i < 5; ++i) {
    CAPTURE(i);
    CHECK(results[i].valid == (i != 3));
  }
  CHECK(results[3].problem.find("step 10") != std::string::npos);
  // Each valid slot holds exactly what its team gives alone with its own stream.
  for (std::size_t i : {0u, 1u, 2u, 4u}) {
    CoopPoint env = prototype;
    miqd::Rng rng = root.split(i);
    auto team = teams[i];
    const auto alone = miqd::env::evaluate(team, env, rng);
    CHECK(results[i].fitness == alone.fitness);
    CHECK(results[i].descriptor == alone.descriptor);
  }

  // A team of the wrong shape throws DimensionError to the caller.
  auto bad = make_teams(4, 5);
  bad[2] = miqd::test::LinearPolicy({3, 3}, {2, 1});
  CHECK_THROWS_AS(evaluator.evaluate(4, [&](std::size_t i) { return bad[i]; }, root),
                  miqd::DimensionError);
}

TEST_CASE("Evaluator: thousands of episodes of the cheap task fit in a unit test") {
  const CoopPoint prototype;
  Evaluator<CoopPoint> evaluator(prototype, 2);
  auto teams = make_teams(64, 9);
  miqd::Rng root(11);
  double best = -1e300;
  for (int batch = 0; batch < 40; ++batch) {  // 2560 episodes of 50 steps
    const auto results =
        evaluator.evaluate(teams.size(), [&](std::size_t i) { return teams[i]; },
                           root.split(static_cast<std::uint64_t>(batch)));
    for (const auto& r : results) {
      REQUIRE(r.valid);
      best = std::max(best, r.fitness);
    }
  }
  // No team beats the closed-form optimum from the farthest start the reset noise allows
  // (x(0) = -0.05 in both coordinates; the optimum grows with the distance to the goal).
  CoopPoint farthest({.start = -0.05, .reset_noise = 0.0});
  CHECK(best < farthest.optimal_return(farthest.max_episode_steps()));
  CHECK(best > 0.0);  // and some random team does make progress
}
