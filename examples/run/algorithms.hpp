// The algorithms and archives miqd-run offers, built in one place: by the program, and by
// the test suite, which runs every combination for two iterations.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>

#ifdef MIQD_RUN_MPI
#include "run/mpi.hpp"
#endif

namespace run {

#ifndef MIQD_RUN_MPI
/// The loop type miqd-run runs for the alias `Algo`: the alias itself (miqd-run-mpi
/// evaluates the same bundle over MPI, see run/mpi.hpp).
template <class Algo>
struct run_loop {
  using type = Algo;
};
#endif
/// Shorthand for run_loop<Algo>::type.
template <class Algo>
using run_loop_t = typename run_loop<Algo>::type;

/// An algorithm miqd-run offers: its --algo name and one line of description.
struct AlgorithmInfo {
  std::string name;         ///< the --algo value
  std::string description;  ///< what it is, in one line (shown by --list)
};

/// The algorithms miqd-run accepts, in the order --list shows them.
inline const std::vector<AlgorithmInfo>& algorithms() {
  static const std::vector<AlgorithmInfo> all = {
      {"map-elites", "MAP-Elites for teams: team crossover then Iso+LineDD mutation, no critic"},
      {"pga-me", "PGA-MAP-Elites: half genetic, half policy-gradient offspring from a MATD3 critic Q(s,u)"},
      {"qd-pg", "QD-PG: reward and novelty policy gradients (two MATD3 critics) plus genetic offspring"},
      {"dcg-me", "DCG-MAP-Elites (GECCO 2023): genetic and descriptor-conditioned PG offspring of a critic Q(s,u|d')"},
      {"dcrl-me", "DCRL-ME: DCG-MAP-Elites whose conditioned actor is also injected into the batch"},
      {"miqd", "MIQD: fragment descriptors, a critic Q(s,u,fd), a MINE mutual-information reward, team CEM"},
      {"miqd-episode-descriptor", "MIQD with full-episode descriptors instead of fragments (paper Figure 3)"},
      {"miqd-no-mi", "MIQD without the mutual-information reward (paper Figure 5)"},
      {"miqd-random-policies", "MIQD with N-hat random archive teams in the target values, eq. 12 (paper Figure 6)"}};
  return all;
}

/// The algorithm names miqd-run accepts, in the order --list shows them.
inline const std::vector<std::string>& algorithm_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& a : algorithms()) n.push_back(a.name);
    return n;
  }();
  return names;
}

/// Emitter hyper-parameters of every algorithm; the library's defaults unless set.
struct EmitterSettings {
  miqd::algorithm::GaEmitterParams ga{};      ///< the genetic emitter of every algorithm (its share is the algorithm's)
  miqd::algorithm::PgEmitterParams pg{};      ///< PGA-ME's PG emitter and both QD-PG emitters (QD-PG's shares are its own)
  miqd::algorithm::DcgEmitterParams dcg = miqd::algorithm::DcgEmitterParams::dcg_me();    ///< DCG-ME's gradient emitter
  miqd::algorithm::DcgEmitterParams dcrl = miqd::algorithm::DcgEmitterParams::dcrl_me();  ///< DCRL-ME's gradient emitter
  miqd::algorithm::MiqdEmitterParams miqd{};  ///< MIQD's gradient emitter
  miqd::descriptor::FragmentParams fragments{};  ///< MIQD's fragment window K
  std::size_t target_teams = 3;               ///< MIQD's N_K nearest (or N-hat random) target teams
  miqd::algorithm::CemEmitterParams cem{};    ///< MIQD's team CEM
};

/// The loop's network and exploration settings that are not flags.
struct LoopSettings {
  std::vector<std::size_t> actor_hidden{64, 64};  ///< hidden widths of every agent's actor
  double init_gain = 1.7320508075688772;          ///< gain of the initial teams' fan-in initialisation
  double action_noise = 0.0;                      ///< sd of the evaluation's action noise (0: deterministic)
};

/// Everything the "params" object of a config can set (see run/params.hpp).
struct AlgorithmSettings {
  LoopSettings loop{};         ///< the loop's networks and exploration
  EmitterSettings emitters{};  ///< every emitter's hyper-parameters
};

/// An archive as the --archive flag describes it.
struct ArchiveShape {
  bool cvt = false;
  std::vector<std::size_t> cells;  ///< grid: cells per dimension; cvt: {number of cells}
};

/**
 * Builds the loop `Loop` from `args` and returns `use(loop)`; a `use` that takes a
 * std::unique_ptr<Loop> (the Python module, whose Algorithm keeps the loop past this call)
 * is given the loop itself. A loop owns its thread pool, so it cannot move once built.
 */
template <class Loop, class Use, class... Args>
int hand_over(Use& use, Args&&... args) {
  auto loop = std::make_unique<Loop>(std::forward<Args>(args)...);
  if constexpr (std::is_invocable_v<Use&, std::unique_ptr<Loop>&&>) {
    return use(std::move(loop));
  } else {
    return use(*loop);
  }
}

/**
 * Builds the algorithm `name` over `env` and `archive` and returns `use(algo)`: one
 * instantiation of the generic loop per (algorithm, environment, archive) type.
 */
template <class Env, class Archive, class Use>
int with_algorithm(const std::string& name, const miqd::algorithm::LoopParams& params, Env env,
                   Archive archive, const EmitterSettings& settings, Use&& use) {
  namespace alg = miqd::algorithm;
  if (name == "map-elites") {
    auto ga = settings.ga;
    ga.share = 1.0;
    return hand_over<run_loop_t<alg::MapElitesMA<Env, Archive>>>(use, params, std::move(env), std::move(archive),
                                        std::tuple<alg::GaEmitter>(alg::GaEmitter(ga)));
  }
  if (name == "pga-me") {
    return hand_over<run_loop_t<alg::PgaMapElitesMA<Env, Archive>>>(use, params, std::move(env), std::move(archive),
                                           alg::pga_me_emitters(settings.pg, settings.ga));
  }
  if (name == "qd-pg") {
    // QDax's split: quality 34, diversity 33, genetic 33 (of 100).
    auto quality = settings.pg, diversity = settings.pg;
    quality.share = 0.34;
    diversity.share = 0.33;
    auto ga = settings.ga;
    ga.share = 0.33;
    return hand_over<run_loop_t<alg::QdPgMA<Env, Archive>>>(use, params, std::move(env), std::move(archive),
                                   alg::qd_pg_emitters(quality, diversity, ga));
  }
  if (name == "dcg-me" || name == "dcrl-me") {
    // One loop type, two parameter sets (DcrlMapElitesMA is DcgMapElitesMA with
    // DcgEmitterParams::dcrl_me()). Unless set, the reward offset of similarity x
    // max(r + offset, 0) is the task's lowest per-step reward (DcgEmitterParams).
    return hand_over<run_loop_t<alg::DcgMapElitesMA<Env, Archive>>>(use, params, std::move(env), std::move(archive),
                                           alg::dcg_me_emitters(name == "dcg-me" ? settings.dcg : settings.dcrl,
                                                                settings.ga));
  }
  // MIQD and its ablations: one alias each, the gradient emitter's parts built here.
  auto miqd = [&]<class Algo>(std::type_identity<Algo>) {
    using Gradient = std::tuple_element_t<1, typename Algo::emitters_type>;
    using Descriptor = typename Gradient::descriptor_type;
    using Candidates = typename Gradient::candidates_type;
    Descriptor descriptor = [&] {
      if constexpr (std::is_same_v<Descriptor, miqd::descriptor::FragmentDescriptor>) {
        return Descriptor(settings.fragments);
      } else {
        return Descriptor();
      }
    }();
    return hand_over<run_loop_t<Algo>>(use, params, std::move(env), std::move(archive),
                          alg::miqd_emitters(Gradient(settings.miqd, std::move(descriptor),
                                                      Candidates(settings.target_teams)),
                                             settings.cem, settings.ga));
  };
  if (name == "miqd") return miqd(std::type_identity<alg::Miqd<Env, Archive>>{});
  if (name == "miqd-episode-descriptor") {
    return miqd(std::type_identity<alg::MiqdEpisodeDescriptor<Env, Archive>>{});
  }
  if (name == "miqd-no-mi") return miqd(std::type_identity<alg::MiqdNoMutualInformation<Env, Archive>>{});
  if (name == "miqd-random-policies") {
    return miqd(std::type_identity<alg::MiqdRandomPolicies<Env, Archive>>{});
  }
  throw std::invalid_argument("run::with_algorithm: unknown algorithm '" + name + "'");
}

/**
 * Builds the archive `shape` describes for `dims` descriptor dimensions and returns
 * `use(archive, picture_bins)`, the bins being those of its heatmap: the grid's own cells,
 * or for a CVT its elites binned on 32 bins per dimension (2-D) or 8 (more).
 */
template <class Use>
int with_archive(const ArchiveShape& shape, std::size_t dims, std::uint64_t seed, Use&& use,
                 std::FILE* progress = nullptr) {
  if (shape.cvt) {
    std::vector<int> bins(dims, dims <= 2 ? 32 : 8);
    const miqd::archive::CvtParams cvt{.num_cells = shape.cells.at(0), .dims = dims,
                                       .num_samples = std::max<std::size_t>(50000, 20 * shape.cells[0]),
                                       .seed = seed};
    // A large CVT takes a while: say how far its k-means is, on one rewritten line.
    miqd::archive::CvtTessellation tessellation(cvt, [&](std::size_t done, std::size_t total) {
      if (!progress) return;
      std::fprintf(progress, "\rbuilding the CVT archive (%zu cells): k-means iteration %zu of at most %zu",
                   cvt.num_cells, done, total);
      std::fflush(progress);
    });
    if (progress) std::fprintf(progress, "\n");
    return use(miqd::archive::Cvt(std::move(tessellation), 1), bins);
  }
  std::vector<int> bins(shape.cells.begin(), shape.cells.end());
  return use(miqd::archive::Grid({.cells_per_dim = shape.cells}, 1), bins);
}

}  // namespace run
