// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief Target value providers: the bootstrap value V(s') of a critic's TD target, as a
 * concept (rl::TargetValueProvider) and two implementations: the smoothed target actors of
 * a team (rl::TargetActorValues, PGA-ME / MATD3) and the best of a set of teams
 * (rl::TeamSetMaxValues, MIQD's archive neighbours, paper eq. 13).
 */
#pragma once

#include <algorithm>
#include <concepts>
#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/detail/team_actor.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::rl {

/**
 * @brief Computes the bootstrap value V(s') of a batch for a critic's TD target.
 *
 * @tparam P the type to check.
 * @tparam T scalar type.
 *
 * For `P& p`, `TwinCritic<T>& critic`, `const Batch<T>& b`, a conditioning matrix `d`
 * (`critic.conditioning_size() x n`, empty for a plain critic), `Rng& rng` and a `1 x n`
 * output `v`:
 *
 * @code{.cpp}
 * p.next_values(critic, b, d, rng, v);   // v_i = V(s'_i), e.g. min_j Q'_j(s'_i, u'_i, d_i)
 * @endcode
 *
 * The TD target is then y = r + gamma (1 - done) V(s') (TwinCritic::compute_targets).
 *
 * Why the provider returns V(s') rather than only the next joint action u': the methods
 * disagree on how V is formed. PGA-ME and MATD3 evaluate min_j Q'_j at one smoothed
 * target-actor action (TargetActorValues); DCG-ME does the same with a descriptor-
 * conditioned actor; MIQD (paper eq. 13) takes max over the archive neighbours i of
 * min_j Q'_j(s', pi_i(o'), fd*), which no single u' expresses (TeamSetMaxValues). Handing
 * the provider the critic lets each form its own V with the target heads, while the
 * critic keeps the Bellman arithmetic.
 *
 * Semantics: `v` depends only on the critic's target heads, the batch's next states and
 * observations, `d` and draws from `rng`; the provider must not modify the critic's
 * online heads.
 *
 * A provider may also offer `p.next_values(critic, b, d, rng, v, pool)` with a
 * `parallel::ThreadPool& pool` (ParallelTargetValueProvider): the same values, with
 * independent work (the two target heads) spread over the pool. Matd3 calls that form when
 * it trains on a pool.
 */
template <class P, class T = Scalar>
concept TargetValueProvider =
    requires(P& p, TwinCritic<T>& critic, const Batch<T>& b,
             const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v) {
      p.next_values(critic, b, d, rng, v);
    };

/**
 * @brief A TargetValueProvider that can also use a thread pool:
 * `p.next_values(critic, b, d, rng, v, pool)` gives the same `v` (bit for bit, for any pool
 * size) as `p.next_values(critic, b, d, rng, v)` and draws the same numbers from `rng`.
 * @tparam P the type to check. @tparam T scalar type.
 */
template <class P, class T = Scalar>
concept ParallelTargetValueProvider =
    TargetValueProvider<P, T> &&
    requires(P& p, TwinCritic<T>& critic, const Batch<T>& b,
             const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v,
             parallel::ThreadPool& pool) { p.next_values(critic, b, d, rng, v, pool); };

/**
 * @brief TD3's target policy smoothing: u' = clip(pi'(o') + clip(eps, -c, c), low, high),
 * eps ~ N(0, sigma^2) per action component.
 */
struct TargetSmoothingParams {
  double noise_std = 0.2;     ///< sigma of the smoothing noise (TD3, PGA-ME: 0.2); 0 disables it
  double noise_clip = 0.5;    ///< c, bound of the noise (TD3, PGA-ME: 0.5)
  double action_low = -1.0;   ///< lower bound of every action component
  double action_high = 1.0;   ///< upper bound of every action component
};

namespace detail {
inline void check_smoothing(const TargetSmoothingParams& p) {
  if (!(p.noise_std >= 0.0) || !(p.noise_clip >= 0.0) || !(p.action_low < p.action_high)) {
    throw ConfigError("TargetSmoothingParams: need noise_std >= 0, noise_clip >= 0 and "
                      "action_low < action_high (got " + std::to_string(p.noise_std) + ", " +
                      std::to_string(p.noise_clip) + ", [" + std::to_string(p.action_low) +
                      ", " + std::to_string(p.action_high) + "])");
  }
}

// Adds clipped Gaussian noise in place and clips to the action box.
template <class T>
void smooth_actions(MatrixX<T>& u, const TargetSmoothingParams& p, Rng& rng) {
  const T lo = static_cast<T>(p.action_low), hi = static_cast<T>(p.action_high);
  if (p.noise_std > 0.0) {
    const double c = p.noise_clip;
    for (Eigen::Index i = 0; i < u.size(); ++i) {
      const double eps = std::clamp(rng.normal(0.0, p.noise_std), -c, c);
      u.data()[i] += static_cast<T>(eps);
    }
  }
  u = u.cwiseMax(lo).cwiseMin(hi);
}
}  // namespace detail

/**
 * @brief V(s') = min_j Q'_j(s', u', d) at the smoothed actions of a team's target actors
 * (TD3 / MATD3, and PGA-ME's critic training; Nilsson & Cully, 2021).
 *
 * @code{.cpp}
 * miqd::rl::TargetActorValues<> targets(team_layout, greedy.target_parameters(), {});
 * targets.next_values(critic, batch, {}, rng, v);
 * @endcode
 *
 * Agent a's target actor is fed its own next observation (rows of o' in agent order) and
 * the agents' outputs are concatenated into u'. The parameters are read in place from a
 * span (typically GreedyTeamActor::target_parameters()), which must outlive this object or
 * be replaced with rebind().
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class TargetActorValues {
 public:
  /**
   * @brief Binds to a team's target parameters.
   * @param layout each agent's actor, in agent order (input = its observation, output = its
   *        action).
   * @param target_parameters the flat team vector of target actors (agents concatenated).
   * @param smoothing target policy smoothing (see TargetSmoothingParams).
   * @throws DimensionError when the span's size does not match the layouts.
   * @throws ConfigError on invalid smoothing parameters.
   */
  TargetActorValues(const nn::TeamLayout& layout, std::span<const T> target_parameters,
                    TargetSmoothingParams smoothing = {})
      : TargetActorValues(std::make_shared<const detail::TeamShape>(layout),
                          target_parameters, smoothing) {}

  /// @cond internal
  TargetActorValues(std::shared_ptr<const detail::TeamShape> shape,
                    std::span<const T> target_parameters, TargetSmoothingParams smoothing)
      : actor_(std::move(shape), target_parameters), smoothing_(smoothing) {
    detail::check_smoothing(smoothing_);
  }
  /// @endcond

  /**
   * @brief Points the provider at another flat team vector of the same layout.
   * @param target_parameters the new parameters.
   * @throws DimensionError on a size mismatch.
   */
  void rebind(std::span<const T> target_parameters) { actor_.rebind(target_parameters); }

  /// The smoothing parameters.
  [[nodiscard]] const TargetSmoothingParams& smoothing() const noexcept { return smoothing_; }

  /**
   * @brief The smoothed target joint actions u' of a batch.
   * @param next_observations o', all agents concatenated, observation_size x n.
   * @param rng stream for the smoothing noise.
   * @param u output, action_size x n.
   */
  void next_actions(const Eigen::Ref<const MatrixX<T>>& next_observations, Rng& rng,
                    MatrixX<T>& u) {
    u.resize(static_cast<Eigen::Index>(actor_.shape().action_size()), next_observations.cols());
    actor_.forward(next_observations, u);
    detail::smooth_actions(u, smoothing_, rng);
  }

  /**
   * @brief V(s'_i) = min_j Q'_j(s'_i, u'_i, d_i) (models TargetValueProvider).
   * @param critic the critic whose target heads are evaluated.
   * @param batch the batch (next_states and next_observations are read).
   * @param d conditioning, conditioning_size x n (empty for a plain critic).
   * @param rng stream for the smoothing noise.
   * @param v output, 1 x n.
   */
  void next_values(TwinCritic<T>& critic, const Batch<T>& batch,
                   const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v) {
    next_actions(batch.next_observations, rng, u_);
    critic.target_min_q(batch.next_states, u_, d, v);
  }

  /**
   * @brief As next_values(critic, batch, d, rng, v), the two target heads as two tasks on
   * `pool` (TwinCritic::target_min_q; the same values for any pool size).
   * @param critic the critic. @param batch the batch. @param d conditioning.
   * @param rng smoothing noise (drawn on the caller, as without a pool).
   * @param v output, 1 x n. @param pool runs the heads.
   */
  void next_values(TwinCritic<T>& critic, const Batch<T>& batch,
                   const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v,
                   parallel::ThreadPool& pool) {
    next_actions(batch.next_observations, rng, u_);
    critic.target_min_q(batch.next_states, u_, d, v, pool);
  }

 private:
  detail::TeamBatchActor<T> actor_;
  TargetSmoothingParams smoothing_;
  MatrixX<T> u_;
};

/**
 * @brief V(s') = max_i min_j Q'_j(s', u'_i, d) over a set of teams i (MIQD's population-
 * based target, paper eqs. 12-13).
 *
 * @code{.cpp}
 * miqd::rl::TeamSetMaxValues<> targets(team_layout, {.noise_std = 0.0});
 * targets.set_teams({archive_team_a, archive_team_b, archive_team_c}); // e.g. N_K(fd*)
 * targets.next_values(critic, batch, fd_star, rng, v);
 * @endcode
 *
 * Approximates max_u' Q(s', u', fd*) of the Bellman equation (paper eq. 8) by the best of
 * the actions u'_i = pi_i(o') of the given teams, typically the archive elites nearest to
 * the target descriptor fd* (paper eq. 13); choosing them is the caller's job. Each
 * candidate is scored with the clipped double-Q min_j Q'_j as in MATD3. Smoothing noise is
 * applied to each candidate when `smoothing.noise_std > 0` (the paper does not say; off by
 * default here, since the candidates are already a spread of policies).
 *
 * The teams are read in place: the spans given to set_teams() must stay valid while
 * next_values() may run.
 *
 * Order of work: every candidate's actions are computed first (with a pool, one task per
 * candidate, each on its own view of its team), then the smoothing noise is drawn for each
 * candidate in team order, then each target head scores all candidates
 * (TwinCritic::target_min_q over several action sets; with a pool, the two heads are two
 * tasks), then the maximum is taken over the candidates in team order. A task computes
 * what the serial order computes, with the same code on its own objects, and every random
 * draw stays on the caller in the serial order, so the values do not depend on the pool.
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class TeamSetMaxValues {
 public:
  /**
   * @brief A provider with no teams yet.
   * @param layout each agent's actor, in agent order.
   * @param smoothing smoothing applied to every candidate's actions (noise off by default).
   */
  explicit TeamSetMaxValues(const nn::TeamLayout& layout,
                            TargetSmoothingParams smoothing = {.noise_std = 0.0})
      : shape_(std::make_shared<const detail::TeamShape>(layout)),
        smoothing_(smoothing) {
    detail::check_smoothing(smoothing_);
  }

  /**
   * @brief Sets the candidate teams (flat team vectors, read in place).
   * @param teams at least one team, each of the layouts' total size.
   * @throws DimensionError when a team has the wrong size.
   */
  void set_teams(std::vector<std::span<const T>> teams) {
    for (auto& t : teams) {
      miqd::detail::check_size("TeamSetMaxValues::set_teams: team", t.size(),
                               shape_->num_parameters());
    }
    teams_ = std::move(teams);
    // One actor view per candidate (so that their forwards can run concurrently), each
    // rebound to its team in next_values().
    while (actors_.size() < teams_.size()) actors_.emplace_back(shape_, teams_[actors_.size()]);
  }

  /// Number of candidate teams.
  [[nodiscard]] std::size_t num_teams() const noexcept { return teams_.size(); }
  /// The candidate teams, as given to set_teams().
  [[nodiscard]] std::span<const std::span<const T>> teams() const noexcept { return teams_; }

  /**
   * @brief V(s'_i) = max over teams of min_j Q'_j(s'_i, u'_i, d_i) (models
   * TargetValueProvider).
   * @param critic the critic whose target heads are evaluated.
   * @param batch the batch (next_states and next_observations are read).
   * @param d conditioning, conditioning_size x n (e.g. fd* repeated).
   * @param rng stream for the optional smoothing noise.
   * @param v output, 1 x n.
   * @throws ConfigError when no team was set.
   */
  void next_values(TwinCritic<T>& critic, const Batch<T>& batch,
                   const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v) {
    next_values_impl(critic, batch, d, rng, v, nullptr);
  }

  /**
   * @brief As next_values(critic, batch, d, rng, v), the two target heads as two tasks on
   * `pool` (the same values for any pool size; see the class).
   * @param critic the critic. @param batch the batch. @param d conditioning.
   * @param rng smoothing noise (drawn on the caller, as without a pool).
   * @param v output, 1 x n. @param pool runs the heads.
   * @throws ConfigError when no team was set.
   */
  void next_values(TwinCritic<T>& critic, const Batch<T>& batch,
                   const Eigen::Ref<const MatrixX<T>>& d, Rng& rng, Eigen::Ref<MatrixX<T>> v,
                   parallel::ThreadPool& pool) {
    next_values_impl(critic, batch, d, rng, v, &pool);
  }

 private:
  std::shared_ptr<const detail::TeamShape> shape_;
  TargetSmoothingParams smoothing_;
  std::vector<std::span<const T>> teams_;
  void next_values_impl(TwinCritic<T>& critic, const Batch<T>& batch,
                        const Eigen::Ref<const MatrixX<T>>& d, Rng& rng,
                        Eigen::Ref<MatrixX<T>> v, parallel::ThreadPool* pool) {
    if (teams_.empty()) throw ConfigError("TeamSetMaxValues::next_values: no teams set");
    const auto n = batch.next_observations.cols();
    const auto k = teams_.size();
    if (u_.size() < k) u_.resize(k);
    if (q_.size() < k) q_.resize(k);
    for (std::size_t i = 0; i < k; ++i) {
      u_[i].resize(static_cast<Eigen::Index>(shape_->action_size()), n);
      actors_[i].rebind(teams_[i]);
    }
    parallel::run(pool, k, [&](std::size_t i, std::size_t) { actors_[i].forward(batch.next_observations, u_[i]); });
    for (std::size_t i = 0; i < k; ++i) detail::smooth_actions(u_[i], smoothing_, rng);
    critic.target_min_q(batch.next_states, std::span<const MatrixX<T>>(u_.data(), k), d,
                        std::span<MatrixX<T>>(q_.data(), k), pool);
    for (std::size_t i = 0; i < k; ++i) {
      if (i == 0) {
        v = q_[i];
      } else {
        v = v.cwiseMax(q_[i]);
      }
    }
  }

  std::vector<detail::TeamBatchActor<T>> actors_;  // one per candidate
  std::vector<MatrixX<T>> u_, q_;  // each candidate's actions and min_j Q'_j
};

}  // namespace miqd::rl
