/**
 * @file
 * @brief algorithm::GaEmitter: MAP-Elites' genetic variation for teams (team crossover, then
 * Iso+LineDD mutation).
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <span>

#include <miqd/algorithm/context.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/variation/iso_line.hpp>
#include <miqd/variation/team_crossover.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::GaEmitter.
struct GaEmitterParams {
  double share = 1.0;                      ///< fraction of each batch this emitter fills (the loop apportions the batch by largest remainder)
  double crossover_probability = 0.5;      ///< chance that a child first swaps agents with a second parent (eq. 16)
  variation::TeamCrossoverParams crossover{};  ///< which agents are swapped
  variation::IsoLineParams mutation{};     ///< Iso+LineDD sigmas (PGA-ME defaults 0.005 / 0.05)
};

/**
 * @brief Genetic offspring for teams: uniform parents from the archive, team crossover
 * (MIQD paper eq. 16) with probability `crossover_probability`, then Iso+LineDD mutation
 * (Vassiliades & Mouret, 2018) towards a third elite.
 *
 * Each child is produced as follows: draw parents x, y and z uniformly (with replacement)
 * from the archive's occupied cells; with probability `crossover_probability` replace x by
 * the first child of TeamCrossover(x, y); then child = x + iso * N(0, I) + line * N(0, 1) *
 * (z - x). Drawing the line partner independently of the crossover partner keeps the line
 * direction non-zero on the agents that the crossover copied.
 *
 * @code{.cpp}
 * miqd::algorithm::GaEmitter ga({.share = 0.5});
 * @endcode
 *
 * Models algorithm::Emitter. Stateless across iterations, so nothing to checkpoint.
 */
class GaEmitter {
 public:
  /// @param params share of the batch and variation parameters.
  explicit GaEmitter(GaEmitterParams params = {}) : p_(params), mutation_(params.mutation) {
    if (!(p_.share >= 0.0 && p_.share <= 1.0)) {
      throw ConfigError("GaEmitter: share must be in [0, 1], got " + std::to_string(p_.share));
    }
    if (!(p_.crossover_probability >= 0.0 && p_.crossover_probability <= 1.0)) {
      throw ConfigError("GaEmitter: crossover_probability must be in [0, 1], got " +
                        std::to_string(p_.crossover_probability));
    }
  }

  /// The parameters.
  [[nodiscard]] const GaEmitterParams& params() const noexcept { return p_; }

  /// This emitter's share of each batch (the loop apportions the batch, see apportion()).
  [[nodiscard]] double share() const noexcept { return p_.share; }

  /// Genetic variation learns nothing from transitions.
  [[nodiscard]] bool needs_transitions() const noexcept { return false; }

  /// Nothing to prepare.
  template <class Ctx>
  void prepare(Ctx&, Rng&) {}

  /**
   * @brief Writes `count` children into columns [first, first + count) of `out`.
   * @param ctx the loop context (archive and team layout).
   * @param rng this emitter's stream for the iteration.
   * @param out the batch, one team per column.
   * @param first first column to write. @param count number of children.
   */
  template <class Ctx>
  void emit(Ctx& ctx, Rng& rng, MatrixX<float>& out, std::size_t first, std::size_t count) {
    if (count == 0) return;
    const auto& archive = ctx.archive;
    const std::size_t size = archive.solution_size();
    variation::TeamCrossover crossover(ctx.layout.agent_offsets(), p_.crossover);
    std::vector<float> crossed(size), spare(size);
    for (std::size_t c = 0; c < count; ++c) {
      const auto parents = archive.sample(rng, 3);
      std::span<const float> x = archive.solution(parents[0]);
      if (crossover.num_agents() > 1 && rng.bernoulli(p_.crossover_probability)) {
        crossover.cross(rng, x, archive.solution(parents[1]), crossed, spare);
        x = crossed;
      }
      std::span<float> child(out.col(static_cast<Eigen::Index>(first + c)).data(), size);
      mutation_.vary(rng, x, archive.solution(parents[2]), child);
    }
  }

  /// Nothing to observe.
  template <class Ctx, class Batch, class Results>
  void observe(Ctx&, const Batch&, const Results&) {}

 private:
  GaEmitterParams p_;
  variation::IsoLine mutation_;
};

}  // namespace miqd::algorithm
