/**
 * @file
 * @brief The Variation and Mutation concepts: operators that make an offspring team from
 * parent teams.
 *
 * Cheap to include: no Eigen, only the standard library and miqd/core.
 */
#pragma once

#include <concepts>
#include <span>

#include <miqd/core/rng.hpp>

namespace miqd::variation {

/**
 * @brief Makes one child from two parents, all flat parameter vectors of equal size.
 *
 * @tparam V the type to check.
 *
 * For `const V& v`, `miqd::Rng& rng`, `std::span<const float> x, y` (the parents) and
 * `std::span<float> child`:
 *
 * @code{.cpp}
 * v.vary(rng, x, y, child)   // writes child; randomness only from rng
 * @endcode
 *
 * Semantics (checked by tests/variation): sizes must all be equal, otherwise
 * miqd::DimensionError; equal rng states give equal children; `child` may be the same span
 * as `x` (in place) but must not otherwise overlap a parent. Operators that need one parent
 * only (variation::Gaussian) ignore `y`.
 *
 * @see variation::TeamCrossover, variation::IsoLine, variation::Gaussian
 */
template <class V>
concept Variation = requires(const V& v, Rng& rng, std::span<const float> x,
                             std::span<const float> y, std::span<float> child) {
  v.vary(rng, x, y, child);
};

/**
 * @brief Makes one child from one parent.
 *
 * @tparam M the type to check.
 *
 * @code{.cpp}
 * m.mutate(rng, x, child)    // child and x of equal size; child may be x itself
 * @endcode
 *
 * @see variation::Gaussian
 */
template <class M>
concept Mutation = requires(const M& m, Rng& rng, std::span<const float> x,
                            std::span<float> child) {
  m.mutate(rng, x, child);
};

}  // namespace miqd::variation
