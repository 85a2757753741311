/**
 * @file
 * @brief MIQD: mutual-information-enhanced quality-diversity for teams of agents.
 *
 * The MIQD paper ("Quality-Diversity for Multi-Agent Reinforcement Learning", section 4):
 * fragment behavioural descriptors, a critic conditioned on the target descriptor
 * Q(s, u, fd*), a MINE intrinsic reward, population-based target values and a team-based
 * cross-entropy method, over the generic QD loop with MAP-Elites' genetic operators.
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/cem_emitter.hpp>
#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/miqd_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/**
 * @brief Parts of MIQD: genetic offspring (team crossover + Iso+LineDD), descriptor-
 * conditioned policy-gradient offspring, and team-CEM samples.
 *
 * @tparam Env an env::Environment.
 * @tparam Archive an archive type (archive::Grid by default).
 *
 * @code{.cpp}
 * using Algo = miqd::algorithm::Miqd<Env>;
 * Algo algo(params, env, archive, miqd::algorithm::miqd_emitters());
 * @endcode
 */
template <class Env, class Archive = archive::Grid>
struct MiqdParts {
  using environment_type = Env;   ///< the task
  using archive_type = Archive;   ///< the elites' container
  using emitters_type = std::tuple<GaEmitter, MiqdEmitter, CemEmitter>;  ///< GA, MI-PG, CEM
};

/**
 * @brief MIQD's emitters with their shares of each batch: genetic 1/4, MI-conditioned
 * policy gradient 1/2, team CEM 1/4 (for the paper's B = 8: 2, 4 and 2 teams). The paper
 * does not give the split; these shares keep PGA-ME's half of gradient offspring.
 * @param mi the gradient emitter's parameters (its share is kept).
 * @param cem the CEM emitter's parameters (its share is kept).
 * @param ga the genetic emitter's parameters (its share becomes the remainder).
 */
inline std::tuple<GaEmitter, MiqdEmitter, CemEmitter> miqd_emitters(MiqdEmitterParams mi = {},
                                                                     CemEmitterParams cem = {},
                                                                     GaEmitterParams ga = {}) {
  ga.share = 1.0 - mi.share - cem.share;
  return {GaEmitter(ga), MiqdEmitter(std::move(mi)), CemEmitter(cem)};
}

/// @brief MIQD: QdLoop over MiqdParts.
template <class Env, class Archive = archive::Grid>
using Miqd = QdLoop<MiqdParts<Env, Archive>>;

}  // namespace miqd::algorithm
