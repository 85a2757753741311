// MATD3 end to end on env::CoopPoint: rollouts fill the replay buffer, the greedy team
// trains on it, and its return approaches the task's closed-form optimum.
#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include <span>
#include <vector>

#include "support/seed.hpp"

namespace {

namespace rl = miqd::rl;
using miqd::MatrixX;
using miqd::VectorX;

double rollout(const miqd::nn::TeamLayout& layout, std::span<const float> team,
               miqd::env::CoopPoint& env, miqd::Rng& rng, double noise,
               rl::ReplayBuffer<float>* buffer) {
  miqd::nn::TeamPolicy<float> policy(layout, team);
  const auto r = miqd::env::evaluate(policy, env, rng,
                                     {.action_noise = noise, .record_transitions = buffer != nullptr});
  REQUIRE(r.valid);
  if (buffer != nullptr) buffer->add_episode(r.transitions, MatrixX<float>(), VectorX<float>());
  return r.fitness;
}

}  // namespace

TEST_SUITE("slow") {
  TEST_CASE("Matd3: the greedy team nears the CoopPoint optimum from rollouts alone") {
    miqd::Rng rng(miqd::test::seed());
    miqd::env::CoopPoint env({.num_agents = 2, .episode_length = 20});
    const double optimum = env.optimal_return(20);  // 0.9: each agent moves at speed 0.5
    const auto layout = miqd::nn::TeamLayout::actors({3, 3}, {1, 1}, {32, 32});
    rl::ReplayBuffer<float> buffer({.state_size = env.state_size(),
                                    .observation_size = 6,
                                    .action_size = 2,
                                    .feature_size = env.feature_size()},
                                   100000);
    // Random teams explore first, as PGA-ME's initial population does.
    double random_return = 0;
    for (int e = 0; e < 100; ++e) {
      std::vector<float> team(layout.num_parameters());
      miqd::nn::init_team_uniform_fan_in(layout, std::span<float>(team), rng);
      random_return += rollout(layout, team, env, rng, 0.3, &buffer) / 100;
    }
    rl::Matd3Params p;
    p.critic.hidden_sizes = {64, 64};
    p.batch_size = 128;
    p.critic.gamma = 0.95;
    rl::Matd3<float> td3(env.state_size(), layout, p, rng);
    for (int it = 0; it < 30; ++it) {
      td3.train(buffer, 200, rng);
      for (int e = 0; e < 10; ++e) rollout(layout, td3.actor().parameters(), env, rng, 0.2, &buffer);
    }
    double greedy = 0;
    for (int e = 0; e < 10; ++e) greedy += rollout(layout, td3.actor().parameters(), env, rng, 0.0, nullptr) / 10;
    MESSAGE("CoopPoint return: random teams " << random_return << ", greedy MATD3 team " << greedy
            << ", optimum " << optimum);
    CHECK(greedy > 0.6 * optimum);
    CHECK(greedy > random_return + 0.5 * optimum);
  }
}
