// The replay-buffer layout of an environment's transitions (shared by gradient emitters).
#pragma once

#include <cstddef>

#include <miqd/rl/replay_buffer.hpp>

namespace miqd::algorithm::detail {

// Sizes of the environment's global state, all agents' observations and actions (agents
// concatenated, as env::Transitions stores them), its per-step features, and the
// per-step descriptor conditioning a critic (0 when the critic takes none).
template <class Env>
rl::ReplayBufferLayout buffer_layout(const Env& env, std::size_t fragment_descriptor_size) {
  rl::ReplayBufferLayout layout;
  layout.state_size = env.state_size();
  for (std::size_t i = 0; i < env.num_agents(); ++i) {
    layout.observation_size += env.observation_size(i);
    layout.action_size += env.action_size(i);
  }
  layout.feature_size = env.feature_size();
  layout.fragment_descriptor_size = fragment_descriptor_size;
  return layout;
}

}  // namespace miqd::algorithm::detail
