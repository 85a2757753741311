/**
 * @file
 * @brief Which archive teams bootstrap a descriptor-conditioned critic's target: the
 * CandidateTeams concept, NearestArchiveTeams (MIQD eq. 13) and RandomArchiveTeams (eq. 12).
 */
#pragma once

#include <concepts>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::algorithm {

/**
 * @brief Picks the archive teams whose target actions estimate max_u' Q(s', u', fd*).
 *
 * For `C& c`, an archive `const A& archive`, `std::span<const float> fd` (the target
 * descriptor) and `miqd::Rng& rng`:
 *
 * @code{.cpp}
 * c.cells(archive, fd, rng)   // -> std::vector<std::size_t>: occupied cells, at least one
 * @endcode
 *
 * Semantics: the cells are occupied cells of a non-empty archive; randomness only from rng.
 */
template <class C, class A>
concept CandidateTeams = requires(C& c, const A& archive, std::span<const float> fd, Rng& rng) {
  { c.cells(archive, fd, rng) } -> std::convertible_to<std::vector<std::size_t>>;
};

/**
 * @brief The N_K elites nearest the target descriptor (MIQD paper eq. 13): their actions
 * are likeliest to realise fd*, so the max over them estimates the target value best.
 */
class NearestArchiveTeams {
 public:
  /// @param count N_K, at least 1 (the paper's neighbourhood; 3 by default).
  explicit NearestArchiveTeams(std::size_t count = 3) : count_(count) {
    if (count_ == 0) throw ConfigError("NearestArchiveTeams: the count N_K must be at least 1");
  }
  /// N_K.
  [[nodiscard]] std::size_t count() const noexcept { return count_; }
  /// The min(N_K, size) elites nearest `fd`, nearest first (ties by cell index).
  template <class Archive>
  [[nodiscard]] std::vector<std::size_t> cells(const Archive& archive, std::span<const float> fd,
                                               Rng&) const {
    return archive.nearest(fd, count_);
  }

 private:
  std::size_t count_;
};

/**
 * @brief N-hat elites drawn uniformly from the archive, whatever fd* is (MIQD paper
 * eq. 12): the estimate the paper improves on with NearestArchiveTeams (its Figure 6
 * ablation). Draws are with replacement, as the archive's parent sampling.
 */
class RandomArchiveTeams {
 public:
  /// @param count N-hat, at least 1.
  explicit RandomArchiveTeams(std::size_t count = 3) : count_(count) {
    if (count_ == 0) throw ConfigError("RandomArchiveTeams: the count N-hat must be at least 1");
  }
  /// N-hat.
  [[nodiscard]] std::size_t count() const noexcept { return count_; }
  /// N-hat uniform draws among the occupied cells.
  template <class Archive>
  [[nodiscard]] std::vector<std::size_t> cells(const Archive& archive, std::span<const float>,
                                               Rng& rng) const {
    return archive.sample(rng, count_);
  }

 private:
  std::size_t count_;
};

}  // namespace miqd::algorithm
