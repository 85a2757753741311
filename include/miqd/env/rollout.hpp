/**
 * @file
 * @brief env::evaluate: one episode of a team in an environment, with its fitness,
 * descriptor (paper eq. 15) and, optionally, every transition for a replay buffer.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>

namespace miqd::env {

/// @brief How env::evaluate runs an episode.
struct RolloutOptions {
  /// Number of steps before truncation; 0 means env.max_episode_steps().
  std::size_t episode_length = 0;
  /// Standard deviation of the Gaussian noise added to every action component (drawn
  /// from the rollout's rng) before clipping to [-1, 1]; 0 gives the deterministic actor.
  double action_noise = 0.0;
  /// Whether EpisodeResult::transitions is filled (needed by replay buffers only).
  bool record_transitions = false;
};

/**
 * @brief The transitions of one episode, structure of arrays, one column per step.
 *
 * Every array is a column-major matrix of `rows x steps` floats: the values of step t
 * (t = 0 .. steps-1) are the `rows` consecutive floats starting at `t * rows`, so that
 * `Eigen::Map<const Eigen::MatrixXf>(states.data(), state_size, steps)` views it directly.
 *
 * | array             | rows               | column t holds                                  |
 * |-------------------|--------------------|-------------------------------------------------|
 * | states            | state_size         | s_t, the global state the action was taken in   |
 * | observations      | observation_size   | o_t of all agents, concatenated in agent order  |
 * | actions           | action_size        | u_t actually applied (noise added, clipped)     |
 * | rewards           | 1                  | r_t                                             |
 * | next_states       | state_size         | s_{t+1}, the state the step reached             |
 * | next_observations | observation_size   | o_{t+1} of all agents, concatenated             |
 * | dones             | 1                  | 1 when s_{t+1} is a true terminal, else 0       |
 * | features          | feature_size       | phi(s_{t+1}), the feature of the reached state  |
 *
 * Within a column of observations, agent i's observation starts at
 * observation_offset(i) and has observation_sizes[i] floats (likewise for actions).
 *
 * Invariants: next_states column t equals states column t+1 (and likewise for
 * observations); dones is 0 everywhere except possibly in the last column, and there
 * only when the episode ended in a true terminal (a truncation at the episode length
 * leaves it 0, so critics bootstrap through it). `features` is the sequence phi(s_1) ..
 * phi(s_T) the episode descriptor averages (paper eq. 15) and from which fragment
 * descriptors (paper eqs. 6-7) are computed; phi(s_0) of the reset state is not in it.
 */
struct Transitions {
  std::size_t steps = 0;             ///< number of columns T
  std::size_t state_size = 0;        ///< rows of states and next_states
  std::size_t observation_size = 0;  ///< rows of observations: sum of the agents' sizes
  std::size_t action_size = 0;       ///< rows of actions: sum of the agents' sizes
  std::size_t feature_size = 0;      ///< rows of features
  std::vector<std::size_t> observation_sizes;  ///< per agent, in agent order
  std::vector<std::size_t> action_sizes;       ///< per agent, in agent order
  std::vector<float> states;             ///< state_size x steps
  std::vector<float> observations;       ///< observation_size x steps
  std::vector<float> actions;            ///< action_size x steps
  std::vector<float> rewards;            ///< 1 x steps
  std::vector<float> next_states;        ///< state_size x steps
  std::vector<float> next_observations;  ///< observation_size x steps
  std::vector<float> dones;              ///< 1 x steps: 1 = true terminal
  std::vector<float> features;           ///< feature_size x steps: phi(s_{t+1})

  /// @brief Number of agents.
  [[nodiscard]] std::size_t num_agents() const noexcept { return observation_sizes.size(); }

  /// @brief Row where agent i's observation starts within an observation column.
  /// @param agent agent index.
  [[nodiscard]] std::size_t observation_offset(std::size_t agent) const {
    std::size_t offset = 0;
    for (std::size_t a = 0; a < agent; ++a) offset += observation_sizes.at(a);
    return offset;
  }
  /// @brief Row where agent i's action starts within an action column.
  /// @param agent agent index.
  [[nodiscard]] std::size_t action_offset(std::size_t agent) const {
    std::size_t offset = 0;
    for (std::size_t a = 0; a < agent; ++a) offset += action_sizes.at(a);
    return offset;
  }

  /// @brief Column t of states. @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> state(std::size_t t) const {
    return column(states, state_size, t);
  }
  /// @brief Column t of observations (all agents). @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> observation(std::size_t t) const {
    return column(observations, observation_size, t);
  }
  /// @brief Column t of actions (all agents). @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> action(std::size_t t) const {
    return column(actions, action_size, t);
  }
  /// @brief Column t of next_states. @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> next_state(std::size_t t) const {
    return column(next_states, state_size, t);
  }
  /// @brief Column t of next_observations. @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> next_observation(std::size_t t) const {
    return column(next_observations, observation_size, t);
  }
  /// @brief Column t of features, phi(s_{t+1}). @param t step index in [0, steps).
  [[nodiscard]] std::span<const float> feature(std::size_t t) const {
    return column(features, feature_size, t);
  }

 private:
  static std::span<const float> column(const std::vector<float>& a, std::size_t rows,
                                       std::size_t t) {
    if ((t + 1) * rows > a.size()) {
      throw DimensionError("Transitions: column " + std::to_string(t) +
                           " is out of range (" + std::to_string(a.size()) + " floats of " +
                           std::to_string(rows) + " rows)");
    }
    return std::span<const float>(a).subspan(t * rows, rows);
  }
};

/**
 * @brief What one episode gave: fitness, descriptor, validity and optional transitions.
 *
 * Callers must check `valid` before using anything else: an invalid episode (a NaN or
 * inf appeared) must never be inserted into an archive nor added to a replay buffer.
 */
struct EpisodeResult {
  /// Undiscounted return sum_t r_t; -infinity when the episode is invalid.
  double fitness = 0.0;
  /// Mean of phi(s_t) over the episode's steps t = 1..T (paper eq. 15), size
  /// feature_size. For an invalid episode, the mean over the steps that completed cleanly
  /// (zeros if none): meaningless, kept only for diagnostics.
  std::vector<float> descriptor;
  /// False when NaN/inf appeared in an observation, a state, a feature, a reward, an
  /// action produced by the policy, or the environment's step (StepResult::valid).
  bool valid = true;
  /// Empty when valid; otherwise what went wrong, where and at which step.
  std::string problem;
  /// Number of steps taken (== transitions.steps when recorded).
  std::size_t steps = 0;
  /// True when the episode ended in a true terminal state rather than by truncation.
  bool terminated = false;
  /// Every step when RolloutOptions::record_transitions; for an invalid episode, only
  /// the steps before the failure.
  Transitions transitions;
};

namespace detail {

// First non-finite entry of `v`, or v.size() when all are finite.
inline std::size_t first_non_finite(std::span<const float> v) noexcept {
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (!std::isfinite(v[k])) return k;
  }
  return v.size();
}

// Writes `v` into column t of a `rows x T` column-major array.
inline void put_column(std::vector<float>& a, std::size_t rows, std::size_t t,
                       std::span<const float> v) {
  std::copy(v.begin(), v.end(), a.begin() + static_cast<std::ptrdiff_t>(t * rows));
}

// Names the moment of a check, built only when a check fails (no per-step strings).
inline std::string moment(const char* what, std::size_t t) {
  return t == static_cast<std::size_t>(-1) ? std::string(what)
                                           : std::string(what) + " " + std::to_string(t);
}

// Checks every observation, the state and the features of `env`; returns an empty string
// when all are finite, otherwise what was not and when (`what` and step `t`).
template <Environment E>
std::string check_outputs(const E& env, const char* what, std::size_t t) {
  for (std::size_t i = 0; i < env.num_agents(); ++i) {
    const auto o = env.observation(i);
    if (const std::size_t k = first_non_finite(o); k < o.size()) {
      return "non-finite observation of agent " + std::to_string(i) + " (component " +
             std::to_string(k) + " = " + std::to_string(o[k]) + ") " + moment(what, t);
    }
  }
  const auto s = env.state();
  if (const std::size_t k = first_non_finite(s); k < s.size()) {
    return "non-finite state (component " + std::to_string(k) + " = " +
           std::to_string(s[k]) + ") " + moment(what, t);
  }
  const auto f = env.features();
  if (const std::size_t k = first_non_finite(f); k < f.size()) {
    return "non-finite feature (component " + std::to_string(k) + " = " +
           std::to_string(f[k]) + ") " + moment(what, t);
  }
  return {};
}

}  // namespace detail

/**
 * @brief Runs one episode of `policy` in `env` and returns its fitness and descriptor.
 *
 * @tparam E an miqd::env::Environment.
 * @tparam P an miqd::env::JointPolicy (deterministic; exploration noise is added here).
 * @param policy the team: agent i's action is policy.act(i, o_i, u_i).
 * @param env the environment; reset with `rng` at the start.
 * @param rng the episode's stream: the reset draws from it first, then the action noise
 *        (agent order, component order, step by step). The same stream state gives the
 *        same result, whatever else runs concurrently.
 * @param options episode length, action noise, whether to record transitions.
 * @return the episode's result; check EpisodeResult::valid before using it.
 *
 * @code{.cpp}
 * miqd::env::CoopPoint env;
 * MyTeam team;                                   // any JointPolicy
 * miqd::Rng rng(1);
 * auto r = miqd::env::evaluate(team, env, rng, {.record_transitions = true});
 * if (r.valid) archive.try_insert(r.fitness, r.descriptor);
 * @endcode
 *
 * Each step: every agent acts on its own observation; the joint action is checked for
 * non-finite values, noise is added, and every component is clipped to [-1, 1] (the
 * clipped action is what the environment receives and what is recorded). The episode
 * stops at the first true terminal, at the episode length (truncation), or at the first
 * non-finite number. Non-finite numbers do not throw: they end the episode with
 * `valid == false`, fitness -infinity and `problem` saying what and where, so that one bad
 * team does not stop a run.
 *
 * The descriptor is the mean of phi(s_t) over t = 1..T, the features of the states the
 * steps reached (paper eq. 15, BD = 1/T sum_{t=1}^T c_t): T features for T steps, the
 * reset state's feature excluded. An episode that ends early by termination averages over
 * the steps it took.
 *
 * Allocation happens once per episode (joint action, transition storage sized to the
 * episode length), never per step.
 *
 * @throws miqd::DimensionError when the policy declares sizes (members
 *         `action_size(i)` / `observation_size(i)`, checked when present) that differ
 *         from the environment's, or when the policy itself throws it on a span of the
 *         wrong size.
 * @throws miqd::ConfigError when the episode length is 0 or action_noise is negative or
 *         not finite.
 */
template <Environment E, JointPolicy P>
EpisodeResult evaluate(P& policy, E& env, Rng& rng, const RolloutOptions& options = {}) {
  const std::size_t length =
      options.episode_length != 0 ? options.episode_length : env.max_episode_steps();
  if (length == 0) {
    throw ConfigError("evaluate: episode length is 0 (RolloutOptions::episode_length and "
                      "env.max_episode_steps() are both 0)");
  }
  if (!(std::isfinite(options.action_noise) && options.action_noise >= 0.0)) {
    throw ConfigError("evaluate: RolloutOptions::action_noise must be finite and >= 0, got " +
                      std::to_string(options.action_noise));
  }

  const std::size_t agents = env.num_agents();
  EpisodeResult result;
  Transitions& tr = result.transitions;
  tr.state_size = env.state_size();
  tr.feature_size = env.feature_size();
  tr.observation_sizes.resize(agents);
  tr.action_sizes.resize(agents);
  for (std::size_t i = 0; i < agents; ++i) {
    tr.observation_sizes[i] = env.observation_size(i);
    tr.action_sizes[i] = env.action_size(i);
    tr.observation_size += tr.observation_sizes[i];
    tr.action_size += tr.action_sizes[i];
    // Policies that know their sizes are checked up front: a mismatch is a wiring bug,
    // better reported before the episode than as garbage actions.
    if constexpr (requires(const P& p, std::size_t k) { p.action_size(k); }) {
      miqd::detail::check_size(
          ("evaluate: policy action size of agent " + std::to_string(i)).c_str(),
          static_cast<std::size_t>(policy.action_size(i)), tr.action_sizes[i]);
    }
    if constexpr (requires(const P& p, std::size_t k) { p.observation_size(k); }) {
      miqd::detail::check_size(
          ("evaluate: policy observation size of agent " + std::to_string(i)).c_str(),
          static_cast<std::size_t>(policy.observation_size(i)), tr.observation_sizes[i]);
    }
  }

  if (options.record_transitions) {
    tr.states.resize(tr.state_size * length);
    tr.observations.resize(tr.observation_size * length);
    tr.actions.resize(tr.action_size * length);
    tr.rewards.resize(length);
    tr.next_states.resize(tr.state_size * length);
    tr.next_observations.resize(tr.observation_size * length);
    tr.dones.resize(length);
    tr.features.resize(tr.feature_size * length);
  }

  std::vector<float> joint(tr.action_size);
  std::vector<double> feature_sum(tr.feature_size, 0.0);
  double ret = 0.0;

  auto fail = [&](std::string why) {
    result.valid = false;
    result.problem = std::move(why);
  };

  env.reset(rng);
  constexpr auto no_step = static_cast<std::size_t>(-1);
  if (std::string why = detail::check_outputs(env, "after reset", no_step); !why.empty()) {
    fail(std::move(why));
  }

  for (std::size_t t = 0; result.valid && t < length; ++t) {
    std::size_t offset = 0;
    for (std::size_t i = 0; i < agents; ++i) {
      std::span<float> out(joint.data() + offset, tr.action_sizes[i]);
      policy.act(i, env.observation(i), out);
      if (const std::size_t k = detail::first_non_finite(out); k < out.size()) {
        fail("policy produced a non-finite action for agent " + std::to_string(i) +
             " (component " + std::to_string(k) + " = " + std::to_string(out[k]) + ") " +
             detail::moment("at step", t));
        break;
      }
      offset += tr.action_sizes[i];
    }
    if (!result.valid) break;
    for (float& a : joint) {
      double v = a;
      if (options.action_noise > 0.0) v += options.action_noise * rng.normal();
      a = static_cast<float>(std::clamp(v, -1.0, 1.0));
    }

    if (options.record_transitions) {
      detail::put_column(tr.states, tr.state_size, t, env.state());
      std::size_t row = 0;
      for (std::size_t i = 0; i < agents; ++i) {
        const auto o = env.observation(i);
        std::copy(o.begin(), o.end(),
                  tr.observations.begin() +
                      static_cast<std::ptrdiff_t>(t * tr.observation_size + row));
        row += o.size();
      }
    }

    const StepResult step = env.step(std::span<const float>(joint));
    if (!step.valid) {
      fail("environment step failed " + detail::moment("at step", t) + ": " + step.problem);
      break;
    }
    if (!std::isfinite(step.reward)) {
      fail("non-finite reward (" + std::to_string(step.reward) + ") " +
           detail::moment("at step", t));
      break;
    }
    if (std::string why = detail::check_outputs(env, "after step", t);
        !why.empty()) {
      fail(std::move(why));
      break;
    }

    ret += step.reward;
    const auto phi = env.features();
    for (std::size_t k = 0; k < tr.feature_size; ++k) feature_sum[k] += phi[k];

    if (options.record_transitions) {
      detail::put_column(tr.actions, tr.action_size, t, joint);
      tr.rewards[t] = static_cast<float>(step.reward);
      detail::put_column(tr.next_states, tr.state_size, t, env.state());
      std::size_t row = 0;
      for (std::size_t i = 0; i < agents; ++i) {
        const auto o = env.observation(i);
        std::copy(o.begin(), o.end(),
                  tr.next_observations.begin() +
                      static_cast<std::ptrdiff_t>(t * tr.observation_size + row));
        row += o.size();
      }
      tr.dones[t] = step.terminated ? 1.0f : 0.0f;
      detail::put_column(tr.features, tr.feature_size, t, phi);
    }
    ++result.steps;
    if (step.terminated) {
      result.terminated = true;
      break;
    }
  }

  result.descriptor.assign(tr.feature_size, 0.0f);
  if (result.steps > 0) {
    for (std::size_t k = 0; k < tr.feature_size; ++k) {
      result.descriptor[k] =
          static_cast<float>(feature_sum[k] / static_cast<double>(result.steps));
    }
  }
  result.fitness = result.valid ? ret : -std::numeric_limits<double>::infinity();

  if (options.record_transitions) {
    // Shrinking keeps the capacity: no reallocation, and only complete columns remain.
    tr.steps = result.steps;
    tr.states.resize(tr.state_size * tr.steps);
    tr.observations.resize(tr.observation_size * tr.steps);
    tr.actions.resize(tr.action_size * tr.steps);
    tr.rewards.resize(tr.steps);
    tr.next_states.resize(tr.state_size * tr.steps);
    tr.next_observations.resize(tr.observation_size * tr.steps);
    tr.dones.resize(tr.steps);
    tr.features.resize(tr.feature_size * tr.steps);
  }
  return result;
}

}  // namespace miqd::env
