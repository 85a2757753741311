// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief rl::td_targets: the TD targets of one critic step, y = r + gamma (1 - done) V(s')
 * with V(s') from any rl::TargetValueProvider. Every critic of the library (rl::Matd3 and
 * algorithm::GradientEmitter, hence PGA-ME, QD-PG, DCG-ME and MIQD) forms its targets here.
 */
#pragma once

#include <type_traits>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::rl {

/**
 * @brief The TD targets of one critic step: `next` = V(s') from `provider`, then
 * y = r + gamma (1 - done) V(s') (TwinCritic::compute_targets).
 *
 * The Bellman arithmetic is the critic's; how V(s') is formed is the provider's (the
 * smoothed target actors of MATD3 and DCG-ME, or MIQD's maximum over archive teams, paper
 * eq. 13). With a pool, a ParallelTargetValueProvider spreads its independent work (the
 * two target heads) over it; the values are the same for any pool size and the provider
 * draws the same numbers from `rng`.
 *
 * @tparam P a TargetValueProvider.
 * @param critic the critic whose target heads bootstrap the value.
 * @param batch the transitions.
 * @param d conditioning of V(s'), conditioning_size x n (empty for a plain critic).
 * @param rewards the rewards to use, 1 x n (the batch's, or relabelled, or with an
 *        intrinsic term added).
 * @param provider computes V(s').
 * @param rng stream passed to the provider (e.g. target policy smoothing).
 * @param next scratch for V(s'), resized to 1 x n.
 * @param y output, resized to 1 x n.
 * @param pool runs the provider's independent work, or nullptr for the calling thread.
 */
template <class T, class P>
  requires TargetValueProvider<P, T>
void td_targets(TwinCritic<T>& critic, const Batch<T>& batch,
                const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& d,
                const std::type_identity_t<Eigen::Ref<const MatrixX<T>>>& rewards, P& provider, Rng& rng,
                MatrixX<T>& next, MatrixX<T>& y, parallel::ThreadPool* pool) {
  const auto n = batch.actions.cols();
  next.resize(1, n);
  y.resize(1, n);
  if constexpr (ParallelTargetValueProvider<P, T>) {
    if (pool != nullptr) {
      provider.next_values(critic, batch, d, rng, next, *pool);
    } else {
      provider.next_values(critic, batch, d, rng, next);
    }
  } else {
    provider.next_values(critic, batch, d, rng, next);
  }
  critic.compute_targets(rewards, batch.dones, next, y);
}

}  // namespace miqd::rl
