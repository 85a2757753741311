/**
 * @file
 * @brief miqd::nn::TeamLayout and miqd::nn::TeamPolicy: a team of per-agent actors stored
 * in one flat parameter vector, and the decentralised policy that runs it.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

/**
 * @brief Where each agent's network lives in a flat team parameter vector.
 *
 * @code{.cpp}
 * auto layout = miqd::nn::TeamLayout::actors({8, 8}, {3, 3});   // two 8 -> 64 -> 64 -> 3 actors
 * std::vector<float> team(layout.num_parameters());
 * auto agent1 = layout.agent_span(std::span<float>(team), 1);    // agent 1's slice
 * @endcode
 *
 * Agent i's parameters occupy `[agent_offset(i), agent_offset(i) + agent_size(i))`, in agent
 * order and without gaps, each laid out as its MlpLayout says. A team is thus a plain
 * vector for archives, crossover and CEM (MIQD's team operators, paper eqs. 14 and 16,
 * act on whole agents' slices or on the vector as a whole).
 */
class TeamLayout {
 public:
  /**
   * @brief A team of the given per-agent networks.
   * @param agents one layout per agent, at least one.
   * @throws ConfigError when `agents` is empty.
   */
  explicit TeamLayout(std::vector<MlpLayout> agents) : agents_(std::move(agents)) {
    if (agents_.empty()) throw ConfigError("TeamLayout: a team needs at least one agent");
    offsets_.reserve(agents_.size() + 1);
    offsets_.push_back(0);
    for (const auto& a : agents_) offsets_.push_back(offsets_.back() + a.num_parameters());
  }

  /**
   * @brief The usual team of actors: agent i maps obs_sizes[i] through `hidden` to act_sizes[i].
   *
   * The defaults (two hidden layers of 64, relu, tanh outputs for actions in [-1, 1]) are
   * those of the MIQD paper's actors and of PGA-MAP-Elites' policies on MuJoCo tasks.
   *
   * @param obs_sizes observation size of each agent.
   * @param act_sizes action size of each agent (as many as `obs_sizes`).
   * @param hidden hidden widths, shared by every agent (may be empty: a linear policy).
   * @param hidden_activation activation of the hidden layers.
   * @param output_activation activation of the output layer.
   * @throws ConfigError when the size lists differ in length, are empty or hold a zero.
   */
  static TeamLayout actors(const std::vector<std::size_t>& obs_sizes,
                           const std::vector<std::size_t>& act_sizes,
                           const std::vector<std::size_t>& hidden = {64, 64},
                           Activation hidden_activation = Activation::relu,
                           Activation output_activation = Activation::tanh) {
    if (obs_sizes.size() != act_sizes.size()) {
      throw ConfigError("TeamLayout::actors: " + std::to_string(obs_sizes.size()) +
                        " observation sizes but " + std::to_string(act_sizes.size()) +
                        " action sizes");
    }
    std::vector<MlpLayout> agents;
    agents.reserve(obs_sizes.size());
    for (std::size_t i = 0; i < obs_sizes.size(); ++i) {
      std::vector<std::size_t> sizes{obs_sizes[i]};
      sizes.insert(sizes.end(), hidden.begin(), hidden.end());
      sizes.push_back(act_sizes[i]);
      std::vector<Activation> acts(hidden.size(), hidden_activation);
      acts.push_back(output_activation);
      agents.emplace_back(std::move(sizes), std::move(acts));
    }
    return TeamLayout(std::move(agents));
  }

  /// @brief Number of agents.
  [[nodiscard]] std::size_t num_agents() const noexcept { return agents_.size(); }
  /// @brief Total number of parameters of the team.
  [[nodiscard]] std::size_t num_parameters() const noexcept { return offsets_.back(); }
  /// @brief Every agent's layout, in agent order.
  [[nodiscard]] const std::vector<MlpLayout>& agents() const noexcept { return agents_; }
  /// @brief N + 1 boundaries: agent i is `[agent_offsets()[i], agent_offsets()[i+1])`.
  [[nodiscard]] const std::vector<std::size_t>& agent_offsets() const noexcept {
    return offsets_;
  }

  /// @brief Agent i's network layout.
  /// @param i agent index. @throws DimensionError when `i >= num_agents()`.
  [[nodiscard]] const MlpLayout& agent(std::size_t i) const {
    check_agent(i);
    return agents_[i];
  }
  /// @brief Offset of agent i's slice in the team vector.
  /// @param i agent index. @throws DimensionError when `i >= num_agents()`.
  [[nodiscard]] std::size_t agent_offset(std::size_t i) const {
    check_agent(i);
    return offsets_[i];
  }
  /// @brief Size of agent i's slice.
  /// @param i agent index. @throws DimensionError when `i >= num_agents()`.
  [[nodiscard]] std::size_t agent_size(std::size_t i) const {
    check_agent(i);
    return offsets_[i + 1] - offsets_[i];
  }

  /**
   * @brief Agent i's slice of a team vector.
   * @tparam T element type (const or not).
   * @param team the whole team vector, `num_parameters()` entries.
   * @param i agent index.
   * @return the subspan holding agent i's parameters.
   * @throws DimensionError when `team` has the wrong size or `i` is out of range.
   */
  template <class T>
  [[nodiscard]] std::span<T> agent_span(std::span<T> team, std::size_t i) const {
    miqd::detail::check_size("TeamLayout: team parameters", team.size(), num_parameters());
    return team.subspan(agent_offset(i), agent_size(i));
  }

  /// @brief Two team layouts are equal when all their agents' layouts are.
  friend bool operator==(const TeamLayout& a, const TeamLayout& b) { return a.agents_ == b.agents_; }

 private:
  void check_agent(std::size_t i) const {
    if (i >= agents_.size()) {
      throw DimensionError("TeamLayout: agent index " + std::to_string(i) + " but the team has " +
                           std::to_string(agents_.size()) + " agents");
    }
  }

  std::vector<MlpLayout> agents_;
  std::vector<std::size_t> offsets_;
};

/**
 * @brief PyTorch-default (uniform fan-in) initialisation of every agent of a team vector.
 *
 * Agents are drawn one after the other from `rng`, so the same stream state gives the
 * same team.
 *
 * @tparam T scalar type.
 * @param layout the team's layout.
 * @param team the team vector, `layout.num_parameters()` entries, overwritten.
 * @param rng the random stream.
 * @param gain multiplies the bounds (see init_uniform_fan_in()).
 * @throws DimensionError when `team` has the wrong size.
 */
template <class T>
void init_team_uniform_fan_in(const TeamLayout& layout, std::span<T> team, Rng& rng,
                              double gain = 1.0) {
  miqd::detail::check_size("init_team_uniform_fan_in: team parameters", team.size(),
                           layout.num_parameters());
  for (std::size_t i = 0; i < layout.num_agents(); ++i) {
    MlpView<T> agent(layout.agent(i), layout.agent_span(team, i));
    init_uniform_fan_in(agent, rng, gain);
  }
}

/**
 * @brief The decentralised policy of a team: agent i's action from agent i's observation,
 * read straight from a flat team parameter vector.
 *
 * @tparam T scalar type of the parameters; observations and actions are float (as the
 *           environments give them), converted when T is double.
 *
 * @code{.cpp}
 * miqd::nn::TeamPolicy<float> policy(layout, std::span<const float>(team));
 * policy.act(0, env.observation(0), action0);   // models miqd::env::JointPolicy
 * policy.rebind(std::span<const float>(other_team));   // next team, no allocation
 * @endcode
 *
 * A non-owning view: the team vector must outlive the policy (or until rebind()). All
 * workspaces are allocated at construction, so act() never allocates. One TeamPolicy
 * serves one thread; a parallel evaluator gives each worker its own.
 */
template <class T = float>
class TeamPolicy {
 public:
  /**
   * @brief A policy over `params`, laid out as `layout` says.
   * @param layout the team layout (copied).
   * @param params the team vector, `layout.num_parameters()` entries.
   * @throws DimensionError when `params` has the wrong size.
   */
  TeamPolicy(TeamLayout layout, std::span<const T> params) : layout_(std::move(layout)) {
    miqd::detail::check_size("TeamPolicy: team parameters", params.size(),
                             layout_.num_parameters());
    agents_.reserve(layout_.num_agents());
    std::size_t widest = 0;
    for (std::size_t i = 0; i < layout_.num_agents(); ++i) {
      agents_.emplace_back(layout_.agent(i), layout_.agent_span(params, i));
      widest = std::max({widest, layout_.agent(i).input_size(), layout_.agent(i).output_size()});
    }
    if constexpr (!std::is_same_v<T, float>) {
      obs_.resize(static_cast<Eigen::Index>(widest));
      act_.resize(static_cast<Eigen::Index>(widest));
    }
  }

  /**
   * @brief Agent `agent`'s action for observation `obs`; allocates nothing.
   * @param agent agent index.
   * @param obs the agent's observation, `layout().agent(agent).input_size()` entries.
   * @param action written, `layout().agent(agent).output_size()` entries.
   * @throws DimensionError on a bad agent index or a size mismatch.
   */
  void act(std::size_t agent, std::span<const float> obs, std::span<float> action) {
    if (agent >= agents_.size()) {
      throw DimensionError("TeamPolicy::act: agent index " + std::to_string(agent) +
                           " but the team has " + std::to_string(agents_.size()) + " agents");
    }
    if constexpr (std::is_same_v<T, float>) {
      agents_[agent].forward(obs, action);
    } else {
      auto& net = agents_[agent];
      miqd::detail::check_size("TeamPolicy::act: observation", obs.size(), net.input_size());
      miqd::detail::check_size("TeamPolicy::act: action", action.size(), net.output_size());
      const auto n_in = static_cast<Eigen::Index>(obs.size());
      const auto n_out = static_cast<Eigen::Index>(action.size());
      obs_.head(n_in) = ConstVectorMap<float>(obs.data(), n_in).template cast<T>();
      net.forward(obs_.head(n_in), act_.head(n_out));
      VectorMap<float>(action.data(), n_out) = act_.head(n_out).template cast<float>();
    }
  }

  /**
   * @brief Points the policy at another team vector of the same layout, without allocating.
   * @param params the team vector, `layout().num_parameters()` entries.
   * @throws DimensionError when `params` has the wrong size.
   */
  void rebind(std::span<const T> params) {
    miqd::detail::check_size("TeamPolicy::rebind: team parameters", params.size(),
                             layout_.num_parameters());
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      agents_[i].rebind(params.subspan(layout_.agent_offsets()[i], layout_.agent_size(i)));
    }
  }

  /// @brief Number of agents.
  [[nodiscard]] std::size_t num_agents() const noexcept { return agents_.size(); }
  /// @brief The team layout.
  [[nodiscard]] const TeamLayout& layout() const noexcept { return layout_; }
  /// @brief Agent i's network (a read-only view into the team vector).
  /// @param i agent index, `i < num_agents()` (no bounds check).
  [[nodiscard]] ConstMlpView<T>& agent(std::size_t i) noexcept { return agents_[i]; }

 private:
  TeamLayout layout_;
  std::vector<ConstMlpView<T>> agents_;
  VectorX<T> obs_, act_;  // conversion buffers, used only when T is not float
};

}  // namespace miqd::nn
