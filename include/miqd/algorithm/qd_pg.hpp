/**
 * @file
 * @brief QD-PG (MA): policy-gradient offspring on a quality critic and on a diversity
 * critic trained from a novelty reward, for teams with MATD3 critics.
 *
 * Pierrot et al., 2022, "Diversity policy gradient for sample efficient quality-diversity
 * optimization", GECCO; extended to teams as the MIQD paper's baseline.
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/**
 * @brief Parts of QD-PG (MA): two policy-gradient emitters, one on the environment's
 * reward (quality) and one on the novelty of the reached states' features (diversity).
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
  using environment_type = Env;                           ///< the task
  using archive_type = Archive;                           ///< the elites' container
  using emitters_type = std::tuple<PgEmitter, PgEmitter>; ///< quality PG, diversity PG
};

/**
 * @brief QD-PG's emitters: half of each batch from the quality critic (with its greedy
 * actor), half from the diversity critic (novelty reward, no greedy actor).
 * @param quality parameters of the quality emitter (its reward is forced to extrinsic).
 * @param diversity parameters of the diversity emitter (its reward is forced to novelty).
 */
inline std::tuple<PgEmitter, PgEmitter> qd_pg_emitters(PgEmitterParams quality = {},
                                                       PgEmitterParams diversity = {}) {
  quality.reward = PgReward::extrinsic;
  diversity.reward = PgReward::novelty;
  diversity.inject_greedy_actor = false;
  diversity.share = 1.0 - quality.share;
  return {PgEmitter(std::move(quality)), PgEmitter(std::move(diversity))};
}

/// @brief QD-PG (MA): QdLoop over QdPgParts.
template <class Env, class Archive = archive::Grid>
using QdPgMA = QdLoop<QdPgParts<Env, Archive>>;

}  // namespace miqd::algorithm
