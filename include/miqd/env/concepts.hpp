/**
 * @file
 * @brief The Environment and JointPolicy concepts: what every algorithm in miqd runs on.
 *
 * Cheap to include: no Eigen, no MuJoCo.
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <span>
#include <string>

#include <miqd/core/rng.hpp>

namespace miqd::env {

/**
 * @brief What one control step of a multi-agent environment reports.
 *
 * `terminated` is a true terminal state (e.g. the robot fell): the critic does not bootstrap
 * through it. Reaching the episode length is a truncation handled by the rollout, not here.
 * `valid == false` means a non-finite number appeared (in the action, the observation or the
 * physics); `problem` then says what and where, and the episode must be discarded.
 */
struct StepResult {
  double reward = 0.0;      ///< shared team reward of this step
  bool terminated = false;  ///< true terminal state: no bootstrapping past it
  bool valid = true;        ///< false when NaN/inf appeared; see `problem`
  std::string problem;      ///< empty when valid; otherwise what went wrong
};

/**
 * @brief A cooperative multi-agent environment with a per-step descriptor feature.
 *
 * @tparam E the type to check.
 *
 * For `E& e`, `const E& ce`, `miqd::Rng& rng`, `std::span<const float> u` and an agent
 * index `i`, these expressions are valid:
 *
 * @code{.cpp}
 * ce.num_agents()          // -> std::size_t, n >= 1
 * ce.observation_size(i)   // -> std::size_t, size of agent i's local observation
 * ce.action_size(i)        // -> std::size_t, size of agent i's action
 * ce.state_size()          // -> std::size_t, size of the global state (centralised critic)
 * ce.feature_size()        // -> std::size_t, size of the per-step feature phi(s_t)
 * ce.max_episode_steps()   // -> std::size_t, the episode length (truncation)
 * e.reset(rng)             // starts an episode; randomness only from rng
 * e.step(u)                // -> StepResult; u = agents' actions concatenated in agent order
 * ce.observation(i)        // -> std::span<const float>, agent i's current observation
 * ce.state()               // -> std::span<const float>, current global state
 * ce.features()            // -> std::span<const float>, phi of the last step
 * @endcode
 *
 * Semantics (checked by the environment tests, not by the compiler):
 * - actions are in [-1, 1] per component; `step` throws miqd::DimensionError when
 *   `u.size()` differs from the sum of the action sizes;
 * - the spans returned by observation(), state() and features() stay valid until the next
 *   call to reset() or step(), and their sizes match the size queries;
 * - `reset(rng)` with equal stream states gives equal initial states;
 * - features() after reset() is phi of the initial state; each component is in the task's
 *   descriptor box, [0, 1] unless it declares another (for feet contacts: 1 when the foot
 *   touches the ground), so that the episode descriptor, their mean over the episode
 *   (paper eq. 15), lies in that box;
 * - a copy is an independent environment (it may share immutable data such as a
 *   compiled physics model): each worker thread steps its own copy.
 *
 * Optional declarations (env/task_facts.hpp), which the archive and the loop take unless
 * told otherwise: `ce.descriptor_lower()` and `ce.descriptor_upper()` (std::vector<double>
 * of feature_size() values: the descriptor box, env::descriptor_box) and
 * `ce.lowest_step_reward()` (double: the QD-score's offset per step, env::fitness_offset).
 *
 * @see env::StepResult, env::JointPolicy, env::descriptor_box, env::lowest_step_reward
 */
template <class E>
concept Environment =
    std::copy_constructible<E> &&
    requires(E& e, const E& ce, Rng& rng, std::span<const float> u, std::size_t i) {
      { ce.num_agents() } -> std::convertible_to<std::size_t>;
      { ce.observation_size(i) } -> std::convertible_to<std::size_t>;
      { ce.action_size(i) } -> std::convertible_to<std::size_t>;
      { ce.state_size() } -> std::convertible_to<std::size_t>;
      { ce.feature_size() } -> std::convertible_to<std::size_t>;
      { ce.max_episode_steps() } -> std::convertible_to<std::size_t>;
      e.reset(rng);
      { e.step(u) } -> std::same_as<StepResult>;
      { ce.observation(i) } -> std::convertible_to<std::span<const float>>;
      { ce.state() } -> std::convertible_to<std::span<const float>>;
      { ce.features() } -> std::convertible_to<std::span<const float>>;
    };

/**
 * @brief Decentralised team policy: agent i maps its own observation to its own action.
 *
 * @tparam P the type to check.
 *
 * @code{.cpp}
 * p.act(i, obs, action)   // writes agent i's action (size action_size(i)) from obs
 * @endcode
 *
 * `act` must not allocate per call in the shipped policies (it runs once per agent and
 * step of every rollout) and must be deterministic: exploration noise is added by the
 * rollout, not by the policy.
 */
template <class P>
concept JointPolicy =
    requires(P& p, std::size_t i, std::span<const float> obs, std::span<float> action) {
      p.act(i, obs, action);
    };

}  // namespace miqd::env
