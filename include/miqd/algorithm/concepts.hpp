/**
 * @file
 * @brief The Emitter concept: a source of offspring teams inside the generic QD loop.
 *
 * Cheap to include: no Eigen, no MuJoCo.
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <iosfwd>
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
 * ce.share()                          // -> double >= 0, this emitter's share of each batch
 * ce.needs_transitions()              // -> bool, whether observe() needs recorded transitions
 * e.prepare(ctx, rng)                 // before emitting: e.g. train a critic
 * e.emit(ctx, rng, out, first, count) // writes `count` teams into columns [first, first+count)
 * e.observe(ctx, in, r)               // after evaluation: sees ALL offspring and results
 * @endcode
 *
 * Semantics: the loop splits each batch among its emitters in proportion to their shares
 * (algorithm::apportion, largest remainder), so `count` may be 0 and shares need not add
 * up to 1; emit() writes exactly `count` columns and draws randomness only from `rng`;
 * observe() sees the whole batch (other emitters' offspring included, as PGA-MAP-Elites
 * feeds every transition to its replay buffer) and must skip invalid results. An emitter
 * whose state must survive a checkpoint also models algorithm::CheckpointedEmitter; one
 * that owns learned state built from the team layout (a replay buffer, a critic) models
 * algorithm::SetupEmitter, whose setup() the loop calls once from its constructor.
 */
template <class E, class Ctx, class Batch, class Results>
concept Emitter = requires(E& e, const E& ce, Ctx& ctx, Rng& rng, Batch& out, const Batch& in,
                           const Results& r, std::size_t n) {
  { ce.share() } -> std::convertible_to<double>;
  { ce.needs_transitions() } -> std::convertible_to<bool>;
  e.prepare(ctx, rng);
  e.emit(ctx, rng, out, n, n);
  e.observe(ctx, in, r);
};

/**
 * @brief An emitter whose state survives a checkpoint: for `const E& ce`, `E& e`,
 * `std::ostream& os` and `std::istream& is`, `ce.save(os)` writes it and `e.load(is)`
 * restores it (throwing miqd::FormatError on a truncated or foreign stream).
 *
 * QdLoop::save and QdLoop::load call these, in the order of the emitters in the bundle.
 */
template <class E>
concept CheckpointedEmitter = requires(E& e, const E& ce, std::ostream& os, std::istream& is) {
  ce.save(os);
  e.load(is);
};

/**
 * @brief An emitter that builds learned state from the loop's sizes: for `E& e`, `Ctx& ctx`
 * and `miqd::Rng& rng`, `e.setup(ctx, rng)`, called once by QdLoop's constructor with a
 * stream of the emitter's own (e.g. the initial weights of a critic).
 */
template <class E, class Ctx>
concept SetupEmitter = requires(E& e, Ctx& ctx, Rng& rng) { e.setup(ctx, rng); };

/// @brief Whether E declares a (non-template, non-overloaded) member named save or load:
/// such an emitter means to be checkpointed, and QdLoop requires CheckpointedEmitter of it.
template <class E>
concept DeclaresCheckpointHooks = requires { &E::save; } || requires { &E::load; };

}  // namespace miqd::algorithm
