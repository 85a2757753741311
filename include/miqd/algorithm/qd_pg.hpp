/**
 * @file
 * @brief QD-PG (MA): policy-gradient offspring on a quality critic and on a diversity
 * critic trained from a novelty reward, plus genetic offspring, for teams with MATD3 critics.
 *
 * Pierrot et al., 2022, "Diversity policy gradient for sample efficient quality-diversity
 * optimization", GECCO; extended to teams as the MIQD paper's baseline.
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/**
 * @brief QD-PG's emitters with QDax's shares (quality 34, diversity 33, genetic 33 of 100;
 * for B = 8: 3, 3 and 2 teams): the quality critic on r and the diversity critic on
 * novelty, each with its greedy actor injected into the batch, and team crossover +
 * Iso+LineDD.
 *
 * Both greedy actors are injected as in QDax's QDPG emitter, whose diversity emitter
 * inherits the quality emitter's emit (actor injection included); set a params'
 * `inject_greedy_actor = false` for a reading without it.
 * @param quality parameters of the quality emitter.
 * @param diversity parameters of the diversity emitter.
 * @param ga parameters of the genetic emitter.
 */
inline std::tuple<PgEmitter<>, PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>, GaEmitter> qd_pg_emitters(
    PgEmitterParams quality = {.share = 0.34}, PgEmitterParams diversity = {.share = 0.33},
    GaEmitterParams ga = {.share = 0.33}) {
  return {PgEmitter<>(std::move(quality)), PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>(std::move(diversity)),
          GaEmitter(ga)};
}

/**
 * @brief Parts of QD-PG (MA), QDax's three emitters: policy-gradient offspring on the
 * environment's reward (quality), on the novelty of the visited states' fragment
 * descriptors (diversity), and genetic offspring.
 *
 * @tparam Env an env::Environment.
 * @tparam Archive an archive type (archive::Grid by default).
 *
 * @code{.cpp}
 * using Algo = miqd::algorithm::QdPgMA<Env>;
 * Algo algo(params, env, archive, miqd::algorithm::qd_pg_emitters());
 * @endcode
 */
template <class Env, class Archive = archive::Grid>
struct QdPgParts {
  using environment_type = Env;  ///< the task
  using archive_type = Archive;  ///< the elites' container
  /// Quality PG (greedy actor included), diversity PG, genetic.
  using emitters_type =
      std::tuple<PgEmitter<>, PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>, GaEmitter>;
  /// QDax's shares, both greedy actors injected (qd_pg_emitters()).
  static emitters_type default_emitters() { return qd_pg_emitters(); }
};

/// @brief QD-PG (MA): QdLoop over QdPgParts.
template <class Env, class Archive = archive::Grid>
using QdPgMA = QdLoop<QdPgParts<Env, Archive>>;

}  // namespace miqd::algorithm
