/**
 * @file
 * @brief parallel::Evaluator, which evaluates a batch of teams on a thread pool with one
 * environment copy per worker; results do not depend on the number of threads.
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>

namespace miqd::parallel {

/**
 * @brief A callable that gives team i's policy: `make_policy(i)` returns (or refers to)
 * an miqd::env::JointPolicy.
 * @tparam M the callable type to check.
 */
template <class M>
concept PolicyFactory =
    std::invocable<M&, std::size_t> &&
    env::JointPolicy<std::remove_cvref_t<std::invoke_result_t<M&, std::size_t>>>;

/**
 * @brief Evaluates B teams in parallel, one episode each, B results out in order.
 *
 * @tparam E an miqd::env::Environment.
 *
 * @code{.cpp}
 * miqd::parallel::Evaluator<miqd::env::CoopPoint> evaluator(miqd::env::CoopPoint{}, 4);
 * miqd::Rng root(seed);
 * auto results = evaluator.evaluate(
 *     teams.size(), [&](std::size_t i) { return TeamPolicy(layout, teams[i]); }, root,
 *     {.record_transitions = true});
 * for (auto& r : results) if (r.valid) { ... }   // results[i] belongs to team i
 * @endcode
 *
 * Each worker thread owns a copy of the prototype environment and steps only that copy.
 * Team i's episode is run by env::evaluate with its own stream (rngs[i], or root.split(i))
 * and is reset from it, so its result depends only on the team, its stream and the
 * options: the results are bit-identical for any number of threads and equal to calling
 * env::evaluate serially. That requires, as the Environment concept states, that reset()
 * determines the initial state from the stream alone, whatever the copy ran before.
 *
 * The evaluator owns its pool or shares one given by reference (e.g. with the
 * policy-gradient updates); it must then not outlive that pool.
 */
template <env::Environment E>
class Evaluator {
 public:
  /// @brief The environment type.
  using environment_type = E;

  /**
   * @brief Builds an evaluator with its own pool of `num_threads` threads.
   * @param prototype copied once per worker.
   * @param num_threads number of threads, >= 1 (1 runs the episodes on the caller).
   * @throws miqd::ConfigError when num_threads is 0.
   */
  Evaluator(const E& prototype, std::size_t num_threads)
      : owned_(std::make_unique<ThreadPool>(num_threads)), pool_(owned_.get()) {
    make_copies(prototype);
  }

  /**
   * @brief Builds an evaluator that runs on an existing pool.
   * @param prototype copied once per worker of `pool`.
   * @param pool the pool to run on; must outlive the evaluator.
   */
  Evaluator(const E& prototype, ThreadPool& pool) : pool_(&pool) {
    make_copies(prototype);
  }

  /// @brief Number of worker threads (and environment copies).
  [[nodiscard]] std::size_t num_threads() const noexcept { return pool_->num_threads(); }

  /// @brief Worker w's environment copy (e.g. to read sizes). @param worker in [0, num_threads()).
  [[nodiscard]] const E& environment(std::size_t worker = 0) const { return envs_.at(worker); }

  /**
   * @brief Evaluates teams 0 .. n-1, team i with its own copy of rngs[i].
   *
   * @tparam M an miqd::parallel::PolicyFactory; `make_policy(i)` is called once per team,
   *         on the worker thread that runs it (so it must be safe to call concurrently
   *         for different i: typically it builds a light view over team i's parameters).
   * @param n number of teams B.
   * @param make_policy gives team i's policy.
   * @param rngs one stream per team, size n; copied, so the caller's streams do not move.
   * @param options passed to env::evaluate for every team.
   * @return n results, results[i] for team i; check EpisodeResult::valid.
   * @throws miqd::DimensionError when rngs.size() != n; any exception of a team (that of
   *         the smallest index) after all teams have run.
   */
  template <PolicyFactory M>
  std::vector<env::EpisodeResult> evaluate(std::size_t n, M&& make_policy,
                                           std::span<const Rng> rngs,
                                           const env::RolloutOptions& options = {}) {
    miqd::detail::check_size("Evaluator::evaluate: rngs (one stream per team)", rngs.size(),
                             n);
    std::vector<env::EpisodeResult> results(n);
    pool_->parallel_for(n, [&](std::size_t i, std::size_t worker) {
      Rng rng = rngs[i];
      auto&& policy = make_policy(i);
      results[i] = env::evaluate(policy, envs_[worker], rng, options);
    });
    return results;
  }

  /**
   * @brief Evaluates teams 0 .. n-1, team i with the stream root.split(i).
   *
   * @tparam M an miqd::parallel::PolicyFactory (see the other overload).
   * @param n number of teams B.
   * @param make_policy gives team i's policy.
   * @param root the batch's stream; not advanced (split() is pure), so the caller should
   *        advance or re-split it between batches to get fresh noise.
   * @param options passed to env::evaluate for every team.
   * @return n results, results[i] for team i; check EpisodeResult::valid.
   */
  template <PolicyFactory M>
  std::vector<env::EpisodeResult> evaluate(std::size_t n, M&& make_policy, const Rng& root,
                                           const env::RolloutOptions& options = {}) {
    std::vector<env::EpisodeResult> results(n);
    pool_->parallel_for(n, [&](std::size_t i, std::size_t worker) {
      Rng rng = root.split(i);
      auto&& policy = make_policy(i);
      results[i] = env::evaluate(policy, envs_[worker], rng, options);
    });
    return results;
  }

  /**
   * @brief Evaluates the columns of `teams`, column j as a nn::TeamPolicy over `layout`
   * with the stream root.split(j) (the QD loop's batch evaluation,
   * algorithm::BatchEvaluator).
   * @param layout the team layout of the columns.
   * @param teams one flat team vector per column, `layout.num_parameters()` rows.
   * @param root the batch's stream.
   * @param options passed to env::evaluate for every team.
   * @return one result per column, in column order.
   * @throws miqd::DimensionError when the rows do not match the layout.
   */
  std::vector<env::EpisodeResult> evaluate_teams(const nn::TeamLayout& layout, const MatrixX<float>& teams,
                                                 const Rng& root, const env::RolloutOptions& options = {}) {
    const auto rows = static_cast<std::size_t>(teams.rows());
    miqd::detail::check_size("Evaluator::evaluate_teams: team vector size (rows)", rows, layout.num_parameters());
    return evaluate(
        static_cast<std::size_t>(teams.cols()),
        [&](std::size_t j) {
          return nn::TeamPolicy<float>(
              layout, std::span<const float>(teams.col(static_cast<Eigen::Index>(j)).data(), rows));
        },
        root, options);
  }

 private:
  // Copy-constructs (the Environment concept does not require assignment).
  void make_copies(const E& prototype) {
    envs_.reserve(pool_->num_threads());
    for (std::size_t w = 0; w < pool_->num_threads(); ++w) envs_.emplace_back(prototype);
  }

  std::unique_ptr<ThreadPool> owned_;  // null when running on a shared pool
  ThreadPool* pool_;
  std::vector<E> envs_;                // envs_[w] is stepped only by worker w
};

}  // namespace miqd::parallel
