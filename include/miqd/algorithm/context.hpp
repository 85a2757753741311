/**
 * @file
 * @brief algorithm::Context: what the generic QD loop shows its emitters each iteration.
 */
#pragma once

#include <cstddef>

#include <miqd/algorithm/phase_times.hpp>
#include <miqd/algorithm/replay_buffers.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>

namespace miqd::algorithm {

/**
 * @brief The loop's shared state, lent to emitters for one call.
 *
 * @tparam Archive the loop's archive type (an archive::Archive).
 * @tparam Env the loop's environment type (an env::Environment).
 * @tparam Evaluator the loop's evaluator type (QdLoop's `evaluator_type`); `void` for a
 *         context built outside a loop. An emitter may hand work other than episodes to an
 *         evaluator that offers it: the gradient emitters give their policy-gradient
 *         offspring to one with a `policy_gradient` member (parallel::MpiEvaluator, which
 *         spreads them over the ranks of an MPI job).
 *
 * Emitters read the archive (to draw parents or neighbours) but never modify it: only the
 * loop inserts, so that insertion order, and with it the archive, depends on the seed alone.
 */
template <class Archive, class Env, class Evaluator = void>
struct Context {
  const Archive& archive;               ///< the elites so far (read-only for emitters)
  const nn::TeamLayout& layout;         ///< where each agent's actor lives in a team vector
  const Env& environment;               ///< prototype environment (sizes; copy to roll out)
  parallel::ThreadPool& pool;           ///< workers for independent per-offspring work
  const env::RolloutOptions& rollout;   ///< how offspring are evaluated
  std::size_t iteration;                ///< 1-based index of the current iteration
  /// Where the emitters add the time of their phases (PhaseTimer); null when no one
  /// collects them (an emitter driven outside a QdLoop).
  PhaseTimes* phases = nullptr;
  /// The loop's replay buffers, shared by the emitters that store the same transitions
  /// (ReplayBuffers::acquire); null outside a QdLoop, where each emitter keeps its own.
  ReplayBuffers* replay_buffers = nullptr;
  /// The loop's evaluator; null outside a QdLoop.
  Evaluator* evaluator = nullptr;
  /// The loop's QD-score offset (QdLoop::fitness_offset()): the lowest return the task is
  /// expected to give (negative, or 0 when unknown). Spread over rollout.episode_length it is the
  /// lowest per-step reward, which DCG-ME's reward clip is offset by.
  double fitness_offset = 0.0;
};

}  // namespace miqd::algorithm
