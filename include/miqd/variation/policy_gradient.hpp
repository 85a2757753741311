// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief variation::PolicyGradient: the policy-gradient variation operator of PGA-ME and
 * MIQD, which moves every agent's actor of a team up a centralised critic (paper eq. 9).
 */
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/detail/team_actor.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::variation {

/**
 * @brief Hyper-parameters of PolicyGradient; the defaults are QDax PGA-ME's
 * (`num_pg_training_steps` 100, policy learning rate 1e-3, transition batch 256).
 *
 * The original PGA-ME configurations used 10 steps (Nilsson & Cully, 2021); DCG-ME uses
 * 150 steps and lr 5e-3 in its notebooks.
 */
struct PolicyGradientParams {
  std::size_t steps = 100;       ///< Adam steps per offspring
  double learning_rate = 1e-3;   ///< Adam learning rate of the offspring's actors
  double adam_beta1 = 0.9;       ///< Adam first-moment decay
  double adam_beta2 = 0.999;     ///< Adam second-moment decay
  double adam_epsilon = 1e-8;    ///< Adam denominator offset
  std::size_t batch_size = 256;  ///< transitions sampled per step
};

/**
 * @brief Policy-gradient variation: a parent team climbs dQ_1/du for a fixed number of
 * Adam steps on replay-buffer batches (PGA-ME's PG operator, extended to teams as MIQD's
 * eq. 9).
 *
 * @code{.cpp}
 * miqd::variation::PolicyGradient<> pg(team_layout);          // 100 steps, lr 1e-3
 * pg.apply(rng, parent, child, critic, buffer);                // one offspring
 * pg.apply_batch(rng, parents, children, critic, buffer, pool); // B offspring in parallel
 * @endcode
 *
 * For each step a batch (s, o) is drawn uniformly from the buffer, the joint action is
 * u = [pi_1(o_1); ...; pi_N(o_N)] from the offspring's *current* actors, and every agent's
 * actor takes one Adam step on -mean Q_1(s, u, d*) through its own action slice of dQ_1/du,
 * the others' actions coming from their own actors (paper eq. 9; Nilsson & Cully, 2021,
 * "Policy gradient assisted MAP-Elites", GECCO). `d*` is the optional target descriptor
 * of a conditioned critic (MIQD's fd*, DCG-ME's target descriptor), repeated over the
 * batch; a plain critic takes none. Each offspring starts from fresh Adam moments (as QDax
 * does since its PR #104), so offspring never influence one another.
 *
 * **Reproducibility.** Offspring i of apply_batch() draws its batches from `rng.split(i)`
 * and runs in a workspace no other offspring uses at the same time, which holds nothing
 * from one offspring to the next. The children therefore do not depend on the number of
 * threads nor on scheduling. (Unlike QDax after its PR #224, offspring do not share
 * minibatches: sharing would couple them to their order in the batch.)
 *
 * **Threads.** Q_1's forward and action gradient, most of a step's work, are computed on
 * two fixed halves of each batch's columns. The pool's overload gives each thread whole
 * offspring while they divide evenly among the threads; the offspring left over (B mod
 * threads of them) then step together, one step of all of them at a time, with their
 * halves spread over the threads. PGA-ME's three PG offspring on two threads thus take
 * about 1.7 offspring's time instead of 2 (`bench_pga_me_iteration`). Every offspring
 * computes its halves the same way on every path, so the children are the same bits
 * however the offspring are run.
 *
 * The critic and the buffer are only read, so several offspring use them concurrently;
 * neither may be modified while apply_batch() runs.
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class PolicyGradient {
 public:
  /**
   * @brief An operator for teams of the given layout.
   * @param layout each agent's actor and its slice of the flat team vector.
   * @param params hyper-parameters.
   * @throws ConfigError when `steps`, `batch_size` or the learning rate is not positive.
   */
  explicit PolicyGradient(const nn::TeamLayout& layout, PolicyGradientParams params = {})
      : shape_(std::make_shared<const rl::detail::TeamShape>(layout)), params_(params) {
    if (params_.steps == 0 || params_.batch_size == 0 || !(params_.learning_rate > 0.0)) {
      throw ConfigError("PolicyGradient: steps, batch_size and learning_rate must be positive "
                        "(got " + std::to_string(params_.steps) + ", " +
                        std::to_string(params_.batch_size) + ", " +
                        std::to_string(params_.learning_rate) + ")");
    }
  }

  /// The hyper-parameters.
  [[nodiscard]] const PolicyGradientParams& params() const noexcept { return params_; }
  /// The team layout.
  [[nodiscard]] const nn::TeamLayout& layout() const noexcept { return shape_->layout; }
  /// Size of the team's observations o, every agent's concatenated.
  [[nodiscard]] std::size_t observation_size() const noexcept { return shape_->observation_size(); }

  /**
   * @brief One offspring: `child` = `parent` after params().steps policy-gradient steps.
   * @param rng stream for the batches.
   * @param parent the parent's flat team vector.
   * @param child output, same size; may be the same span as `parent`.
   * @param critic the critic whose head Q_1 is climbed.
   * @param buffer the replay buffer batches are drawn from.
   * @param target_descriptor d* for a conditioned critic (conditioning_size values), empty
   *        for a plain critic.
   * @throws DimensionError when a size does not match the layout, the critic or the buffer.
   * @throws ConfigError when the buffer is empty or a conditioned critic gets no d*.
   */
  void apply(Rng& rng, std::span<const T> parent, std::span<T> child,
             const rl::TwinCritic<T>& critic, const rl::ReplayBuffer<T>& buffer,
             std::span<const T> target_descriptor = {}) {
    check(critic, buffer);
    if (workspaces_.empty()) workspaces_.push_back(std::make_unique<Workspace>(shape_, params_));
    run(*workspaces_.front(), rng, parent, child, critic, buffer, target_descriptor);
  }

  /**
   * @brief B independent offspring on a thread pool: column i of `children` is column i of
   * `parents` improved with the stream `rng.split(i)`.
   * @param rng root stream (not advanced; the caller advances it between iterations).
   * @param parents flat team vectors, one per column (num_parameters x B).
   * @param children output, num_parameters x B; may be the same matrix as `parents`.
   * @param critic the critic (read concurrently).
   * @param buffer the replay buffer (read concurrently).
   * @param pool the worker threads; one workspace per worker.
   * @param target_descriptors d*_i per column (conditioning_size x B), empty for a plain
   *        critic.
   */
  void apply_batch(const Rng& rng, const Eigen::Ref<const MatrixX<T>>& parents,
                   Eigen::Ref<MatrixX<T>> children, const rl::TwinCritic<T>& critic,
                   const rl::ReplayBuffer<T>& buffer, parallel::ThreadPool& pool,
                   const Eigen::Ref<const MatrixX<T>>& target_descriptors = MatrixX<T>()) {
    check_batch(parents, children, critic, buffer, target_descriptors);
    const std::size_t n = static_cast<std::size_t>(parents.cols()), threads = pool.num_threads();
    // Whole offspring per thread while they divide evenly; the ones left over (fewer than
    // the threads) step together, their critic blocks spread over the threads.
    const std::size_t together = threads > 1 ? n % threads : 0, apart = n - together;
    reserve_workspaces(threads);  // the ones left over are fewer than the threads
    if (apart > 0) {
      pool.parallel_for(apart, [&](std::size_t i, std::size_t worker) {
        run_column(*workspaces_[worker], rng, i, parents, children, critic, buffer, target_descriptors);
      });
    }
    if (together > 0) run_together(rng, apart, together, parents, children, critic, buffer, target_descriptors, pool);
  }

  /**
   * @brief As the thread-pool overload, with any parallel-for callable.
   * @tparam ForEach callable as `for_each(n, f)`, calling `f(i)` once for every i in
   *         [0, n), possibly concurrently, and returning when all are done (e.g. a
   *         wrapper around `std::for_each(std::execution::par, ...)`, or a plain loop).
   * @param rng root stream (not advanced).
   * @param parents flat team vectors, one per column.
   * @param children output, same shape; may be the same matrix as `parents`.
   * @param critic the critic (read concurrently).
   * @param buffer the replay buffer (read concurrently).
   * @param for_each the parallel loop. Workspaces are taken from a locked free list, so at
   *        most as many exist as offspring ran at once.
   * @param target_descriptors d*_i per column, empty for a plain critic.
   */
  template <class ForEach>
    requires(std::is_invocable_v<ForEach&, std::size_t, void (*)(std::size_t)> &&
             // Eigen 3.4's indexed-view operator() would accept anything: exclude matrices.
             !std::is_convertible_v<ForEach, Eigen::Ref<const MatrixX<T>>>)
  void apply_batch(const Rng& rng, const Eigen::Ref<const MatrixX<T>>& parents,
                   Eigen::Ref<MatrixX<T>> children, const rl::TwinCritic<T>& critic,
                   const rl::ReplayBuffer<T>& buffer, ForEach&& for_each,
                   const Eigen::Ref<const MatrixX<T>>& target_descriptors = MatrixX<T>()) {
    check_batch(parents, children, critic, buffer, target_descriptors);
    std::mutex mutex;
    std::vector<Workspace*> free_list;
    for (auto& w : workspaces_) free_list.push_back(w.get());
    for_each(static_cast<std::size_t>(parents.cols()), [&](std::size_t i) {
      Workspace* ws = nullptr;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (free_list.empty()) {
          workspaces_.push_back(std::make_unique<Workspace>(shape_, params_));
          free_list.push_back(workspaces_.back().get());
        }
        ws = free_list.back();
        free_list.pop_back();
      }
      try {
        run_column(*ws, rng, i, parents, children, critic, buffer, target_descriptors);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        free_list.push_back(ws);
        throw;
      }
      std::lock_guard<std::mutex> lock(mutex);
      free_list.push_back(ws);
    });
  }

  /**
   * @brief As the thread-pool overload, one offspring after the other on the caller.
   * @param rng root stream (not advanced).
   * @param parents flat team vectors, one per column.
   * @param children output, same shape; may be the same matrix as `parents`.
   * @param critic the critic.
   * @param buffer the replay buffer.
   * @param target_descriptors d*_i per column, empty for a plain critic.
   */
  void apply_batch(const Rng& rng, const Eigen::Ref<const MatrixX<T>>& parents,
                   Eigen::Ref<MatrixX<T>> children, const rl::TwinCritic<T>& critic,
                   const rl::ReplayBuffer<T>& buffer,
                   const Eigen::Ref<const MatrixX<T>>& target_descriptors = MatrixX<T>()) {
    apply_batch(
        rng, parents, children, critic, buffer,
        [](std::size_t n, const auto& f) {
          for (std::size_t i = 0; i < n; ++i) f(i);
        },
        target_descriptors);
  }

  /**
   * @brief Number of values draw_batches() writes for one offspring: params().steps
   * batches of params().batch_size transitions, each transition's s then its o.
   * @param state_size size of s. @param observation_size size of o (agents concatenated).
   */
  [[nodiscard]] std::size_t drawn_size(std::size_t state_size, std::size_t observation_size) const noexcept {
    return params_.steps * params_.batch_size * (state_size + observation_size);
  }

  /**
   * @brief The batches offspring i of apply_batch() would draw (with `root.split(i)`),
   * copied out so that another process, without the buffer, can run that offspring with
   * apply_drawn_batch(). Step k's batch is the k-th block of
   * `batch_size * (state_size + observation_size)` values: its states (column-major,
   * state_size x batch_size), then its observations.
   * @param root the root stream of apply_batch() (not advanced).
   * @param i the offspring's column in apply_batch().
   * @param buffer the replay buffer.
   * @param out drawn_size() values.
   * @throws DimensionError when `out` has another size; ConfigError when the buffer is empty.
   */
  void draw_batches(const Rng& root, std::size_t i, const rl::ReplayBuffer<T>& buffer, std::span<T> out) const {
    const auto& l = buffer.layout();
    miqd::detail::check_size("PolicyGradient::draw_batches: output", out.size(),
                             drawn_size(l.state_size, l.observation_size));
    Rng rng = root.split(i);
    rl::Batch<T> batch;
    const std::size_t n = params_.batch_size;
    T* at = out.data();
    for (std::size_t k = 0; k < params_.steps; ++k) {
      buffer.sample(batch, n, rng, rl::Fields::states | rl::Fields::observations);
      at = std::copy_n(batch.states.data(), batch.states.size(), at);
      at = std::copy_n(batch.observations.data(), batch.observations.size(), at);
    }
  }

  /**
   * @brief B offspring from batches drawn by draw_batches(): column i of `children` is the
   * child apply_batch() gives for the offspring whose batches are column i of `drawn`, bit
   * for bit (the same steps on the same values), on any number of threads.
   * @param parents flat team vectors, one per column.
   * @param children output, same shape; may be the same matrix as `parents`.
   * @param critic the critic (read concurrently).
   * @param drawn one column of drawn_size() values per offspring.
   * @param pool the worker threads.
   * @param target_descriptors d*_i per column, empty for a plain critic.
   * @throws DimensionError when a size does not match the layout, the critic or `drawn`.
   */
  void apply_drawn_batch(const Eigen::Ref<const MatrixX<T>>& parents, Eigen::Ref<MatrixX<T>> children,
                         const rl::TwinCritic<T>& critic, const Eigen::Ref<const MatrixX<T>>& drawn,
                         parallel::ThreadPool& pool,
                         const Eigen::Ref<const MatrixX<T>>& target_descriptors = MatrixX<T>()) {
    check_shapes(parents, children, critic, target_descriptors);
    const std::size_t S = critic.state_size(), O = shape_->observation_size();
    if (critic.action_size() != shape_->action_size() || drawn.cols() != parents.cols() ||
        static_cast<std::size_t>(drawn.rows()) != drawn_size(S, O)) {
      throw DimensionError("PolicyGradient::apply_drawn_batch: drawn batches " + std::to_string(drawn.rows()) +
                           "x" + std::to_string(drawn.cols()) + " must be " +
                           std::to_string(drawn_size(S, O)) + " x " + std::to_string(parents.cols()) +
                           ", and the critic's actions " + std::to_string(critic.action_size()) +
                           " the team's " + std::to_string(shape_->action_size()));
    }
    reserve_workspaces(pool.num_threads());
    const auto n = static_cast<Eigen::Index>(params_.batch_size);
    const auto s_size = static_cast<Eigen::Index>(S), o_size = static_cast<Eigen::Index>(O);
    pool.parallel_for(static_cast<std::size_t>(parents.cols()), [&](std::size_t i, std::size_t worker) {
      Workspace& ws = *workspaces_[worker];
      const auto c = static_cast<Eigen::Index>(i);
      const T* column = drawn.col(c).data();
      ws.batch.states.resize(s_size, n);
      ws.batch.observations.resize(o_size, n);
      const auto p = static_cast<std::size_t>(parents.rows());
      run_steps(ws, std::span<const T>(parents.col(c).data(), p), std::span<T>(children.col(c).data(), p), critic,
                descriptor_of(target_descriptors, c), [&](std::size_t k) {
                  const T* at = column + k * static_cast<std::size_t>(n * (s_size + o_size));
                  ws.batch.states = ConstMatrixMap<T>(at, s_size, n);
                  ws.batch.observations = ConstMatrixMap<T>(at + s_size * n, o_size, n);
                });
    });
  }

 private:
  // Q_1's part of every step is computed over this many fixed blocks of the batch's
  // columns (as the greedy actor's): the blocks of offspring that step together are spread
  // over the threads, and every offspring computes them the same way, on any path.
  static constexpr std::size_t critic_blocks = 2;

  // Everything one offspring needs, reused from one offspring to the next; its actor views
  // `params` permanently.
  struct Workspace {
    Workspace(const std::shared_ptr<const rl::detail::TeamShape>& shape,
              const PolicyGradientParams& p)
        : params(VectorX<T>::Zero(static_cast<Eigen::Index>(shape->num_parameters()))),
          actor(shape, std::span<const T>(params.data(), shape->num_parameters())),
          adam(shape->num_parameters(),
               nn::AdamParams{p.learning_rate, p.adam_beta1, p.adam_beta2, p.adam_epsilon}) {}
    VectorX<T> params;
    rl::detail::TeamBatchActor<T> actor;
    nn::Adam<T> adam;
    std::array<std::unique_ptr<rl::CriticActionGradient<T>>, critic_blocks> parts;  // one per block
    const rl::TwinCritic<T>* bound = nullptr;
    Rng rng;  // the batches' stream of an offspring stepping together with others
    rl::Batch<T> batch;
    rl::detail::ActorStepWorkspace<T> step;
    MatrixX<T> conditioning;
  };

  void reserve_workspaces(std::size_t n) {
    while (workspaces_.size() < n) workspaces_.push_back(std::make_unique<Workspace>(shape_, params_));
  }

  void check(const rl::TwinCritic<T>& critic, const rl::ReplayBuffer<T>& buffer) const {
    const auto& l = buffer.layout();
    if (critic.action_size() != shape_->action_size() || l.action_size != shape_->action_size() ||
        l.observation_size != shape_->observation_size() || l.state_size != critic.state_size()) {
      throw DimensionError(
          "PolicyGradient: team (observations " + std::to_string(shape_->observation_size()) +
          ", actions " + std::to_string(shape_->action_size()) + "), critic (state " +
          std::to_string(critic.state_size()) + ", actions " +
          std::to_string(critic.action_size()) + ") and buffer (state " +
          std::to_string(l.state_size) + ", observations " + std::to_string(l.observation_size) +
          ", actions " + std::to_string(l.action_size) + ") do not match");
    }
    if (buffer.empty()) throw ConfigError("PolicyGradient: the replay buffer is empty");
  }

  void check_batch(const Eigen::Ref<const MatrixX<T>>& parents,
                   const Eigen::Ref<MatrixX<T>>& children, const rl::TwinCritic<T>& critic,
                   const rl::ReplayBuffer<T>& buffer,
                   const Eigen::Ref<const MatrixX<T>>& descriptors) const {
    check(critic, buffer);
    check_shapes(parents, children, critic, descriptors);
  }

  void check_shapes(const Eigen::Ref<const MatrixX<T>>& parents, const Eigen::Ref<MatrixX<T>>& children,
                    const rl::TwinCritic<T>& critic, const Eigen::Ref<const MatrixX<T>>& descriptors) const {
    const auto p = static_cast<Eigen::Index>(shape_->num_parameters());
    if (parents.rows() != p || children.rows() != p || children.cols() != parents.cols()) {
      throw DimensionError("PolicyGradient::apply_batch: parents " +
                           std::to_string(parents.rows()) + "x" + std::to_string(parents.cols()) +
                           " and children " + std::to_string(children.rows()) + "x" +
                           std::to_string(children.cols()) + " must both be " +
                           std::to_string(p) + " x B");
    }
    const auto c = static_cast<Eigen::Index>(critic.conditioning_size());
    if (c > 0 && (descriptors.rows() != c || descriptors.cols() != parents.cols())) {
      throw ConfigError("PolicyGradient::apply_batch: the critic is conditioned on " +
                        std::to_string(c) + " values; target_descriptors must be " +
                        std::to_string(c) + " x " + std::to_string(parents.cols()) + ", got " +
                        std::to_string(descriptors.rows()) + "x" +
                        std::to_string(descriptors.cols()));
    }
    if (c == 0 && descriptors.size() != 0) {
      throw DimensionError("PolicyGradient::apply_batch: target descriptors given for a "
                           "critic without descriptor input");
    }
  }

  void run_column(Workspace& ws, const Rng& root, std::size_t i,
                  const Eigen::Ref<const MatrixX<T>>& parents, Eigen::Ref<MatrixX<T>>& children,
                  const rl::TwinCritic<T>& critic, const rl::ReplayBuffer<T>& buffer,
                  const Eigen::Ref<const MatrixX<T>>& descriptors) {
    const auto c = static_cast<Eigen::Index>(i);
    const auto p = static_cast<std::size_t>(parents.rows());
    Rng rng = root.split(i);
    // Columns of a column-major matrix are contiguous.
    std::span<const T> parent(parents.col(c).data(), p);
    std::span<T> child(children.col(c).data(), p);
    run(ws, rng, parent, child, critic, buffer, descriptor_of(descriptors, c));
  }

  static std::span<const T> descriptor_of(const Eigen::Ref<const MatrixX<T>>& descriptors, Eigen::Index c) {
    if (descriptors.size() == 0) return {};
    return std::span<const T>(descriptors.col(c).data(), static_cast<std::size_t>(descriptors.rows()));
  }

  void run(Workspace& ws, Rng& rng, std::span<const T> parent, std::span<T> child,
           const rl::TwinCritic<T>& critic, const rl::ReplayBuffer<T>& buffer,
           std::span<const T> d) {
    run_steps(ws, parent, child, critic, d, [&](std::size_t) {
      // The step reads s (the critic's input) and o (the actors'): only those are copied.
      buffer.sample(ws.batch, params_.batch_size, rng, rl::Fields::states | rl::Fields::observations);
    });
  }

  // Offspring first .. first + count - 1 of apply_batch(), in lockstep on `pool`: each of
  // their steps is one loop over the offspring (the last step's backward pass and Adam
  // step, then the next batch and the actors' forward) and one over their critic blocks,
  // so that even a single offspring keeps every thread busy in the critic's part, which is
  // most of a step. Offspring c runs in workspaces_[c] throughout, with its own stream.
  void run_together(const Rng& root, std::size_t first, std::size_t count, const Eigen::Ref<const MatrixX<T>>& parents,
                    Eigen::Ref<MatrixX<T>>& children, const rl::TwinCritic<T>& critic,
                    const rl::ReplayBuffer<T>& buffer, const Eigen::Ref<const MatrixX<T>>& descriptors,
                    parallel::ThreadPool& pool) {
    const auto p = static_cast<std::size_t>(parents.rows());
    for (std::size_t c = 0; c < count; ++c) {
      Workspace& ws = *workspaces_[c];
      const auto column = static_cast<Eigen::Index>(first + c);
      ws.rng = root.split(first + c);
      start(ws, std::span<const T>(parents.col(column).data(), p), critic, descriptor_of(descriptors, column));
    }
    // A lone offspring runs on the caller, its agents as tasks of their own; several run
    // as tasks, each agent after the other.
    parallel::ThreadPool* offspring = count > 1 ? &pool : nullptr;
    parallel::ThreadPool* agents = count > 1 ? nullptr : &pool;
    const std::size_t steps = params_.steps;
    for (std::size_t k = 0; k <= steps; ++k) {
      parallel::run(offspring, count, [&](std::size_t c, std::size_t) {
        Workspace& ws = *workspaces_[c];
        if (k > 0) end_step(ws, agents);
        if (k < steps) {
          buffer.sample(ws.batch, params_.batch_size, ws.rng, rl::Fields::states | rl::Fields::observations);
          begin_step(ws, agents);
        }
      });
      if (k == steps) break;
      pool.parallel_for(count * critic_blocks, [&](std::size_t t, std::size_t) {
        Workspace& ws = *workspaces_[t / critic_blocks];
        const std::size_t b = t % critic_blocks;
        rl::detail::actor_step_block(*ws.parts[b], b, ws.batch, ws.conditioning, ws.step);
      });
    }
    for (std::size_t c = 0; c < count; ++c) {
      const auto column = static_cast<Eigen::Index>(first + c);
      children.col(column) = workspaces_[c]->params;
    }
  }

  // Prepares ws for an offspring: checks, binds the critic, copies the parent, fresh Adam
  // moments, d* repeated over the batch.
  void start(Workspace& ws, std::span<const T> parent, const rl::TwinCritic<T>& critic, std::span<const T> d) {
    miqd::detail::check_size("PolicyGradient: parent", parent.size(), shape_->num_parameters());
    miqd::detail::check_size("PolicyGradient: target descriptor", d.size(), critic.conditioning_size());
    if (ws.bound != &critic) {
      for (auto& part : ws.parts) part = std::make_unique<rl::CriticActionGradient<T>>(critic);
      ws.bound = &critic;
    }
    ws.adam.reset();  // fresh moments for every offspring
    ws.params = ConstVectorMap<T>(parent.data(), static_cast<Eigen::Index>(parent.size()));
    if (!d.empty()) {
      ws.conditioning = ConstVectorMap<T>(d.data(), static_cast<Eigen::Index>(d.size()))
                            .replicate(1, static_cast<Eigen::Index>(params_.batch_size));
    } else {
      ws.conditioning.resize(0, 0);
    }
  }

  void begin_step(Workspace& ws, parallel::ThreadPool* agents = nullptr) {
    rl::detail::actor_step_begin(ws.actor, ws.batch, ws.step, shape_->action_size(), shape_->num_parameters(),
                                 critic_blocks, agents);
  }
  void end_step(Workspace& ws, parallel::ThreadPool* agents = nullptr) {
    rl::detail::actor_step_end(ws.actor, std::span<T>(ws.params.data(), shape_->num_parameters()), ws.adam,
                               ws.step, agents);
  }

  // The offspring's params().steps Adam steps on the calling thread; next_batch(k) puts
  // step k's s and o in ws.batch.
  template <class NextBatch>
  void run_steps(Workspace& ws, std::span<const T> parent, std::span<T> child, const rl::TwinCritic<T>& critic,
                 std::span<const T> d, NextBatch&& next_batch) {
    miqd::detail::check_size("PolicyGradient: child", child.size(), shape_->num_parameters());
    start(ws, parent, critic, d);
    for (std::size_t k = 0; k < params_.steps; ++k) {
      next_batch(k);
      begin_step(ws);
      for (std::size_t b = 0; b < critic_blocks; ++b) {
        rl::detail::actor_step_block(*ws.parts[b], b, ws.batch, ws.conditioning, ws.step);
      }
      end_step(ws);
    }
    VectorMap<T>(child.data(), static_cast<Eigen::Index>(child.size())) = ws.params;
  }

  std::shared_ptr<const rl::detail::TeamShape> shape_;
  PolicyGradientParams params_;
  std::vector<std::unique_ptr<Workspace>> workspaces_;
};

}  // namespace miqd::variation
