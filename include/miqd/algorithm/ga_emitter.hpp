/**
 * @file
 * @brief algorithm::BasicGaEmitter: MAP-Elites' genetic variation for teams (team
 * crossover, then a mutation operator), and algorithm::GaEmitter, the one with Iso+LineDD.
 */
#pragma once

#include <cmath>
#include <concepts>
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include <miqd/algorithm/context.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/variation/concepts.hpp>
#include <miqd/variation/iso_line.hpp>
#include <miqd/variation/team_crossover.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::BasicGaEmitter.
struct GaEmitterParams {
  double share = 1.0;                      ///< fraction of each batch this emitter fills (the loop apportions the batch by largest remainder)
  double crossover_probability = 0.5;      ///< chance that a child first swaps agents with a second parent (eq. 16)
  variation::TeamCrossoverParams crossover{};  ///< which agents are swapped
  variation::IsoLineParams mutation{};     ///< Iso+LineDD sigmas (PGA-ME defaults 0.005 / 0.05), for GaEmitter's IsoLine
};

/**
 * @brief Genetic offspring for teams: uniform parents from the archive, team crossover
 * (MIQD paper eq. 16) with probability `crossover_probability`, then the `Mutation`
 * operator towards a third elite.
 *
 * Each child is produced as follows: draw parents x, y and z uniformly (with replacement)
 * from the archive's occupied cells; with probability `crossover_probability` replace x by
 * the first child of TeamCrossover(x, y); then child = mutation.vary(x, z). With
 * variation::IsoLine (GaEmitter, Vassiliades & Mouret, 2018) that is x + iso * N(0, I) +
 * line * N(0, 1) * (z - x); drawing the line partner independently of the crossover
 * partner keeps the line direction non-zero on the agents that the crossover copied. With
 * variation::Gaussian it is x + sigma * N(0, I), the classic MAP-Elites operator.
 *
 * @tparam Mutation a variation::Variation (IsoLine, Gaussian or your own).
 *
 * @code{.cpp}
 * miqd::algorithm::GaEmitter ga({.share = 0.5});
 * miqd::algorithm::BasicGaEmitter<miqd::variation::Gaussian> gauss({.share = 0.5},
 *                                                                 miqd::variation::Gaussian({.sigma = 0.02}));
 * @endcode
 *
 * Models algorithm::Emitter. Stateless across iterations, so nothing to checkpoint.
 */
template <variation::Variation Mutation = variation::IsoLine>
class BasicGaEmitter {
 public:
  using mutation_type = Mutation;  ///< the operator after the crossover

  /// @param params share of the batch and variation parameters (`mutation` builds the IsoLine).
  explicit BasicGaEmitter(GaEmitterParams params = {})
    requires std::constructible_from<Mutation, variation::IsoLineParams>
      : BasicGaEmitter(params, Mutation(params.mutation)) {}

  /// @param params share of the batch and crossover. @param mutation the mutation operator.
  BasicGaEmitter(GaEmitterParams params, Mutation mutation) : p_(params), mutation_(std::move(mutation)) {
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
  /// The mutation operator.
  [[nodiscard]] const Mutation& mutation() const noexcept { return mutation_; }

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
    PhaseTimer time(ctx.phases, Phase::genetic);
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
  Mutation mutation_;
};

/// @brief MAP-Elites' genetic emitter as PGA-ME ships it: team crossover, then Iso+LineDD.
using GaEmitter = BasicGaEmitter<variation::IsoLine>;

}  // namespace miqd::algorithm
