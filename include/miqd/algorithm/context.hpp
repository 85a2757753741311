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
 *
 * Emitters read the archive (to draw parents or neighbours) but never modify it: only the
 * loop inserts, so that insertion order, and with it the archive, depends on the seed alone.
 */
template <class Archive, class Env>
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
};

}  // namespace miqd::algorithm
