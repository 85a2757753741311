// Semantic checks of the miqd::env::Environment concept that the compiler cannot make.
// Any environment's tests can run them:
//   #include "env/conformance.hpp"
//   miqd::test::check_environment_conformance(MyEnv(...), miqd::test::seed());
#pragma once

#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>

namespace miqd::test {

namespace conformance_detail {

inline std::vector<float> copy(std::span<const float> s) { return {s.begin(), s.end()}; }

// Everything an environment exposes after reset or step, for comparisons.
template <env::Environment E>
std::vector<float> snapshot(const E& e) {
  std::vector<float> all = copy(e.state());
  for (std::size_t i = 0; i < e.num_agents(); ++i) {
    const auto o = e.observation(i);
    all.insert(all.end(), o.begin(), o.end());
  }
  const auto f = e.features();
  all.insert(all.end(), f.begin(), f.end());
  return all;
}

template <env::Environment E>
std::size_t joint_action_size(const E& e) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < e.num_agents(); ++i) n += e.action_size(i);
  return n;
}

// Spans have the advertised sizes and hold finite values; features are in [0, 1].
template <env::Environment E>
void check_outputs(const E& e) {
  REQUIRE(e.state().size() == e.state_size());
  REQUIRE(e.features().size() == e.feature_size());
  for (std::size_t i = 0; i < e.num_agents(); ++i) {
    REQUIRE(e.observation(i).size() == e.observation_size(i));
    for (float x : e.observation(i)) CHECK(std::isfinite(x));
  }
  for (float x : e.state()) CHECK(std::isfinite(x));
  for (float x : e.features()) {
    CHECK(x >= 0.0f);
    CHECK(x <= 1.0f);
  }
}

}  // namespace conformance_detail

// Runs `steps` random steps (actions uniform in [-1, 1]) from several resets and checks
// the semantics listed in the Environment concept's documentation.
template <env::Environment E>
void check_environment_conformance(const E& prototype, std::uint64_t seed,
                                   std::size_t steps = 20) {
  namespace cd = conformance_detail;
  REQUIRE(prototype.num_agents() >= 1);
  REQUIRE(prototype.max_episode_steps() >= 1);
  const std::size_t m = cd::joint_action_size(prototype);
  REQUIRE(m >= 1);

  // Equal stream states give equal initial states, and consume the stream alike.
  E a = prototype;
  E b = prototype;
  Rng ra(seed, 1), rb(seed, 1);
  a.reset(ra);
  b.reset(rb);
  CHECK(ra == rb);
  CHECK(cd::snapshot(a) == cd::snapshot(b));
  cd::check_outputs(a);

  // Equal action sequences replay identically; copies are independent.
  Rng actions(seed, 2);
  std::vector<float> u(m);
  for (std::size_t t = 0; t < steps; ++t) {
    for (float& x : u) x = static_cast<float>(actions.uniform(-1.0, 1.0));
    const std::vector<float> before = cd::snapshot(b);
    E c = a;  // a copy taken mid-episode
    const env::StepResult sa = a.step(u);
    CHECK(sa.valid);
    CHECK(sa.problem.empty());
    CHECK(std::isfinite(sa.reward));
    const env::StepResult sb = b.step(u);
    CHECK(sa.reward == sb.reward);
    CHECK(sa.terminated == sb.terminated);
    CHECK(cd::snapshot(a) == cd::snapshot(b));
    CHECK(cd::snapshot(c) == before);  // stepping `a` did not move its copy
    cd::check_outputs(a);
    if (sa.terminated) {
      a.reset(ra);
      b.reset(rb);
    }
  }

  // A reset after an episode depends on the stream only, not on what ran before.
  E fresh = prototype;
  Rng r1(seed, 3), r2(seed, 3);
  a.reset(r1);
  fresh.reset(r2);
  CHECK(cd::snapshot(a) == cd::snapshot(fresh));

  // A joint action of the wrong size is a DimensionError.
  std::vector<float> longer(m + 1, 0.0f), shorter(m - 1, 0.0f);
  CHECK_THROWS_AS(a.step(longer), DimensionError);
  CHECK_THROWS_AS(a.step(shorter), DimensionError);

  // A non-finite action is reported, with a reason.
  std::vector<float> bad(m, 0.0f);
  bad[m - 1] = std::numeric_limits<float>::quiet_NaN();
  const env::StepResult sbad = a.step(bad);
  CHECK_FALSE(sbad.valid);
  CHECK_FALSE(sbad.problem.empty());
}

}  // namespace miqd::test
