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
    for (std::size_t a = 0; a < views_.size(); ++a) backward_agent(a, dl_du, grad);
  }

  // Agent a's slice of backward(dl_du, grad), after forward() or forward_agent(a); grad
  // must hold the whole team (backward() checks it). Different agents may run at the same
  // time.
  void backward_agent(std::size_t a, const Eigen::Ref<const MatrixX<T>>& dl_du, std::span<T> grad) {
    const auto a0 = static_cast<Eigen::Index>(shape_->act_offset[a]);
    const auto an = static_cast<Eigen::Index>(shape_->agents[a].output_size());
    views_[a].backward(dl_du.middleRows(a0, an),
                       grad.subspan(shape_->param_offset[a], shape_->agents[a].num_parameters()));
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
// The step has three parts, so that a caller can interleave the steps of several teams
// on one pool (PolicyGradient does): actor_step_begin() runs the actors; the critic's
// part, Q_1's forward and its action gradient, is column by column, and is computed over
// `blocks` fixed blocks of the batch's columns, block p by actor_step_block(p) (each
// block its own CriticActionGradient workspace; the blocks in any order, concurrently);
// actor_step_end() back-propagates g through the actors and takes the optimiser's step.
// The blocks depend on their number only, never on who runs them, so neither do the
// results. Given a pool, the first and last parts run the agents' actors as tasks (each
// agent's forward and backward touch only its own rows, workspace and slice of the
// gradient, so the bits are those of the agents in turn).

// Agent a's part of a team-wide pass, for every agent: tasks on `pool`, or inline in
// agent order without one (or for a single agent, where there is nothing to share).
template <class F>
void for_each_agent(parallel::ThreadPool* pool, std::size_t agents, F&& f) {
  parallel::run(agents > 1 ? pool : nullptr, agents, [&](std::size_t a, std::size_t) { f(a); });
}

template <class T>
void actor_step_begin(TeamBatchActor<T>& actor, const Batch<T>& batch, ActorStepWorkspace<T>& ws,
                      std::size_t action_size, std::size_t num_parameters, std::size_t blocks,
                      parallel::ThreadPool* pool = nullptr) {
  const auto n = batch.observations.cols();
  if (ws.actions.cols() != n || static_cast<std::size_t>(ws.actions.rows()) != action_size) {
    ws.actions.resize(static_cast<Eigen::Index>(action_size), n);
    ws.dq_du.resize(static_cast<Eigen::Index>(action_size), n);
  }
  if (static_cast<std::size_t>(ws.grad.size()) != num_parameters) {
    ws.grad.resize(static_cast<Eigen::Index>(num_parameters));
  }
  actor.check_shapes(batch.observations, ws.actions);
  for_each_agent(pool, actor.shape().num_agents(),
                 [&](std::size_t a) { actor.forward_agent(a, batch.observations, ws.actions); });
  ws.block_means.assign(blocks, 0.0);
}

// First column of block p of `blocks` over n columns.
inline Eigen::Index actor_step_column(Eigen::Index n, std::size_t p, std::size_t blocks) {
  return n * static_cast<Eigen::Index>(p) / static_cast<Eigen::Index>(blocks);
}

// Block p: Q_1's forward and dQ_1/du on the block's columns, after actor_step_begin().
template <class T>
void actor_step_block(CriticActionGradient<T>& part, std::size_t p, const Batch<T>& batch,
                      const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& d, ActorStepWorkspace<T>& ws) {
  const std::size_t blocks = ws.block_means.size();
  const auto n = batch.observations.cols();
  const Eigen::Index c0 = actor_step_column(n, p, blocks), cn = actor_step_column(n, p + 1, blocks) - c0;
  if (cn == 0) return;
  const auto s = batch.states.middleCols(c0, cn);
  const auto u = ws.actions.middleCols(c0, cn);
  auto g = ws.dq_du.middleCols(c0, cn);
  ws.block_means[p] = d.size() > 0 ? part.compute(s, u, d.middleCols(c0, cn), g) : part.compute(s, u, d, g);
}

// After every block: the actors' backward pass and the optimiser's step on `params`.
// Returns the batch mean of Q_1 before the step (the blocks' means, weighted).
template <class T, class Optimiser>
double actor_step_end(TeamBatchActor<T>& actor, std::type_identity_t<std::span<T>> params, Optimiser& opt,
                      ActorStepWorkspace<T>& ws, parallel::ThreadPool* pool = nullptr) {
  const auto n = ws.dq_du.cols();
  const std::size_t blocks = ws.block_means.size();
  double mean_q = ws.block_means[0];
  if (blocks > 1) {
    mean_q = 0;
    for (std::size_t p = 0; p < blocks; ++p) {
      mean_q += ws.block_means[p] *
                static_cast<double>(actor_step_column(n, p + 1, blocks) - actor_step_column(n, p, blocks));
    }
    mean_q /= static_cast<double>(n);
  }
  ws.dq_du *= T(-1) / static_cast<T>(n);  // dL/du
  const std::span<T> grad(ws.grad.data(), params.size());
  miqd::detail::check_size("team actor: gradient", grad.size(), actor.shape().num_parameters());
  for_each_agent(pool, actor.shape().num_agents(), [&](std::size_t a) { actor.backward_agent(a, ws.dq_du, grad); });
  opt.step(params, std::span<const T>(ws.grad.data(), params.size()));
  return mean_q;
}

// The whole step, block p by parts[p], the agents' passes and the blocks as tasks on
// `pool` (inline, in order, without one). Returns the batch mean of Q_1 before the step.
template <class T, class Optimiser>
double team_actor_step(TeamBatchActor<T>& actor, std::span<CriticActionGradient<T>* const> parts,
                       parallel::ThreadPool* pool, const Batch<T>& batch,
                       const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& d,
                       std::type_identity_t<std::span<T>> params, Optimiser& opt, ActorStepWorkspace<T>& ws,
                       std::size_t action_size) {
  actor_step_begin(actor, batch, ws, action_size, params.size(), parts.size(), pool);
  parallel::run(pool, parts.size(), [&](std::size_t p, std::size_t) { actor_step_block(*parts[p], p, batch, d, ws); });
  return actor_step_end(actor, params, opt, ws, pool);
}

}  // namespace miqd::rl::detail
