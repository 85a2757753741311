// TeamLayout offsets and TeamPolicy against independently built per-agent networks.
#include <doctest/doctest.h>

#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/team.hpp>

#include "support/seed.hpp"

using miqd::nn::Activation;
using miqd::nn::Mlp;
using miqd::nn::TeamLayout;
using miqd::nn::TeamPolicy;

static_assert(miqd::env::JointPolicy<TeamPolicy<float>>);
static_assert(miqd::env::JointPolicy<TeamPolicy<double>>);

TEST_CASE("TeamLayout: offsets and sizes of each agent's slice") {
  auto layout = TeamLayout::actors({4, 6, 2}, {1, 3, 2}, {5});
  // Agent sizes: 4-5-1: 25+6 = 31; 6-5-3: 35+18 = 53; 2-5-2: 15+12 = 27.
  CHECK(layout.num_agents() == 3);
  CHECK(layout.agent_size(0) == 31);
  CHECK(layout.agent_size(1) == 53);
  CHECK(layout.agent_size(2) == 27);
  CHECK(layout.num_parameters() == 111);
  CHECK(layout.agent_offset(1) == 31);
  CHECK(layout.agent_offset(2) == 84);
  CHECK(layout.agent_offsets() == std::vector<std::size_t>{0, 31, 84, 111});
  CHECK(layout.agent(1).to_string() == "6-5(relu)-3(tanh)");
  CHECK_THROWS_AS((void)layout.agent(3), miqd::DimensionError);
  CHECK_THROWS_AS(TeamLayout::actors({4, 6}, {1}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamLayout::actors({4, 0}, {1, 1}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamLayout(std::vector<miqd::nn::MlpLayout>{}), miqd::ConfigError);
  // Default actors: 64, 64 hidden, relu, tanh output.
  CHECK(TeamLayout::actors({17}, {6}).agent(0).to_string() == "17-64(relu)-64(relu)-6(tanh)");
  std::vector<float> team(111);
  CHECK(layout.agent_span(std::span<float>(team), 2).data() == team.data() + 84);
  CHECK_THROWS_AS((void)layout.agent_span(std::span<float>(team).first(10), 0),
                  miqd::DimensionError);
}

TEST_CASE("TeamPolicy matches per-agent Mlp outputs, and rebinds without copying") {
  auto layout = TeamLayout::actors({8, 5}, {3, 2}, {16, 16});
  miqd::Rng rng(miqd::test::seed());
  std::vector<float> team(layout.num_parameters()), team2(layout.num_parameters());
  miqd::nn::init_team_uniform_fan_in(layout, std::span<float>(team), rng);
  miqd::nn::init_team_uniform_fan_in(layout, std::span<float>(team2), rng);
  CHECK(team != team2);

  // Independent per-agent networks with copies of the slices.
  std::vector<Mlp<float>> nets;
  for (std::size_t i = 0; i < 2; ++i) {
    nets.emplace_back(layout.agent(i));
    nets.back().set_parameters(std::span<const float>(team).subspan(layout.agent_offset(i),
                                                                    layout.agent_size(i)));
  }
  TeamPolicy<float> policy(layout, std::span<const float>(team));
  for (int trial = 0; trial < 5; ++trial) {
    for (std::size_t i = 0; i < 2; ++i) {
      const auto n_in = static_cast<Eigen::Index>(layout.agent(i).input_size());
      const auto n_out = static_cast<Eigen::Index>(layout.agent(i).output_size());
      Eigen::VectorXf obs(n_in), expected(n_out);
      for (Eigen::Index k = 0; k < n_in; ++k) obs(k) = static_cast<float>(rng.uniform(-2, 2));
      nets[i].forward(obs, expected);
      std::vector<float> action(static_cast<std::size_t>(n_out));
      policy.act(i, std::span<const float>(obs.data(), static_cast<std::size_t>(n_in)),
                 std::span<float>(action));
      for (Eigen::Index k = 0; k < n_out; ++k) {
        CHECK(action[static_cast<std::size_t>(k)] == expected(k));
      }
    }
  }
  // Writing into the team vector changes the policy (a view, not a copy).
  std::vector<float> obs(8, 0.5f), a(3), b(3);
  policy.act(0, obs, a);
  team[layout.agent_offset(1) - 1] += 1.0f;  // agent 0's last output bias
  policy.act(0, obs, b);
  CHECK(b[2] != a[2]);
  CHECK(b[0] == a[0]);

  policy.rebind(std::span<const float>(team2));
  TeamPolicy<float> fresh(layout, std::span<const float>(team2));
  fresh.act(0, obs, a);
  policy.act(0, obs, b);
  CHECK(a == b);

  // A double-precision team gives the same actions to float precision.
  std::vector<double> team_d(team2.begin(), team2.end());
  TeamPolicy<double> policy_d(layout, std::span<const double>(team_d));
  policy_d.act(0, obs, b);
  for (std::size_t k = 0; k < 3; ++k) CHECK(b[k] == doctest::Approx(a[k]).epsilon(1e-5));

  CHECK_THROWS_AS(policy.act(2, obs, a), miqd::DimensionError);
  CHECK_THROWS_AS(policy.act(1, obs, a), miqd::DimensionError);  // agent 1 has 5 inputs
  CHECK_THROWS_AS(policy.rebind(std::span<const float>(team2).first(5)), miqd::DimensionError);
  CHECK_THROWS_AS(TeamPolicy<float>(layout, std::span<const float>(team).first(5)),
                  miqd::DimensionError);
}
