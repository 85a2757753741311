/**
 * @file
 * @brief The Emitter concept: a source of offspring teams inside the generic QD loop.
 *
 * Cheap to include: no Eigen, no MuJoCo.
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <span>

#include <miqd/core/rng.hpp>

namespace miqd::algorithm {

/**
 * @brief Produces a fixed share of each iteration's offspring and learns from the results.
 *
 * @tparam E the emitter type to check.
 * @tparam Ctx the loop's context type (algorithm::Context of the loop: archive, team
 *         layout, thread pool, iteration).
 * @tparam Batch the offspring matrix type (one flat team vector per column).
 * @tparam Results the evaluation results type (a range of env::EpisodeResult, in the same
 *         order as the offspring columns).
 *
 * For `E& e`, `const E& ce`, `Ctx& ctx`, `miqd::Rng& rng`, `Batch& out`, `const Batch& in`,
 * `const Results& r`, and offsets `first`, `count`, these expressions are valid:
 *
 * @code{.cpp}
 * ce.count(batch)                     // -> std::size_t, offspring this emitter adds per iteration
 * ce.needs_transitions()              // -> bool, whether observe() needs recorded transitions
 * e.prepare(ctx, rng)                 // before emitting: e.g. train a critic
 * e.emit(ctx, rng, out, first, count) // writes `count` teams into columns [first, first+count)
 * e.observe(ctx, in, r)               // after evaluation: sees ALL offspring and results
 * @endcode
 *
 * Semantics: emit() writes exactly `count` columns and draws randomness only from `rng`;
 * observe() sees the whole batch (other emitters' offspring included, as PGA-MAP-Elites
 * feeds every transition to its replay buffer) and must skip invalid results. An emitter
 * whose state must survive a checkpoint also provides `ce.save(std::ostream&)` and
 * `e.load(std::istream&)`; one that owns learned state built from the team layout (a
 * replay buffer, a critic) provides `e.setup(ctx, rng)`, which the loop calls once from its
 * constructor. The loop detects these hooks.
 */
template <class E, class Ctx, class Batch, class Results>
concept Emitter = requires(E& e, const E& ce, Ctx& ctx, Rng& rng, Batch& out, const Batch& in,
                           const Results& r, std::size_t n) {
  { ce.count(n) } -> std::convertible_to<std::size_t>;
  { ce.needs_transitions() } -> std::convertible_to<bool>;
  e.prepare(ctx, rng);
  e.emit(ctx, rng, out, n, n);
  e.observe(ctx, in, r);
};

}  // namespace miqd::algorithm
