// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief Batched forward and backward passes of a team of per-agent actors stored in one
 * flat vector, and the MATD3 actor step shared by the greedy actor and the PG operator.
 */
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::rl::detail {

// Where each agent lives: its actor's layout, its slice of the flat team vector (as
// nn::TeamLayout says), and its rows in the concatenated observation and action columns
// (agents one after the other, in agent order).
struct TeamShape {
  nn::TeamLayout layout;
  std::vector<nn::MlpLayout> agents;
  std::vector<std::size_t> param_offset;  // num_agents + 1 boundaries
  std::vector<std::size_t> obs_offset;    // num_agents + 1 boundaries
  std::vector<std::size_t> act_offset;    // num_agents + 1 boundaries

  explicit TeamShape(nn::TeamLayout l)
      : layout(std::move(l)), agents(layout.agents()), param_offset(layout.agent_offsets()) {
    obs_offset.push_back(0);
    act_offset.push_back(0);
    for (const auto& a : agents) {
      obs_offset.push_back(obs_offset.back() + a.input_size());
      act_offset.push_back(act_offset.back() + a.output_size());
    }
  }

  [[nodiscard]] std::size_t num_agents() const noexcept { return agents.size(); }
  [[nodiscard]] std::size_t num_parameters() const noexcept { return param_offset.back(); }
  [[nodiscard]] std::size_t observation_size() const noexcept { return obs_offset.back(); }
  [[nodiscard]] std::size_t action_size() const noexcept { return act_offset.back(); }
};

// Non-owning batched view of a team: agent a's actor reads params[param_offset[a], ...).
// Each object owns the per-agent workspaces, so give each thread its own.
template <class T>
class TeamBatchActor {
 public:
  TeamBatchActor(std::shared_ptr<const TeamShape> shape, std::span<const T> params)
      : shape_(std::move(shape)) {
    miqd::detail::check_size("team actor: parameters", params.size(), shape_->num_parameters());
    views_.reserve(shape_->num_agents());
    for (std::size_t a = 0; a < shape_->num_agents(); ++a) {
      views_.emplace_back(shape_->agents[a],
                          params.subspan(shape_->param_offset[a],
                                         shape_->agents[a].num_parameters()));
    }
  }

  [[nodiscard]] const TeamShape& shape() const noexcept { return *shape_; }

  void rebind(std::span<const T> params) {
    miqd::detail::check_size("team actor: parameters", params.size(), shape_->num_parameters());
    for (std::size_t a = 0; a < views_.size(); ++a) {
      views_[a].rebind(params.subspan(shape_->param_offset[a], shape_->agents[a].num_parameters()));
    }
  }

  // actions (A x n) = [pi_1(o_1); ...; pi_N(o_N)] for observations (O x n); the activations
  // are kept for backward().
  void forward(const Eigen::Ref<const MatrixX<T>>& obs, Eigen::Ref<MatrixX<T>> actions) {
    check_shapes(obs, actions);
    for (std::size_t a = 0; a < views_.size(); ++a) forward_agent(a, obs, actions);
  }

  // Throws DimensionError unless observations (O x n) and actions (A x n) fit the team.
  void check_shapes(const Eigen::Ref<const MatrixX<T>>& obs, const Eigen::Ref<const MatrixX<T>>& actions) const {
    if (static_cast<std::size_t>(obs.rows()) != shape_->observation_size() ||
        static_cast<std::size_t>(actions.rows()) != shape_->action_size() ||
        actions.cols() != obs.cols()) {
      throw DimensionError("team actor: observations " + std::to_string(obs.rows()) + "x" +
                           std::to_string(obs.cols()) + " and actions " +
                           std::to_string(actions.rows()) + "x" + std::to_string(actions.cols()) +
                           " do not match the team (" + std::to_string(shape_->observation_size()) +
                           " observation rows, " + std::to_string(shape_->action_size()) +
                           " action rows)");
    }
  }

  // Agent a's rows of forward(obs, actions), of shapes forward() has checked; agents use
  // workspaces of their own, so different agents may run at the same time.
  void forward_agent(std::size_t a, const Eigen::Ref<const MatrixX<T>>& obs, Eigen::Ref<MatrixX<T>> actions) {
    const auto o0 = static_cast<Eigen::Index>(shape_->obs_offset[a]);
    const auto on = static_cast<Eigen::Index>(shape_->agents[a].input_size());
    const auto a0 = static_cast<Eigen::Index>(shape_->act_offset[a]);
    const auto an = static_cast<Eigen::Index>(shape_->agents[a].output_size());
    actions.middleRows(a0, an) = views_[a].forward_batch(obs.middleRows(o0, on));
  }

  // grad (flat team vector) = dL/dtheta for dL/du (A x n) of the last forward().
  void backward(const Eigen::Ref<const MatrixX<T>>& dl_du, std::span<T> grad) {
    miqd::detail::check_size("team actor: gradient", grad.size(), shape_->num_parameters());
    for (std::size_t a = 0; a < views_.size(); ++a) {
      const auto a0 = static_cast<Eigen::Index>(shape_->act_offset[a]);
      const auto an = static_cast<Eigen::Index>(shape_->agents[a].output_size());
      views_[a].backward(dl_du.middleRows(a0, an),
                         grad.subspan(shape_->param_offset[a], shape_->agents[a].num_parameters()));
    }
  }

 private:
  std::shared_ptr<const TeamShape> shape_;  // shared, so that owners stay movable
  std::vector<nn::ConstMlpView<T>> views_;
};

// Buffers of one MATD3 actor step, reused across steps.
template <class T>
struct ActorStepWorkspace {
  MatrixX<T> actions, dq_du;
  VectorX<T> grad;
  std::vector<double> block_means;  // Q_1's mean over each column block
};

// One deterministic-policy-gradient step of every agent of a team (MATD3; paper eq. 9):
// u = [pi_1(o_1); ...; pi_N(o_N)] from the current actors, g = dQ_1(s, u, d)/du, and each
// agent's actor descends L = -(1/n) sum_i Q_1(s_i, u_i, d_i) through its own slice of g.
// The other agents' actions are their own actors' outputs, held fixed for agent a's
// gradient: the product rule makes the joint gradient exactly the per-agent ones stacked,
// and Adam is element-wise, so one Adam over the flat vector equals one per agent.
//
// The critic's part, Q_1's forward and its action gradient, is column by column: it is
// computed over parts.size() fixed blocks of the batch's columns, block p by parts[p] (each
// its own workspace), as tasks on `pool` (inline, in block order, without one). The
// blocks depend on parts.size() only, never on the pool, so neither do the results.
// Returns the batch mean of Q_1 before the step (the blocks' means, weighted).
template <class T, class Optimiser>
double team_actor_step(TeamBatchActor<T>& actor, std::span<CriticActionGradient<T>* const> parts,
                       parallel::ThreadPool* pool, const Batch<T>& batch,
                       const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& d,
                       std::type_identity_t<std::span<T>> params, Optimiser& opt, ActorStepWorkspace<T>& ws,
                       std::size_t action_size) {
  const auto n = batch.observations.cols();
  if (ws.actions.cols() != n) {
    ws.actions.resize(static_cast<Eigen::Index>(action_size), n);
    ws.dq_du.resize(static_cast<Eigen::Index>(action_size), n);
  }
  if (static_cast<std::size_t>(ws.grad.size()) != params.size()) {
    ws.grad.resize(static_cast<Eigen::Index>(params.size()));
  }
  actor.forward(batch.observations, ws.actions);
  const auto blocks = static_cast<Eigen::Index>(parts.size());
  auto first_column = [&](Eigen::Index p) { return n * p / blocks; };
  ws.block_means.assign(parts.size(), 0.0);
  auto block = [&](std::size_t p, std::size_t) {
    const auto pi = static_cast<Eigen::Index>(p);
    const Eigen::Index c0 = first_column(pi), cn = first_column(pi + 1) - c0;
    if (cn == 0) return;
    const auto s = batch.states.middleCols(c0, cn);
    const auto u = ws.actions.middleCols(c0, cn);
    auto g = ws.dq_du.middleCols(c0, cn);
    ws.block_means[p] = d.size() > 0 ? parts[p]->compute(s, u, d.middleCols(c0, cn), g) : parts[p]->compute(s, u, d, g);
  };
  parallel::run(pool, parts.size(), block);
  double mean_q = ws.block_means[0];
  if (parts.size() > 1) {
    mean_q = 0;
    for (Eigen::Index p = 0; p < blocks; ++p) {
      mean_q += ws.block_means[static_cast<std::size_t>(p)] * static_cast<double>(first_column(p + 1) - first_column(p));
    }
    mean_q /= static_cast<double>(n);
  }
  ws.dq_du *= T(-1) / static_cast<T>(n);  // dL/du
  actor.backward(ws.dq_du, std::span<T>(ws.grad.data(), params.size()));
  opt.step(params, std::span<const T>(ws.grad.data(), params.size()));
  return mean_q;
}

// As above with the critic's part on one workspace, on the calling thread.
template <class T, class Optimiser>
double team_actor_step(TeamBatchActor<T>& actor, CriticActionGradient<T>& critic_grad,
                       const Batch<T>& batch,
                       const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& d,
                       std::type_identity_t<std::span<T>> params, Optimiser& opt, ActorStepWorkspace<T>& ws,
                       std::size_t action_size) {
  CriticActionGradient<T>* const one[1] = {&critic_grad};
  return team_actor_step(actor, std::span<CriticActionGradient<T>* const>(one), nullptr, batch, d, params, opt,
                         ws, action_size);
}

}  // namespace miqd::rl::detail
