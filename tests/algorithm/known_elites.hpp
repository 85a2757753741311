// A loop context over an archive of known elites, for testing emitters on their own.
//
// Elite e's team vector holds 1000 e + k at position k, so the elite (and the agent block)
// any copied value came from can be read back from the value itself; its fitness is e and
// its descriptor the centre of the e-th cell of a 4-per-dimension grid.
#pragma once

#include <miqd/algorithm/context.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>

#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace miqd::test {

struct KnownElites {
  env::CoopPoint environment;
  nn::TeamLayout layout;
  archive::Grid archive;
  parallel::ThreadPool pool{1};
  env::RolloutOptions rollout{};

  // `agents` agents of CoopPoint with 4-unit actors; `elites` <= 4^agents elites.
  KnownElites(std::size_t agents, std::size_t elites)
      : environment(env::CoopPointParams{.num_agents = agents}),
        layout(nn::TeamLayout::actors(std::vector<std::size_t>(agents, 3),
                                      std::vector<std::size_t>(agents, 1), {4})),
        archive({.cells_per_dim = std::vector<std::size_t>(agents, 4)}, layout.num_parameters()) {
    const std::size_t size = layout.num_parameters();
    for (std::size_t e = 0; e < elites; ++e) {
      std::vector<float> team(size), descriptor(agents);
      for (std::size_t k = 0; k < size; ++k) team[k] = static_cast<float>(1000 * e + k);
      std::size_t digits = e;
      for (std::size_t a = 0; a < agents; ++a, digits /= 4) {
        descriptor[a] = (static_cast<float>(digits % 4) + 0.5f) / 4.0f;
      }
      const double fitness = static_cast<double>(e);
      archive.add(team, std::span<const double>(&fitness, 1), descriptor);
    }
  }

  algorithm::Context<archive::Grid, env::CoopPoint> context() {
    return {archive, layout, environment, pool, rollout, 1};
  }

  // The elite whose value sits at position k of a team vector, or -1 if it is no elite's.
  [[nodiscard]] static long source(float value, std::size_t k) {
    const double e = (static_cast<double>(value) - static_cast<double>(k)) / 1000.0;
    return (e >= 0 && e == std::floor(e)) ? static_cast<long>(e) : -1;
  }

  // The elite agent block `a` of `team` was copied from, or -1 when the block is not one
  // elite's block unchanged.
  [[nodiscard]] long agent_source(std::span<const float> team, std::size_t a) const {
    const auto& off = layout.agent_offsets();
    const long e = source(team[off[a]], off[a]);
    for (std::size_t k = off[a]; k < off[a + 1]; ++k) {
      if (e < 0 || source(team[k], k) != e) return -1;
    }
    return e;
  }
};

// A batch whose every entry is NaN, so that the columns an emitter leaves alone show.
inline miqd::MatrixX<float> nan_batch(std::size_t rows, std::size_t cols) {
  return miqd::MatrixX<float>::Constant(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols),
                                  std::numeric_limits<float>::quiet_NaN());
}

// Columns [first, first + count) are finite and every other column is still all NaN.
inline bool wrote_exactly(const miqd::MatrixX<float>& batch, std::size_t first, std::size_t count) {
  for (Eigen::Index c = 0; c < batch.cols(); ++c) {
    const auto j = static_cast<std::size_t>(c);
    const bool mine = j >= first && j < first + count;
    if (mine && !batch.col(c).allFinite()) return false;
    if (!mine && !batch.col(c).array().isNaN().all()) return false;
  }
  return true;
}

}  // namespace miqd::test
