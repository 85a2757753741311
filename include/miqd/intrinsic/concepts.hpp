// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief The IntrinsicReward and TrainableIntrinsicReward concepts: per-transition bonus
 * rewards that a critic adds to (or, for some methods, uses instead of) the extrinsic one.
 *
 * Cheap to include: no Eigen, only the standard library and miqd/core. A component names
 * its batch and matrix types, so this header never needs to see them.
 */
#pragma once

#include <concepts>

#include <miqd/core/rng.hpp>

namespace miqd::intrinsic {

/**
 * @brief Computes one intrinsic reward per transition of a sampled mini-batch.
 *
 * @tparam R the type to check.
 *
 * A type models IntrinsicReward if it names `scalar_type`, `batch_type` (normally
 * `miqd::rl::Batch<scalar_type>`) and `matrix_type` (normally `miqd::MatrixX<scalar_type>`),
 * and, for `R& r`, `const batch_type& batch`, `const matrix_type& targets` and
 * `matrix_type& out`:
 *
 * @code{.cpp}
 * r.rewards(batch, targets, out)   // writes out(0, i) for every column i of batch
 * @endcode
 *
 * Semantics (checked by tests/intrinsic, not by the compiler):
 * - `out` is `1 x batch.size()` (the shape of `batch.rewards` and of a critic's output),
 *   otherwise miqd::DimensionError; nothing else is resized.
 * - `targets` holds target descriptors (e.g. MIQD's fd*, DCG-ME's d'), one per column, or
 *   a single column used for every transition; components that need none ignore it.
 * - The result depends only on the component's state, the batch and the targets: calling
 *   rewards() twice gives the same values, and it consumes no randomness.
 * - The reward is the *unscaled* term: the caller applies its weight (MIQD's lambda in
 *   y = r + lambda I(s,u;fd*) + gamma ...).
 * - Optional: `static constexpr bool reads_targets = true` says that the reward depends on
 *   `targets` (BdDistance, Mine), so that algorithm::GradientEmitter refuses, at compile
 *   time, a conditioning that gives none; `params().source` (a DescriptorSource) names the
 *   stored descriptor it reads, checked against what the emitter stores at its setup.
 *
 * @see intrinsic::None, intrinsic::BdDistance, intrinsic::Novelty, intrinsic::Mine,
 *      TrainableIntrinsicReward
 */
template <class R>
concept IntrinsicReward =
    requires {
      typename R::scalar_type;
      typename R::batch_type;
      typename R::matrix_type;
    } &&
    requires(R& r, const typename R::batch_type& batch, const typename R::matrix_type& targets,
             typename R::matrix_type& out) { r.rewards(batch, targets, out); };

/**
 * @brief An IntrinsicReward with a learned part that is trained on replay batches.
 *
 * @tparam R the type to check.
 *
 * For `R& r`, `const batch_type& batch` and `miqd::Rng& rng`:
 *
 * @code{.cpp}
 * r.train(batch, rng)   // one optimisation step; randomness only from rng
 * @endcode
 *
 * Semantics: equal states, batches and rng states give equal results. Algorithms that
 * support several intrinsic rewards detect the hook at the call site:
 * `if constexpr (TrainableIntrinsicReward<R>) r.train(batch, rng);`.
 *
 * @see intrinsic::Mine
 */
template <class R>
concept TrainableIntrinsicReward =
    IntrinsicReward<R> && requires(R& r, const typename R::batch_type& batch, Rng& rng) {
      r.train(batch, rng);
    };

}  // namespace miqd::intrinsic
