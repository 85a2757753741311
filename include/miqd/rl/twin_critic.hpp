// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief rl::TwinCritic: the twin centralised critic Q_1, Q_2 of TD3 / MATD3, optionally
 * conditioned on a descriptor, with Polyak-averaged target networks; and
 * rl::CriticActionGradient, the dQ_1/du an actor climbs.
 */
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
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
#include <miqd/nn/serialize.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/adam.hpp>

namespace miqd::rl {

/**
 * @brief Hyper-parameters of a TwinCritic; the defaults are TD3's (Fujimoto et al., 2018)
 * as used by PGA-ME in QDax and by MATD3 on MaMuJoCo.
 */
struct TwinCriticParams {
  /// Hidden layer widths of each head (QDax PGA-ME and TD3: 256, 256).
  std::vector<std::size_t> hidden_sizes{256, 256};
  /// Activation of the hidden layers; the output layer is linear.
  nn::Activation hidden_activation = nn::Activation::relu;
  /// Adam learning rate of both heads (TD3 / PGA-ME: 3e-4).
  double learning_rate = 3e-4;
  /// Adam first-moment decay.
  double adam_beta1 = 0.9;
  /// Adam second-moment decay.
  double adam_beta2 = 0.999;
  /// Adam denominator offset.
  double adam_epsilon = 1e-8;
  /// Discount gamma of the TD target (0.99).
  double gamma = 0.99;
  /// Polyak rate tau of the target networks: theta' <- tau theta + (1 - tau) theta' (0.005).
  double tau = 0.005;
  /// Multiplies the reward in the TD target (QDax `reward_scaling`, 1).
  double reward_scale = 1.0;
  /**
   * Size of the descriptor input d of a conditioned critic Q(s, u, d): the fragment
   * descriptor fd* for MIQD (paper eq. 8), the target descriptor for DCG-ME. 0 gives the
   * plain Q(s, u) of PGA-ME.
   */
  std::size_t conditioning_size = 0;
};

/// @brief What TwinCritic::update() does to each head after its Adam step.
enum class AfterUpdate {
  nothing,              ///< leave the target heads as they are
  soft_update_targets,  ///< Polyak-average the head's target, as soft_update_targets()
};

/**
 * @brief Twin centralised critic Q_j(s, u[, d]), j = 1, 2, with target networks Q'_j.
 *
 * @code{.cpp}
 * miqd::Rng rng(1);
 * miqd::rl::TwinCritic<> critic(state_size, joint_action_size, {}, rng);
 * critic.compute_targets(batch.rewards, batch.dones, next_values, y);  // r + g (1-d) V'
 * double loss = critic.update(batch.states, batch.actions, {}, y);     // one Adam step
 * critic.soft_update_targets();                                        // Polyak, tau
 * @endcode
 *
 * Each head is an MLP on the concatenated input [s; u; d] with a linear scalar output,
 * trained on the sum over heads of the mean squared TD error (as TD3 and QDax do). The
 * critic is centralised (Lowe et al., 2017, MADDPG; Ackermann et al., 2019, "Reducing
 * overestimation bias in multi-agent domains using double centralized critics", MATD3):
 * s is the global state and u the joint action of all agents. Twin heads with the
 * clipped double-Q target min_j Q'_j (Fujimoto et al., 2018, "Addressing function
 * approximation error in actor-critic methods", ICML) counter over-estimation.
 *
 * The bootstrap value V(s') of the target is not computed here: it comes from a target
 * value provider (rl/target_values.hpp), which may evaluate target_min_q() at target-actor
 * actions (PGA-ME), at a conditioned actor's actions (DCG-ME), or maximise over archive
 * neighbours (MIQD, paper eq. 13).
 *
 * Batches hold one sample per column. The passes reuse internal workspaces, so one critic
 * must not be used from two threads at once; concurrent readers (policy-gradient offspring)
 * each build their own CriticActionGradient.
 *
 * **Parallel heads.** The two heads share nothing but their input: the overloads that take
 * a parallel::ThreadPool run head 1 and head 2 as two tasks of one parallel loop (the
 * forward, backward and Adam step of update(), and the Polyak step when asked; the two
 * target forwards of target_min_q()), and combine the heads' results afterwards on the
 * caller, in head order (the loss as loss_1 + loss_2, the target as min(Q'_1, Q'_2)).
 * Each head is computed by the same code on the same network object whichever thread
 * runs it, so the results are bit for bit those of the overloads without a pool, for any
 * pool size. Those overloads run the same two tasks inline, head 1 first.
 *
 * @tparam T scalar type (float by default).
 */
template <class T = Scalar>
class TwinCritic {
 public:
  /// Scalar type.
  using scalar_type = T;
  /// Number of heads.
  static constexpr std::size_t num_heads = 2;

  /**
   * @brief Builds both heads (PyTorch-style uniform fan-in initialisation, as TD3) and
   * copies them into the targets.
   * @param state_size size of s.
   * @param action_size size of the joint action u.
   * @param params hyper-parameters (see TwinCriticParams).
   * @param rng stream for the initial weights.
   * @throws ConfigError on an invalid parameter (non-positive sizes or learning rate, tau
   *         outside (0, 1], gamma outside [0, 1]).
   */
  TwinCritic(std::size_t state_size, std::size_t action_size, TwinCriticParams params, Rng& rng)
      : state_size_(state_size), action_size_(action_size), params_(std::move(params)),
        heads_{make_head(), make_head()}, targets_{heads_[0], heads_[1]} {
    for (auto& h : heads_) nn::init_uniform_fan_in(h, rng);
    hard_update_targets();
    for (std::size_t j = 0; j < num_heads; ++j) {
      adam_.emplace_back(heads_[j].num_parameters(),
                         nn::AdamParams{params_.learning_rate, params_.adam_beta1,
                                        params_.adam_beta2, params_.adam_epsilon});
      grad_[j] = VectorX<T>::Zero(static_cast<Eigen::Index>(heads_[j].num_parameters()));
    }
  }

  /// Size of s.
  [[nodiscard]] std::size_t state_size() const noexcept { return state_size_; }
  /// Size of the joint action u.
  [[nodiscard]] std::size_t action_size() const noexcept { return action_size_; }
  /// Size of the descriptor input d (0 for a plain critic).
  [[nodiscard]] std::size_t conditioning_size() const noexcept {
    return params_.conditioning_size;
  }
  /// Size of a head's input, state_size + action_size + conditioning_size.
  [[nodiscard]] std::size_t input_size() const noexcept {
    return state_size_ + action_size_ + params_.conditioning_size;
  }
  /// The hyper-parameters.
  [[nodiscard]] const TwinCriticParams& params() const noexcept { return params_; }

  /// Online head `j` (0 or 1); its parameters are [W_1, b_1, ...] as nn::MlpLayout says.
  /// @param j head index.
  [[nodiscard]] nn::Mlp<T>& head(std::size_t j) { return heads_.at(j); }
  /// Online head `j` (read-only). @param j head index.
  [[nodiscard]] const nn::Mlp<T>& head(std::size_t j) const { return heads_.at(j); }
  /// Target head `j`. @param j head index.
  [[nodiscard]] nn::Mlp<T>& target_head(std::size_t j) { return targets_.at(j); }
  /// Target head `j` (read-only). @param j head index.
  [[nodiscard]] const nn::Mlp<T>& target_head(std::size_t j) const { return targets_.at(j); }

  /**
   * @brief Online values Q_1(s, u, d) and Q_2(s, u, d) of a batch.
   * @param s states, state_size x n.
   * @param u joint actions, action_size x n.
   * @param d descriptors, conditioning_size x n (anything empty when that size is 0).
   * @param q1 output, 1 x n. @param q2 output, 1 x n.
   * @throws DimensionError on a shape mismatch.
   */
  void q_values(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                const Eigen::Ref<const MatrixX<T>>& d, Eigen::Ref<MatrixX<T>> q1,
                Eigen::Ref<MatrixX<T>> q2) {
    assemble(s, u, d);
    check_out("TwinCritic::q_values: q1", q1);
    check_out("TwinCritic::q_values: q2", q2);
    q1 = heads_[0].forward_batch(input_);
    q2 = heads_[1].forward_batch(input_);
  }

  /**
   * @brief The clipped double-Q value min_j Q'_j(s, u, d) of the target heads.
   * @param s states. @param u joint actions. @param d descriptors (see q_values()).
   * @param out output, 1 x n.
   * @throws DimensionError on a shape mismatch.
   */
  void target_min_q(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                    const Eigen::Ref<const MatrixX<T>>& d, Eigen::Ref<MatrixX<T>> out) {
    target_min_q_impl(s, u, d, out, nullptr);
  }

  /**
   * @brief As target_min_q(s, u, d, out), the two target heads as two tasks on `pool`
   * (same result, see the class).
   * @param s states. @param u joint actions. @param d descriptors (see q_values()).
   * @param out output, 1 x n.
   * @param pool runs the heads; not one the caller is running a loop body of.
   * @throws DimensionError on a shape mismatch.
   */
  void target_min_q(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                    const Eigen::Ref<const MatrixX<T>>& d, Eigen::Ref<MatrixX<T>> out,
                    parallel::ThreadPool& pool) {
    target_min_q_impl(s, u, d, out, &pool);
  }

  /**
   * @brief min_j Q'_j(s, u_i, d) for several joint actions u_i of the same states, e.g.
   * the actions of several candidate teams (rl::TeamSetMaxValues).
   *
   * Equal, for every i, to target_min_q(s, us[i], d, outs[i]) called for i = 0, 1, ... in
   * turn: each target head evaluates the u_i in that order. With a pool the two heads are
   * two tasks of one parallel loop (see the class).
   *
   * @param s states, state_size x n.
   * @param us joint actions, each action_size x n.
   * @param d descriptors, conditioning_size x n (anything empty when that size is 0).
   * @param outs outputs, one per element of `us`, resized to 1 x n.
   * @param pool runs the heads, or nullptr to run them inline.
   * @throws DimensionError on a shape mismatch or when `outs` and `us` differ in size.
   */
  void target_min_q(const Eigen::Ref<const MatrixX<T>>& s, std::span<const MatrixX<T>> us,
                    const Eigen::Ref<const MatrixX<T>>& d, std::span<MatrixX<T>> outs,
                    parallel::ThreadPool* pool = nullptr) {
    if (outs.size() != us.size()) {
      throw DimensionError("TwinCritic::target_min_q: " + std::to_string(us.size()) +
                           " action sets but " + std::to_string(outs.size()) + " outputs");
    }
    if (inputs_.size() < us.size()) inputs_.resize(us.size());
    for (auto& h : head_values_) {
      if (h.size() < us.size()) h.resize(us.size());
    }
    for (std::size_t i = 0; i < us.size(); ++i) assemble_into(inputs_[i], s, us[i], d);
    parallel::run(pool, num_heads, [&](std::size_t j, std::size_t) {
      for (std::size_t i = 0; i < us.size(); ++i) {
        head_values_[j][i] = targets_[j].forward_batch(inputs_[i]);
      }
    });
    for (std::size_t i = 0; i < us.size(); ++i) {
      outs[i] = head_values_[0][i];
      outs[i] = outs[i].cwiseMin(head_values_[1][i]);
    }
  }

  /**
   * @brief TD targets y = reward_scale r + gamma (1 - done) V(s') (TD3's Bellman target;
   * paper eq. 8 with V from a target value provider).
   * @param rewards r, 1 x n (intrinsic terms already added by the caller, e.g. MIQD's
   *        mutual-information reward).
   * @param dones 1 where s' is terminal, else 0; 1 x n.
   * @param next_values V(s'), 1 x n.
   * @param y output, 1 x n.
   * @throws DimensionError when the shapes differ.
   */
  void compute_targets(const Eigen::Ref<const MatrixX<T>>& rewards,
                       const Eigen::Ref<const MatrixX<T>>& dones,
                       const Eigen::Ref<const MatrixX<T>>& next_values,
                       Eigen::Ref<MatrixX<T>> y) const {
    const auto n = rewards.cols();
    for (const auto* m : {&dones, &next_values}) {
      if (m->rows() != 1 || m->cols() != n) {
        throw DimensionError("TwinCritic::compute_targets: expected 1 x " + std::to_string(n) +
                             " dones and next values, got " + std::to_string(m->rows()) + "x" +
                             std::to_string(m->cols()));
      }
    }
    if (rewards.rows() != 1 || y.rows() != 1 || y.cols() != n) {
      throw DimensionError("TwinCritic::compute_targets: rewards and y must be 1 x n");
    }
    const T gamma = static_cast<T>(params_.gamma);
    const T scale = static_cast<T>(params_.reward_scale);
    y.array() = scale * rewards.array() + gamma * (T(1) - dones.array()) * next_values.array();
  }

  /**
   * @brief One Adam step of both heads on L = (1/n) sum_i sum_j (Q_j(s_i, u_i, d_i) - y_i)^2.
   * @param s states. @param u joint actions. @param d descriptors (see q_values()).
   * @param y TD targets, 1 x n (compute_targets()); treated as constants.
   * @return the loss before the step.
   * @throws DimensionError on a shape mismatch.
   */
  double update(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                const Eigen::Ref<const MatrixX<T>>& d, const Eigen::Ref<const MatrixX<T>>& y) {
    return update_impl(s, u, d, y, nullptr, AfterUpdate::nothing, [] {});
  }

  /**
   * @brief As update(s, u, d, y), the two heads as two tasks on `pool` (same result, see
   * the class), optionally followed by each head's Polyak step within its task.
   * @param s states. @param u joint actions. @param d descriptors (see q_values()).
   * @param y TD targets, 1 x n.
   * @param pool runs the heads; not one the caller is running a loop body of.
   * @param after AfterUpdate::soft_update_targets: then theta'_j <- tau theta_j +
   *        (1 - tau) theta'_j with params().tau, as soft_update_targets() after update().
   * @return the loss before the step.
   * @throws DimensionError on a shape mismatch.
   */
  double update(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                const Eigen::Ref<const MatrixX<T>>& d, const Eigen::Ref<const MatrixX<T>>& y,
                parallel::ThreadPool& pool, AfterUpdate after = AfterUpdate::nothing) {
    return update_impl(s, u, d, y, &pool, after, [] {});
  }

  /**
   * @brief As update(s, u, d, y, pool, after), with `beside()` as one more task of the same
   * parallel loop: work independent of this critic that can overlap its heads (MIQD trains
   * its MINE estimator there). It runs first, before head 1 when there is no pool.
   * @tparam Beside callable as `beside()`; it must not use this critic.
   * @param s states. @param u joint actions. @param d descriptors (see q_values()).
   * @param y TD targets, 1 x n.
   * @param pool runs the tasks, or nullptr to run them inline.
   * @param after what each head does after its Adam step.
   * @param beside the extra task. If it throws, the heads still take their steps and the
   *        exception is rethrown afterwards.
   * @return the loss before the step.
   * @throws DimensionError on a shape mismatch.
   */
  template <class Beside>
  double update(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                const Eigen::Ref<const MatrixX<T>>& d, const Eigen::Ref<const MatrixX<T>>& y,
                parallel::ThreadPool* pool, AfterUpdate after, Beside&& beside) {
    return update_impl(s, u, d, y, pool, after, beside);
  }

  /**
   * @brief Polyak averaging of both target heads: theta'_j <- tau theta_j + (1 - tau) theta'_j.
   * @param tau the rate; params().tau when negative (the default).
   */
  void soft_update_targets(double tau = -1.0) {
    for (std::size_t j = 0; j < num_heads; ++j) soft_update_target(j, tau);
  }

  /// Copies the online heads into the targets (tau = 1).
  void hard_update_targets() {
    for (std::size_t j = 0; j < num_heads; ++j) targets_[j].set_parameters(heads_[j].parameter_span());
  }

  /// Number of Adam steps taken so far (update() calls).
  [[nodiscard]] std::uint64_t updates() const noexcept { return adam_[0].steps(); }

  /**
   * @brief Writes the sizes (an `rl.twin_critic` record), both heads, both targets and
   * both Adam states (their nn records), so that training resumes exactly after load().
   * @param os binary output stream.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    io::RecordWriter w("rl.twin_critic", 1);
    w.put<std::uint64_t>(state_size_);
    w.put<std::uint64_t>(action_size_);
    w.put<std::uint64_t>(params_.conditioning_size);
    w.write(os);
    for (std::size_t j = 0; j < num_heads; ++j) nn::save(os, heads_[j]);
    for (std::size_t j = 0; j < num_heads; ++j) nn::save(os, targets_[j]);
    for (std::size_t j = 0; j < num_heads; ++j) nn::save(os, adam_[j]);
  }

  /**
   * @brief Restores a critic written by save() into this one, which must have the same
   * sizes and head layouts (build it with the same TwinCriticParams).
   * @param is binary input stream.
   * @throws FormatError on a foreign, truncated or corrupted stream.
   * @throws DimensionError when the stored sizes or layouts differ from this critic's.
   */
  void load(std::istream& is) {
    io::RecordReader r = io::read_record(is, "rl.twin_critic", 1);
    const auto s = r.get<std::uint64_t>(), a = r.get<std::uint64_t>(), c = r.get<std::uint64_t>();
    r.expect_end();
    if (s != state_size_ || a != action_size_ || c != params_.conditioning_size) {
      throw DimensionError("record 'rl.twin_critic': stored critic has state " + std::to_string(s) +
                           ", actions " + std::to_string(a) + ", conditioning " +
                           std::to_string(c) + "; this one " + std::to_string(state_size_) +
                           ", " + std::to_string(action_size_) + ", " +
                           std::to_string(params_.conditioning_size));
    }
    for (std::size_t j = 0; j < num_heads; ++j) nn::load(is, heads_[j]);
    for (std::size_t j = 0; j < num_heads; ++j) nn::load(is, targets_[j]);
    for (std::size_t j = 0; j < num_heads; ++j) nn::load(is, adam_[j]);
  }

 private:
  nn::Mlp<T> make_head() const {
    if (state_size_ + action_size_ == 0 || action_size_ == 0) {
      throw ConfigError("TwinCritic: action_size must be positive, got " +
                        std::to_string(action_size_));
    }
    if (!(params_.learning_rate > 0.0)) {
      throw ConfigError("TwinCritic: learning_rate must be positive, got " +
                        std::to_string(params_.learning_rate));
    }
    if (!(params_.tau > 0.0 && params_.tau <= 1.0)) {
      throw ConfigError("TwinCritic: tau must be in (0, 1], got " + std::to_string(params_.tau));
    }
    if (!(params_.gamma >= 0.0 && params_.gamma <= 1.0)) {
      throw ConfigError("TwinCritic: gamma must be in [0, 1], got " +
                        std::to_string(params_.gamma));
    }
    std::vector<std::size_t> sizes{input_size()};
    std::vector<nn::Activation> acts;
    for (auto h : params_.hidden_sizes) {
      sizes.push_back(h);
      acts.push_back(params_.hidden_activation);
    }
    sizes.push_back(1);
    acts.push_back(nn::Activation::identity);
    return nn::Mlp<T>(std::move(sizes), std::move(acts));  // validates the widths
  }

  // Polyak step of target head j.
  void soft_update_target(std::size_t j, double tau) {
    const T t = static_cast<T>(tau < 0 ? params_.tau : tau);
    auto target = targets_[j].parameters();
    target = t * heads_[j].parameters() + (T(1) - t) * target;
  }

  void target_min_q_impl(const Eigen::Ref<const MatrixX<T>>& s,
                         const Eigen::Ref<const MatrixX<T>>& u,
                         const Eigen::Ref<const MatrixX<T>>& d, Eigen::Ref<MatrixX<T>> out,
                         parallel::ThreadPool* pool) {
    assemble(s, u, d);
    check_out("TwinCritic::target_min_q: out", out);
    for (auto& h : head_values_) {
      if (h.empty()) h.resize(1);
    }
    parallel::run(pool, num_heads, [&](std::size_t j, std::size_t) {
      head_values_[j][0] = targets_[j].forward_batch(input_);
    });
    out = head_values_[0][0];
    out = out.cwiseMin(head_values_[1][0]);
  }

  // Forward, backward and Adam step of head j on input_ (then its Polyak step when asked);
  // returns its mean squared TD error.
  double update_head(std::size_t j, const Eigen::Ref<const MatrixX<T>>& y, AfterUpdate after) {
    const auto n = input_.cols();
    const auto q = heads_[j].forward_batch(input_);
    MatrixX<T>& err = err_[j];
    err = q - y;
    const double loss = static_cast<double>(err.squaredNorm()) / static_cast<double>(n);
    err *= T(2) / static_cast<T>(n);  // dL/dQ_j
    heads_[j].backward(err, grad_[j]);
    adam_[j].step(heads_[j].parameter_span(), span_of(grad_[j]));
    if (after == AfterUpdate::soft_update_targets) soft_update_target(j, -1.0);
    return loss;
  }

  template <class Beside>
  double update_impl(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                     const Eigen::Ref<const MatrixX<T>>& d, const Eigen::Ref<const MatrixX<T>>& y,
                     parallel::ThreadPool* pool, AfterUpdate after, Beside&& beside) {
    assemble(s, u, d);
    check_out("TwinCritic::update: y", y);
    std::array<double, num_heads> losses{};
    parallel::run(pool, num_heads + 1, [&](std::size_t i, std::size_t) {
      if (i == 0) {
        beside();
      } else {
        losses[i - 1] = update_head(i - 1, y, after);
      }
    });
    double loss = 0.0;
    for (std::size_t j = 0; j < num_heads; ++j) loss += losses[j];
    return loss;
  }

  void assemble(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                const Eigen::Ref<const MatrixX<T>>& d) {
    assemble_into(input_, s, u, d);
  }

  // [s; u; d] into `input`, after checking the shapes.
  void assemble_into(MatrixX<T>& input, const Eigen::Ref<const MatrixX<T>>& s,
                     const Eigen::Ref<const MatrixX<T>>& u, const Eigen::Ref<const MatrixX<T>>& d) {
    const auto n = u.cols();
    auto check = [n](const char* what, const Eigen::Ref<const MatrixX<T>>& m, std::size_t rows) {
      if (static_cast<std::size_t>(m.rows()) != rows || m.cols() != n) {
        throw DimensionError(std::string("TwinCritic: ") + what + " is " +
                             std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                             ", expected " + std::to_string(rows) + "x" + std::to_string(n));
      }
    };
    check("states", s, state_size_);
    check("actions", u, action_size_);
    const std::size_t c = params_.conditioning_size;
    if (c > 0 || d.size() > 0) check("descriptors", d, c);
    if (input.cols() != n) input.resize(static_cast<Eigen::Index>(input_size()), n);
    const auto S = static_cast<Eigen::Index>(state_size_);
    const auto A = static_cast<Eigen::Index>(action_size_);
    input.topRows(S) = s;
    input.middleRows(S, A) = u;
    if (c > 0) input.bottomRows(static_cast<Eigen::Index>(c)) = d;
  }

  void check_out(const char* what, const Eigen::Ref<const MatrixX<T>>& m) const {
    if (m.rows() != 1 || m.cols() != input_.cols()) {
      throw DimensionError(std::string(what) + " is " + std::to_string(m.rows()) + "x" +
                           std::to_string(m.cols()) + ", expected 1x" +
                           std::to_string(input_.cols()));
    }
  }

  static std::span<const T> span_of(const VectorX<T>& v) {
    return {v.data(), static_cast<std::size_t>(v.size())};
  }


  std::size_t state_size_;
  std::size_t action_size_;
  TwinCriticParams params_;
  std::array<nn::Mlp<T>, num_heads> heads_;
  std::array<nn::Mlp<T>, num_heads> targets_;
  std::vector<nn::Adam<T>> adam_;  // one per head
  std::array<VectorX<T>, num_heads> grad_;
  MatrixX<T> input_;  // [s; u; d] of the current batch
  std::vector<MatrixX<T>> inputs_;  // [s; u_i; d] of several action sets (target_min_q)
  std::array<MatrixX<T>, num_heads> err_;  // 1 x n scratch of each head
  std::array<std::vector<MatrixX<T>>, num_heads> head_values_;  // Q'_j of each action set
};

/**
 * @brief dQ_1(s, u, d)/du for a batch: the action gradient an actor climbs (TD3 actor
 * step; paper eq. 9).
 *
 * @code{.cpp}
 * miqd::rl::CriticActionGradient<> grad(critic);   // one per thread
 * grad.compute(batch.states, actions, d, dq_du);   // dq_du: action_size x n
 * @endcode
 *
 * Reads the critic's online head Q_1 in place (a non-owning view: later critic updates are
 * seen, and the critic must outlive this object) with its own workspace, so that several
 * threads can each hold one and differentiate the same critic concurrently while nobody
 * trains it. Only Q_1 is used, as in TD3.
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class CriticActionGradient {
 public:
  /// @param critic the critic whose head Q_1 is differentiated.
  explicit CriticActionGradient(const TwinCritic<T>& critic)
      : q1_(critic.head(0)), state_size_(critic.state_size()),
        action_size_(critic.action_size()), conditioning_size_(critic.conditioning_size()) {}

  /**
   * @brief Writes dQ_1/du (per sample, not averaged) and returns the batch mean of Q_1.
   * @param s states, state_size x n.
   * @param u joint actions where the gradient is taken, action_size x n.
   * @param d descriptors, conditioning_size x n (empty when that size is 0).
   * @param dq_du output, action_size x n.
   * @return mean over the batch of Q_1(s, u, d).
   * @throws DimensionError on a shape mismatch.
   */
  double compute(const Eigen::Ref<const MatrixX<T>>& s, const Eigen::Ref<const MatrixX<T>>& u,
                 const Eigen::Ref<const MatrixX<T>>& d, Eigen::Ref<MatrixX<T>> dq_du) {
    const auto n = u.cols();
    const auto S = static_cast<Eigen::Index>(state_size_);
    const auto A = static_cast<Eigen::Index>(action_size_);
    const auto C = static_cast<Eigen::Index>(conditioning_size_);
    if (s.rows() != S || s.cols() != n || u.rows() != A || dq_du.rows() != A ||
        dq_du.cols() != n || (C > 0 && (d.rows() != C || d.cols() != n)) ||
        (C == 0 && d.size() != 0)) {
      throw DimensionError("CriticActionGradient::compute: expected s " + std::to_string(S) +
                           "xn, u and dq_du " + std::to_string(A) + "xn, d " +
                           std::to_string(C) + "xn with n = " + std::to_string(n));
    }
    if (input_.cols() != n) {
      input_.resize(S + A + C, n);
      dx_.resize(S + A + C, n);
      ones_ = MatrixX<T>::Ones(1, n);
    }
    input_.topRows(S) = s;
    input_.middleRows(S, A) = u;
    if (C > 0) input_.bottomRows(C) = d;
    const double mean_q = static_cast<double>(q1_.forward_batch(input_).mean());
    q1_.backward_input(ones_, dx_);
    dq_du = dx_.middleRows(S, A);
    return mean_q;
  }

 private:
  nn::ConstMlpView<T> q1_;
  std::size_t state_size_, action_size_, conditioning_size_;
  MatrixX<T> input_, dx_, ones_;
};

}  // namespace miqd::rl
