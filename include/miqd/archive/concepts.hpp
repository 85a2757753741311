/**
 * @file
 * @brief The Archive concept: a MAP-Elites container of one elite per cell.
 *
 * Cheap to include: no Eigen, only the standard library and miqd/core.
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <miqd/archive/insert_status.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::archive {

/**
 * @brief Stores at most one elite (solution, fitness, descriptor) per cell of a tessellated
 * descriptor space and decides replacements by fitness (Mouret & Clune, 2015, "Illuminating
 * search spaces by mapping elites", arXiv:1504.04909; paper eq. 4).
 *
 * @tparam A the type to check.
 *
 * A solution is a flat float vector of solution_size() entries (a whole team: the agents'
 * parameter slices back to back). For `A& a`, `const A& ca`, `std::span<const float> s`
 * (a batch of solutions, each contiguous), `std::span<const double> f` (one fitness per
 * candidate), `std::span<const float> d` (descriptors, each contiguous), a cell index `c`,
 * `miqd::Rng& rng` and a count `n`, these expressions are valid:
 *
 * @code{.cpp}
 * a.add(s, f, d)           // -> std::vector<InsertStatus>, one per candidate (eq. 4)
 * ca.size()                // -> occupied cells
 * ca.capacity()            // -> number of cells
 * ca.descriptor_size()     // -> descriptor dimension
 * ca.solution_size()       // -> floats per solution
 * ca.cell_of(d)            // -> std::size_t, the cell of one descriptor (clipped to the bounds)
 * ca.occupied(c)           // -> bool
 * ca.fitness(c)            // -> double, fitness of the elite in cell c
 * ca.descriptor(c)         // -> std::span<const float>, the elite's own descriptor
 * ca.solution(c)           // -> std::span<const float>, the elite's solution
 * ca.occupied_cells()      // -> std::span<const std::size_t>, the occupied cells
 * ca.sample(rng, n)        // -> std::vector<std::size_t>, n uniform draws (with replacement)
 * ca.nearest(d, n)         // -> std::vector<std::size_t>, the n elites nearest to d
 * a.clear()                // empties every cell
 * @endcode
 *
 * Semantics (checked by tests/archive, not by the compiler): add() never lowers the fitness
 * held in a cell; a candidate enters only if its cell is empty or its fitness is strictly
 * greater; size() <= capacity(); size() is 0 after clear(); sample() returns only occupied
 * cells; add() with a non-finite fitness or descriptor throws miqd::NumericError and leaves
 * the archive unchanged.
 *
 * @see archive::Grid, archive::Cvt, archive::BasicArchive
 */
template <class A>
concept Archive = requires(A& a, const A& ca, std::span<const float> s, std::span<const double> f,
                           std::span<const float> d, std::size_t c, Rng& rng, std::size_t n) {
  { a.add(s, f, d) } -> std::same_as<std::vector<InsertStatus>>;
  { ca.size() } -> std::convertible_to<std::size_t>;
  { ca.capacity() } -> std::convertible_to<std::size_t>;
  { ca.descriptor_size() } -> std::convertible_to<std::size_t>;
  { ca.solution_size() } -> std::convertible_to<std::size_t>;
  { ca.cell_of(d) } -> std::convertible_to<std::size_t>;
  { ca.occupied(c) } -> std::same_as<bool>;
  { ca.fitness(c) } -> std::convertible_to<double>;
  { ca.descriptor(c) } -> std::same_as<std::span<const float>>;
  { ca.solution(c) } -> std::same_as<std::span<const float>>;
  { ca.occupied_cells() } -> std::same_as<std::span<const std::size_t>>;
  { ca.sample(rng, n) } -> std::same_as<std::vector<std::size_t>>;
  { ca.nearest(d, n) } -> std::same_as<std::vector<std::size_t>>;
  a.clear();
};

/**
 * @brief A division of a bounded descriptor space into numbered cells, the part in which
 * archive::Grid and archive::Cvt differ.
 *
 * @tparam T the type to check.
 *
 * For `const T& t` and `std::span<const float> d` (one descriptor of t.dims() finite
 * values): `t.num_cells()` and `t.dims()` give the sizes and `t.cell_of(d)` gives a cell in
 * [0, num_cells()), where descriptors outside the bounds belong to the nearest edge cell.
 * `T::kind_tag` (a std::uint32_t) names the tessellation in archive files.
 *
 * @see archive::GridTessellation, archive::CvtTessellation
 */
template <class T>
concept Tessellation = requires(const T& t, std::span<const float> d) {
  { T::kind_tag } -> std::convertible_to<std::uint32_t>;
  { t.num_cells() } -> std::convertible_to<std::size_t>;
  { t.dims() } -> std::convertible_to<std::size_t>;
  { t.cell_of(d) } -> std::convertible_to<std::size_t>;
};

}  // namespace miqd::archive
