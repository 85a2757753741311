/**
 * @file
 * @brief PGA-MAP-Elites (MA): MAP-Elites' genetic offspring plus policy-gradient offspring
 * and a greedy team actor on a MATD3 critic.
 *
 * Nilsson & Cully, 2021, "Policy gradient assisted MAP-Elites", GECCO; extended to teams
 * with team crossover (MIQD paper eq. 16) and MATD3 critics, as the MIQD paper's baseline.
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/// @brief PGA-ME's emitters with the published shares: GA 0.5, PG 0.5 (greedy actor included).
inline std::tuple<GaEmitter, PgEmitter<>> pga_me_emitters(PgEmitterParams pg = {},
                                                        GaEmitterParams ga = {}) {
  ga.share = 1.0 - pg.share;
  return {GaEmitter(ga), PgEmitter<>(std::move(pg))};
}

/**
 * @brief Parts of PGA-MAP-Elites (MA): a genetic emitter and a policy-gradient emitter.
 *
 * @tparam Env an env::Environment.
 * @tparam Archive an archive type (archive::Grid by default).
 *
 * Build it with each emitter's share (PGA-ME: half of the batch each, the PG half
 * including the greedy actor):
 * @code{.cpp}
 * using Algo = miqd::algorithm::PgaMapElitesMA<Env>;
 * Algo algo(params, env, archive, Algo::emitters_type(pga_me_emitters()));
 * @endcode
 */
template <class Env, class Archive = archive::Grid>
struct PgaMapElitesParts {
  using environment_type = Env;                           ///< the task
  using archive_type = Archive;                           ///< the elites' container
  using emitters_type = std::tuple<GaEmitter, PgEmitter<>>; ///< GA half, PG half + greedy actor
  /// The published shares (pga_me_emitters()).
  static emitters_type default_emitters() { return pga_me_emitters(); }
};

/// @brief PGA-MAP-Elites (MA): QdLoop over PgaMapElitesParts.
template <class Env, class Archive = archive::Grid>
using PgaMapElitesMA = QdLoop<PgaMapElitesParts<Env, Archive>>;

}  // namespace miqd::algorithm
