/**
 * @file
 * @brief DCG-MAP-Elites (MA): MAP-Elites' genetic offspring plus descriptor-conditioned
 * policy-gradient offspring and an injected descriptor-conditioned team actor.
 *
 * Faldor, Chalumeau, Flageat & Cully, 2023, "MAP-Elites with Descriptor-Conditioned
 * Gradients and Archive Distillation into a Single Policy", GECCO; extended to teams with
 * team crossover (MIQD paper eq. 16) and a MATD3 critic, as the MIQD paper's baseline.
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/dcg_emitter.hpp>
#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/**
 * @brief DCG-ME's emitters with QDax's DCRL-ME shares: genetic 1/2, descriptor-conditioned
 * PG 1/4 and injected conditioned actors 1/4 (for B = 8: 4, 2 and 2 teams).
 * @param dcg the gradient emitter's parameters (its share is kept).
 * @param ga the genetic emitter's parameters (its share becomes the remainder).
 */
inline std::tuple<GaEmitter, DcgEmitter> dcg_me_emitters(DcgEmitterParams dcg = {},
                                                         GaEmitterParams ga = {}) {
  ga.share = 1.0 - dcg.share;
  return {GaEmitter(ga), DcgEmitter(std::move(dcg))};
}

/**
 * @brief Parts of DCG-MAP-Elites (MA): a genetic emitter and a descriptor-conditioned
 * gradient emitter.
 *
 * @tparam Env an env::Environment.
 * @tparam Archive an archive type (archive::Grid by default).
 *
 * @code{.cpp}
 * using Algo = miqd::algorithm::DcgMapElitesMA<Env>;
 * Algo algo(params, env, archive, miqd::algorithm::dcg_me_emitters());
 * @endcode
 */
template <class Env, class Archive = archive::Grid>
struct DcgMapElitesParts {
  using environment_type = Env;                            ///< the task
  using archive_type = Archive;                            ///< the elites' container
  using emitters_type = std::tuple<GaEmitter, DcgEmitter>; ///< GA half, PG + injected actor half
  /// QDax's shares (dcg_me_emitters()).
  static emitters_type default_emitters() { return dcg_me_emitters(); }
};

/// @brief DCG-MAP-Elites (MA): QdLoop over DcgMapElitesParts.
template <class Env, class Archive = archive::Grid>
using DcgMapElitesMA = QdLoop<DcgMapElitesParts<Env, Archive>>;

}  // namespace miqd::algorithm
