// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief rl::Matd3: a twin centralised critic and a greedy team actor trained together
 * from a replay buffer (MATD3), as PGA-ME trains its critic before each iteration's
 * policy-gradient variation.
 */
#pragma once

#include <cstddef>
#include <array>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/io/record.hpp>
#include <miqd/rl/greedy_actor.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/td_step.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::rl {

/// @brief Hyper-parameters of Matd3; the defaults are QDax PGA-ME's (TD3 settings).
struct Matd3Params {
  TwinCriticParams critic;           ///< the critic (256-256 ReLU, lr 3e-4, gamma 0.99, tau 0.005)
  GreedyActorParams actor;           ///< the greedy actor (lr 3e-4, tau 0.005)
  TargetSmoothingParams smoothing;   ///< target policy smoothing (0.2, clipped to 0.5)
  std::size_t batch_size = 256;      ///< transitions per step
  std::size_t policy_delay = 2;      ///< one actor step every `policy_delay` critic steps
  /**
   * Soft-update the target critic after every critic step (QDax PGA-ME) rather than only
   * with the delayed actor step (the TD3 paper). The target actors always follow the actor
   * steps.
   */
  bool critic_target_every_step = true;
};

/// @brief What one Matd3::train call did.
struct Matd3Stats {
  std::size_t critic_steps = 0;  ///< critic updates made
  std::size_t actor_steps = 0;   ///< actor updates made
  double critic_loss = 0.0;      ///< mean TD loss over the critic steps (sum of both heads)
  double actor_q = 0.0;          ///< mean of batch-mean Q_1 over the actor steps
};

/**
 * @brief MATD3 on a replay buffer: clipped double-Q TD learning of a centralised twin
 * critic, delayed deterministic policy gradients for every agent's actor, target policy
 * smoothing and Polyak-averaged targets.
 *
 * @code{.cpp}
 * miqd::rl::Matd3<> td3(state_size, team_layout, {}, rng);
 * td3.train(buffer, 300, rng);               // PGA-ME: 300 critic steps per iteration
 * auto greedy = td3.actor().parameters();    // inject as an offspring
 * // td3.critic() drives variation::PolicyGradient
 * @endcode
 *
 * Each step draws `batch_size` transitions uniformly, computes
 * y = r + gamma (1 - done) min_j Q'_j(s', clip(pi'(o') + clip(eps, +-c), -1, 1)) and takes
 * one Adam step of both critic heads on the squared TD errors; every `policy_delay`-th
 * step also takes one actor step of the greedy team on -Q_1(s, pi(o)) and soft-updates the
 * target actors (and the target critic, see Matd3Params::critic_target_every_step).
 * References: Fujimoto et al., 2018 (TD3); Ackermann et al., 2019 (MATD3); Nilsson &
 * Cully, 2021 (PGA-ME), whose QDax implementation fixes the defaults.
 *
 * For other Bellman targets (a conditioned critic, intrinsic rewards, MIQD's neighbour
 * maximum) use critic_step() with your own TargetValueProvider and conditioning.
 *
 * **On a thread pool.** The overloads of train() and critic_step() that take a
 * parallel::ThreadPool run the critic's two heads as two tasks (TwinCritic: the target
 * heads' forwards for V(s'), then each head's forward, backward, Adam step and Polyak
 * step), and the agents' target actors beside the drawing of the smoothing noise before
 * them. The steps themselves stay one chain in their order, and everything drawn from
 * `rng` (batches, smoothing noise) is drawn in the same order as without a pool, by the
 * caller or by one task; the actor step, which reads the updated Q_1 and feeds the next target, follows the
 * heads, with Q_1's forward and action gradient on the two halves of the batch as two
 * tasks (GreedyTeamActor::update). So the trained networks are bit for bit the same with
 * or without a pool and for any pool size.
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class Matd3 {
 public:
  /**
   * @brief A fresh critic and greedy actor.
   * @param state_size size of the global state s.
   * @param layout each agent's actor, in agent order.
   * @param params hyper-parameters.
   * @param rng stream for the initial weights (critic first, then actors).
   * @throws ConfigError on an invalid parameter.
   */
  Matd3(std::size_t state_size, const nn::TeamLayout& layout, Matd3Params params, Rng& rng)
      : params_(validated(std::move(params))),
        critic_(state_size, action_size_of(layout), params_.critic, rng),
        actor_(layout, params_.actor, rng),
        targets_(layout, actor_.target_parameters(), params_.smoothing) {}

  Matd3(const Matd3&) = delete;             ///< the target provider views the actor
  Matd3& operator=(const Matd3&) = delete;  ///< the target provider views the actor

  /// The hyper-parameters.
  [[nodiscard]] const Matd3Params& params() const noexcept { return params_; }
  /// The twin critic.
  [[nodiscard]] TwinCritic<T>& critic() noexcept { return critic_; }
  /// The twin critic (read-only).
  [[nodiscard]] const TwinCritic<T>& critic() const noexcept { return critic_; }
  /// The greedy team actor.
  [[nodiscard]] GreedyTeamActor<T>& actor() noexcept { return actor_; }
  /// The greedy team actor (read-only).
  [[nodiscard]] const GreedyTeamActor<T>& actor() const noexcept { return actor_; }
  /// Total critic steps taken so far.
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }

  /**
   * @brief `steps` MATD3 steps on batches drawn from `buffer`.
   * @param buffer the replay buffer (its layout must match the critic and the actors).
   * @param steps number of critic steps.
   * @param rng stream for batch sampling and smoothing noise.
   * @return losses and counts of this call.
   * The critic and the actor steps of one iteration use the same batch (as in the TD3
   * paper; QDax draws a separate one for the actor).
   * @throws ConfigError when the buffer is empty or the critic is conditioned.
   * @throws DimensionError when the buffer's layout does not match.
   */
  Matd3Stats train(const ReplayBuffer<T>& buffer, std::size_t steps, Rng& rng) {
    return train_impl(buffer, steps, rng, no_relabel, nullptr);
  }

  /**
   * @brief As train(buffer, steps, rng), the critic's heads as tasks on `pool` (the same
   * networks for any pool size; see the class).
   * @param buffer the replay buffer. @param steps number of critic steps.
   * @param rng batch sampling and smoothing noise. @param pool runs the heads.
   * @return losses and counts of this call.
   */
  Matd3Stats train(const ReplayBuffer<T>& buffer, std::size_t steps, Rng& rng,
                   parallel::ThreadPool& pool) {
    return train_impl(buffer, steps, rng, no_relabel, &pool);
  }

  /**
   * @brief As train(), with the rewards of every batch rewritten first (QD-PG's diversity
   * critic learns from a novelty reward in place of the environment's).
   * @tparam Relabel callable as `relabel(const Batch<T>& batch, MatrixX<T>& rewards)`;
   *         `rewards` holds the batch's rewards (1 x n) on entry and is used as written.
   * @param buffer the replay buffer. @param steps number of critic steps.
   * @param rng batch sampling and smoothing noise. @param relabel the reward rewriter.
   * @return losses and counts of this call.
   */
  template <class Relabel>
  Matd3Stats train(const ReplayBuffer<T>& buffer, std::size_t steps, Rng& rng, Relabel&& relabel) {
    return train_impl(buffer, steps, rng, relabel, nullptr);
  }

  /**
   * @brief As train(buffer, steps, rng, relabel), the critic's heads as tasks on `pool`
   * (relabel runs on the caller; the same networks for any pool size).
   * @tparam Relabel callable as `relabel(const Batch<T>& batch, MatrixX<T>& rewards)`.
   * @param buffer the replay buffer. @param steps number of critic steps.
   * @param rng batch sampling and smoothing noise. @param pool runs the heads.
   * @param relabel the reward rewriter.
   * @return losses and counts of this call.
   */
  template <class Relabel>
  Matd3Stats train(const ReplayBuffer<T>& buffer, std::size_t steps, Rng& rng,
                   parallel::ThreadPool& pool, Relabel&& relabel) {
    return train_impl(buffer, steps, rng, relabel, &pool);
  }

  /**
   * @brief Writes the critic, the greedy actor and the step counter (records),
   * so that train() resumes exactly after load() given the same rng state.
   * @param os binary output stream.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    critic_.save(os);
    actor_.save(os);
    io::RecordWriter w("rl.matd3", 1);
    w.put<std::uint64_t>(steps_);
    w.write(os);
  }

  /**
   * @brief Restores a state written by save() into this trainer (same sizes and params).
   * @param is binary input stream.
   * @throws FormatError on a foreign, truncated or corrupted stream.
   * @throws DimensionError when the stored sizes differ.
   */
  void load(std::istream& is) {
    critic_.load(is);
    actor_.load(is);
    io::RecordReader r = io::read_record(is, "rl.matd3", 1);
    const auto steps = r.get<std::uint64_t>();
    r.expect_end();
    steps_ = steps;
  }

  /**
   * @brief One critic update with any target value provider: y = r + gamma (1 - done) V(s')
   * and one Adam step (no target update).
   * @tparam P a TargetValueProvider.
   * @param batch the batch.
   * @param d conditioning for both Q(s, u, d) and V(s'), conditioning_size x n (empty for
   *        a plain critic).
   * @param rewards the rewards to use, 1 x n (batch.rewards, or relabelled / with an
   *        intrinsic term added).
   * @param provider computes V(s').
   * @param rng stream passed to the provider.
   * @return the TD loss before the step.
   */
  template <class P>
    requires TargetValueProvider<P, T>
  double critic_step(const Batch<T>& batch, const Eigen::Ref<const MatrixX<T>>& d,
                     const Eigen::Ref<const MatrixX<T>>& rewards, P& provider, Rng& rng) {
    return critic_step_impl(batch, d, rewards, provider, rng, nullptr, AfterUpdate::nothing);
  }

  /**
   * @brief As critic_step(batch, d, rewards, provider, rng), the critic's heads as tasks
   * on `pool`, optionally followed by the target critic's Polyak step (the same networks
   * for any pool size; see the class).
   * @tparam P a TargetValueProvider; its pool form is used when it has one
   *         (ParallelTargetValueProvider).
   * @param batch the batch. @param d conditioning (see above). @param rewards the rewards.
   * @param provider computes V(s'). @param rng stream passed to the provider.
   * @param pool runs the heads.
   * @param after AfterUpdate::soft_update_targets: also critic().soft_update_targets().
   * @return the TD loss before the step.
   */
  template <class P>
    requires TargetValueProvider<P, T>
  double critic_step(const Batch<T>& batch, const Eigen::Ref<const MatrixX<T>>& d,
                     const Eigen::Ref<const MatrixX<T>>& rewards, P& provider, Rng& rng,
                     parallel::ThreadPool& pool, AfterUpdate after = AfterUpdate::nothing) {
    return critic_step_impl(batch, d, rewards, provider, rng, &pool, after);
  }

 private:
  static constexpr auto no_relabel = [](const Batch<T>&, MatrixX<T>& r) { (void)r; };

  template <class Relabel>
  Matd3Stats train_impl(const ReplayBuffer<T>& buffer, std::size_t steps, Rng& rng,
                        Relabel& relabel, parallel::ThreadPool* pool) {
    const auto& l = buffer.layout();
    if (l.state_size != critic_.state_size() || l.action_size != critic_.action_size() ||
        l.observation_size != actor_.observation_size()) {
      throw DimensionError("Matd3::train: buffer layout (state " + std::to_string(l.state_size) +
                           ", observations " + std::to_string(l.observation_size) +
                           ", actions " + std::to_string(l.action_size) +
                           ") does not match the critic and actors");
    }
    if (critic_.conditioning_size() > 0) {
      throw ConfigError("Matd3::train: the critic is conditioned on a descriptor; train it with "
                        "critic_step() and the conditioning your method chooses");
    }
    Matd3Stats stats;
    const MatrixX<T> none;
    for (std::size_t k = 0; k < steps; ++k) {
      buffer.sample(batch_, params_.batch_size, rng);
      rewards_ = batch_.rewards;
      relabel(static_cast<const Batch<T>&>(batch_), rewards_);
      const bool actor_turn = ((steps_ + 1) % params_.policy_delay) == 0;
      // The target critic's Polyak step runs within each head's task, right after its
      // Adam step (each head's target depends on that head only).
      const AfterUpdate after = params_.critic_target_every_step || actor_turn
                                    ? AfterUpdate::soft_update_targets
                                    : AfterUpdate::nothing;
      stats.critic_loss += critic_step_impl(batch_, none, rewards_, targets_, rng, pool, after);
      ++stats.critic_steps;
      ++steps_;
      if (actor_turn) {
        stats.actor_q += actor_.update(critic_, batch_, none, pool);
        actor_.soft_update_target();
        ++stats.actor_steps;
      }
    }
    if (stats.critic_steps > 0) stats.critic_loss /= static_cast<double>(stats.critic_steps);
    if (stats.actor_steps > 0) stats.actor_q /= static_cast<double>(stats.actor_steps);
    return stats;
  }

  template <class P>
  double critic_step_impl(const Batch<T>& batch, const Eigen::Ref<const MatrixX<T>>& d,
                          const Eigen::Ref<const MatrixX<T>>& rewards, P& provider, Rng& rng,
                          parallel::ThreadPool* pool, AfterUpdate after) {
    td_targets(critic_, batch, d, rewards, provider, rng, next_values_, y_, pool);
    return critic_.update(batch.states, batch.actions, d, y_, pool, after, [] {});
  }

  static Matd3Params validated(Matd3Params p) {
    if (p.batch_size == 0 || p.policy_delay == 0) {
      throw ConfigError("Matd3: batch_size and policy_delay must be positive, got " +
                        std::to_string(p.batch_size) + " and " + std::to_string(p.policy_delay));
    }
    return p;
  }
  static std::size_t action_size_of(const nn::TeamLayout& layout) {
    std::size_t a = 0;
    for (const auto& l : layout.agents()) a += l.output_size();
    return a;
  }


  Matd3Params params_;
  TwinCritic<T> critic_;
  GreedyTeamActor<T> actor_;
  TargetActorValues<T> targets_;  // views actor_'s target parameters
  Batch<T> batch_;
  MatrixX<T> rewards_;  // the batch rewards after relabelling
  MatrixX<T> next_values_, y_;
  std::uint64_t steps_ = 0;
};

}  // namespace miqd::rl
