/**
 * @file
 * @brief MAP-Elites (MA): MAP-Elites for teams of agents, as a composition over the
 * generic loop.
 *
 * Mouret & Clune, 2015, "Illuminating search spaces by mapping elites", arXiv:1504.04909;
 * extended to teams by crossing whole agents between teams (MIQD paper, eq. 16).
 */
#pragma once

#include <tuple>

#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

namespace miqd::algorithm {

/**
 * @brief Parts of MAP-Elites (MA): one genetic emitter filling the whole batch.
 *
 * @tparam Env an env::Environment.
 * @tparam Archive an archive type (archive::Grid by default, archive::Cvt also fits).
 *
 * Override one alias to compose a variant, e.g. a CVT archive:
 * @code{.cpp}
 * struct MyParts : miqd::algorithm::MapElitesParts<Env> {
 *   using archive_type = miqd::archive::Cvt;
 * };
 * using MyAlgo = miqd::algorithm::QdLoop<MyParts>;
 * @endcode
 */
template <class Env, class Archive = archive::Grid>
struct MapElitesParts {
  using environment_type = Env;                   ///< the task
  using archive_type = Archive;                   ///< the elites' container
  using emitters_type = std::tuple<GaEmitter>;    ///< crossover + Iso+LineDD, whole batch
};

/// @brief MAP-Elites (MA): QdLoop over MapElitesParts.
template <class Env, class Archive = archive::Grid>
using MapElitesMA = QdLoop<MapElitesParts<Env, Archive>>;

}  // namespace miqd::algorithm
