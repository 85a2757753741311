// MaMuJoCo under the library's rollout (env::evaluate) with a team of actors. (That step
// and reset allocate nothing is checked in tests/allocations/.)
#include <doctest/doctest.h>

#include <span>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>

#include "env/mujoco/support.hpp"
#include "support/seed.hpp"

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;

using miqd::test::random_team;
using miqd::test::Team;

TEST_CASE("env::evaluate on MaMuJoCo: return and feet-contact descriptor match a manual loop") {
  for (const char* name : {"halfcheetah-2x3", "walker2d-2x3", "ant-4x2"}) {
    CAPTURE(name);
    MaMuJoCo env = make_task(name);
    const Team team = random_team(env, 3);
    miqd::nn::TeamPolicy<float> policy(team.layout, std::span<const float>(team.params));
    miqd::env::RolloutOptions options;
    options.episode_length = 60;
    miqd::Rng rng(miqd::test::seed());
    MaMuJoCo copy = env;
    const auto result = miqd::env::evaluate(policy, env, rng, options);
    REQUIRE(result.valid);
    // The same episode by hand: same reset stream, same actors.
    miqd::Rng rng2(miqd::test::seed());
    copy.reset(rng2);
    std::vector<float> u(miqd::test::total_actions(copy));
    double ret = 0.0;
    std::vector<double> contact(copy.feature_size(), 0.0);
    std::size_t steps = 0;
    bool terminated = false;
    while (steps < options.episode_length && !terminated) {
      std::size_t off = 0;
      for (std::size_t i = 0; i < copy.num_agents(); ++i) {
        policy.act(i, copy.observation(i),
                   std::span<float>(u).subspan(off, copy.action_size(i)));
        off += copy.action_size(i);
      }
      const auto r = copy.step(u);
      ret += r.reward;
      for (std::size_t f = 0; f < contact.size(); ++f) contact[f] += copy.features()[f];
      terminated = r.terminated;
      ++steps;
    }
    CHECK(result.steps == steps);
    CHECK(result.terminated == terminated);
    CHECK(result.fitness == doctest::Approx(ret).epsilon(1e-9));
    REQUIRE(result.descriptor.size() == contact.size());
    for (std::size_t f = 0; f < contact.size(); ++f) {
      CHECK(result.descriptor[f] ==
            doctest::Approx(contact[f] / static_cast<double>(steps)).epsilon(1e-6));
    }
  }
}
