/**
 * @file
 * @brief QD metrics of an archive: QD-score, coverage, maximum and mean fitness.
 */
#pragma once

#include <cstddef>
#include <limits>

#include <miqd/archive/concepts.hpp>

namespace miqd::archive {

/**
 * @brief The three metrics the paper reports (section 5) plus the archive's size and mean.
 */
struct Metrics {
  double qd_score = 0.0;     ///< sum over elites of (fitness - fitness_offset); 0 when empty
  double coverage = 0.0;     ///< size / capacity, in [0, 1]; 0 when empty
  double max_fitness = -std::numeric_limits<double>::infinity();  ///< best fitness; -infinity when empty
  double mean_fitness = std::numeric_limits<double>::quiet_NaN();  ///< mean fitness; NaN when empty
  std::size_t size = 0;      ///< occupied cells
  std::size_t capacity = 0;  ///< number of cells
};

/**
 * @brief Computes the QD metrics of an archive in one pass over its elites.
 *
 * The QD-score (Pugh, Soros & Stanley, 2016, "Quality diversity: a new frontier for
 * evolutionary computation", Frontiers in Robotics and AI) is the sum of the elites'
 * fitnesses. Fitness can be negative (MaMuJoCo returns often are), and then filling a new
 * cell could lower the sum; subtracting `fitness_offset`, the minimum possible fitness,
 * makes every elite count positively, as pyribs' `qd_score_offset` does (QDax instead adds
 * reward_offset x episode_length: the same with the sign flipped). An elite below the
 * offset contributes negatively; nothing is clamped.
 *
 * For an empty archive: qd_score 0, coverage 0, max_fitness -infinity, mean_fitness NaN.
 *
 * @code{.cpp}
 * auto m = miqd::archive::metrics(archive, -1000.0);
 * std::printf("%g %g %g\n", m.qd_score, m.coverage, m.max_fitness);
 * @endcode
 *
 * @tparam A an archive::Archive.
 * @param archive the archive.
 * @param fitness_offset subtracted from each elite's fitness in the QD-score; default 0.
 * @return the metrics.
 */
template <Archive A>
[[nodiscard]] Metrics metrics(const A& archive, double fitness_offset = 0.0) {
  Metrics m;
  m.size = archive.size();
  m.capacity = archive.capacity();
  double sum = 0.0;
  for (const std::size_t c : archive.occupied_cells()) {
    const double f = archive.fitness(c);
    sum += f;
    m.qd_score += f - fitness_offset;
    if (f > m.max_fitness) m.max_fitness = f;
  }
  if (m.capacity > 0) m.coverage = static_cast<double>(m.size) / static_cast<double>(m.capacity);
  if (m.size > 0) m.mean_fitness = sum / static_cast<double>(m.size);
  return m;
}

/**
 * @brief The QD-score alone: sum over elites of (fitness - fitness_offset); 0 when empty.
 * @tparam A an archive::Archive.
 * @param archive the archive.
 * @param fitness_offset the minimum possible fitness; default 0.
 */
template <Archive A>
[[nodiscard]] double qd_score(const A& archive, double fitness_offset = 0.0) {
  return metrics(archive, fitness_offset).qd_score;
}

/**
 * @brief Coverage: size / capacity (0 for an empty archive).
 * @tparam A an archive::Archive.
 * @param archive the archive.
 */
template <Archive A>
[[nodiscard]] double coverage(const A& archive) {
  return archive.capacity() == 0
             ? 0.0
             : static_cast<double>(archive.size()) / static_cast<double>(archive.capacity());
}

/**
 * @brief The best fitness in the archive; -infinity when it is empty.
 * @tparam A an archive::Archive.
 * @param archive the archive.
 */
template <Archive A>
[[nodiscard]] double max_fitness(const A& archive) {
  return metrics(archive).max_fitness;
}

}  // namespace miqd::archive
