// Hand-written JointPolicy models for the env and parallel tests: no dependency on miqd::nn.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>

namespace miqd::test {

// u_i = W_i o_i + b_i for every agent i (row-major W_i, act x obs). The rollout clips.
struct LinearPolicy {
  std::vector<std::size_t> obs_sizes;
  std::vector<std::size_t> act_sizes;
  std::vector<std::vector<float>> weights;  // per agent, act x obs, row-major
  std::vector<std::vector<float>> biases;   // per agent, act

  LinearPolicy(std::vector<std::size_t> obs, std::vector<std::size_t> act)
      : obs_sizes(std::move(obs)), act_sizes(std::move(act)) {
    for (std::size_t i = 0; i < obs_sizes.size(); ++i) {
      weights.emplace_back(obs_sizes[i] * act_sizes[i], 0.0f);
      biases.emplace_back(act_sizes[i], 0.0f);
    }
  }

  // Parameters drawn uniformly from [-scale, scale].
  static LinearPolicy random(std::vector<std::size_t> obs, std::vector<std::size_t> act,
                             Rng& rng, double scale) {
    LinearPolicy p(std::move(obs), std::move(act));
    for (auto& w : p.weights)
      for (float& x : w) x = static_cast<float>(rng.uniform(-scale, scale));
    for (auto& b : p.biases)
      for (float& x : b) x = static_cast<float>(rng.uniform(-scale, scale));
    return p;
  }

  std::size_t action_size(std::size_t i) const { return act_sizes.at(i); }
  std::size_t observation_size(std::size_t i) const { return obs_sizes.at(i); }

  void act(std::size_t i, std::span<const float> obs, std::span<float> action) const {
    miqd::detail::check_size("LinearPolicy observation", obs.size(), obs_sizes.at(i));
    miqd::detail::check_size("LinearPolicy action", action.size(), act_sizes.at(i));
    const auto& w = weights[i];
    for (std::size_t r = 0; r < action.size(); ++r) {
      float v = biases[i][r];
      for (std::size_t c = 0; c < obs.size(); ++c) v += w[r * obs.size() + c] * obs[c];
      action[r] = v;
    }
  }
};

// Writes a fixed action per agent component, whatever it observes; optionally a NaN for
// agent `nan_agent` from step `nan_step` on (counted by the number of calls of that agent).
struct ConstantPolicy {
  std::vector<std::vector<float>> actions;  // per agent
  std::size_t nan_agent = std::numeric_limits<std::size_t>::max();
  std::size_t nan_step = std::numeric_limits<std::size_t>::max();
  std::size_t calls = 0;

  void act(std::size_t i, std::span<const float>, std::span<float> action) {
    miqd::detail::check_size("ConstantPolicy action", action.size(), actions.at(i).size());
    for (std::size_t k = 0; k < action.size(); ++k) action[k] = actions[i][k];
    if (i == nan_agent) {
      if (calls >= nan_step) action[0] = std::numeric_limits<float>::quiet_NaN();
      ++calls;
    }
  }
};

static_assert(env::JointPolicy<LinearPolicy>);
static_assert(env::JointPolicy<ConstantPolicy>);

}  // namespace miqd::test
