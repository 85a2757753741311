// `miqd-run evaluate`: one elite of a run folder replayed, its episode printed as CSV. The
// run evaluates offspring j of iteration i with the stream Rng(seed, 2 i + 1).split(j)
// (algorithm::QdLoop), which draws the episode's reset noise; the checkpoint keeps, per
// cell, the iteration whose evaluation put the elite there (EliteOrigins), and the replay
// tries that iteration's streams until one gives back the archive's fitness exactly.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/checkpoint.hpp>
#include <miqd/nn/team.hpp>

#include "usage_error.hpp"

namespace run {

/**
 * Which iteration's evaluation put each cell's elite into the archive (0: the initial
 * random teams), kept in the checkpoint's "origins" section. An archive only replaces an
 * elite by a strictly fitter one, so a cell whose fitness changed during an iteration got
 * its elite from that iteration.
 */
class EliteOrigins {
 public:
  /// The origin of an elite loaded from a checkpoint that kept none (an older miqd-run).
  static constexpr std::uint64_t kUnknown = std::numeric_limits<std::uint64_t>::max();
  /// The checkpoint section.
  static constexpr const char* kSection = "origins";

  /// Records that every cell whose fitness changed since the last call got its elite from
  /// `iteration`.
  template <class Archive>
  void observe(const Archive& archive, std::uint64_t iteration) {
    if (fitness_.size() != archive.capacity()) {
      fitness_.assign(archive.capacity(), -std::numeric_limits<double>::infinity());
      origin_.assign(archive.capacity(), kUnknown);
    }
    for (const std::size_t c : archive.occupied_cells()) {
      if (archive.fitness(c) == fitness_[c]) continue;
      fitness_[c] = archive.fitness(c);
      origin_[c] = iteration;
    }
  }

  /// The section's bytes.
  [[nodiscard]] std::vector<std::uint8_t> bytes() const {
    miqd::io::BinaryWriter w;
    w.put_vector(origin_);
    return w.take();
  }

  /// Reads the section of `checkpoint` for the `archive` it holds (loaded already); without
  /// the section, or with one of another size, every elite's origin is unknown.
  template <class Archive>
  void read(const miqd::io::Checkpoint& checkpoint, const Archive& archive) {
    fitness_.clear();
    observe(archive, kUnknown);
    if (!checkpoint.contains(kSection)) return;
    auto r = checkpoint.reader(kSection);
    auto origins = r.template get_vector<std::uint64_t>();
    if (origins.size() == origin_.size()) origin_ = std::move(origins);
  }

  /// The origin of `cell`'s elite, or kUnknown.
  [[nodiscard]] std::uint64_t of(std::size_t cell) const { return cell < origin_.size() ? origin_[cell] : kUnknown; }

 private:
  std::vector<double> fitness_;
  std::vector<std::uint64_t> origin_;
};

/// One elite to replay and what the run knew about it, copied out of the loaded algorithm.
struct Elite {
  std::size_t cell = 0;
  double fitness = 0;
  std::vector<float> descriptor, solution;
  std::optional<miqd::nn::TeamLayout> layout;
  std::uint64_t origin = EliteOrigins::kUnknown;  ///< iteration that evaluated it
  // The run's evaluation settings.
  std::uint64_t seed = 0;
  std::size_t iteration = 0, init_teams = 0, batch = 0;
  miqd::env::RolloutOptions rollout{};
};

/// The cell `cell` asks for, or the fittest elite's; refuses an empty archive, a cell out of
/// range and an empty cell.
template <class Archive>
std::size_t pick_cell(const Archive& archive, std::optional<std::size_t> cell) {
  const auto occupied = archive.occupied_cells();
  if (cell) {
    if (*cell >= archive.capacity())
      throw UsageError("evaluate: --cell " + std::to_string(*cell) + " is out of range: the archive has " +
                       std::to_string(archive.capacity()) + " cells, 0 to " + std::to_string(archive.capacity() - 1));
    for (const std::size_t c : occupied)
      if (c == *cell) return c;
    std::string some;
    for (std::size_t k = 0; k < occupied.size() && k < 8; ++k) {
      if (k > 0) some += ", ";
      some += std::to_string(occupied[k]);
    }
    throw UsageError("evaluate: cell " + std::to_string(*cell) + " is empty (the archive holds " +
                     std::to_string(occupied.size()) + " elites" + (some.empty() ? "" : ", e.g. in cells " + some) +
                     "; --best picks the fittest)");
  }
  if (occupied.empty()) throw UsageError("evaluate: the archive holds no elite yet");
  std::size_t best = occupied[0];
  for (const std::size_t c : occupied)
    if (archive.fitness(c) > archive.fitness(best) || (archive.fitness(c) == archive.fitness(best) && c < best))
      best = c;
  return best;
}

/**
 * `k` cells of `archive` spread over its descriptor space (`gallery`): the fittest elite's
 * first (ties to the lower cell), then each time the elite whose smallest distance to those
 * picked is the largest (ties to the lower cell), distances taken in the box [lower, upper]
 * scaled to [0, 1] per dimension (farthest-point sampling). Fewer when the archive holds
 * fewer elites; refuses an empty archive.
 */
template <class Archive>
std::vector<std::size_t> spread_cells(const Archive& archive, std::size_t k, const std::vector<double>& lower,
                                      const std::vector<double>& upper) {
  std::vector<std::size_t> cells(archive.occupied_cells().begin(), archive.occupied_cells().end());
  if (cells.empty()) throw UsageError("gallery: the archive holds no elite yet");
  std::sort(cells.begin(), cells.end());
  const std::size_t dims = archive.descriptor_size();
  auto scaled = [&](std::size_t c) {
    std::vector<double> x(dims);
    const auto d = archive.descriptor(c);
    for (std::size_t j = 0; j < dims; ++j) {
      const double span = j < upper.size() && j < lower.size() ? upper[j] - lower[j] : 1.0;
      x[j] = (static_cast<double>(d[j]) - (j < lower.size() ? lower[j] : 0.0)) / (span > 0.0 ? span : 1.0);
    }
    return x;
  };
  std::vector<std::vector<double>> points;
  for (const std::size_t c : cells) points.push_back(scaled(c));
  std::vector<std::size_t> picked = {pick_cell(archive, std::nullopt)};
  std::vector<double> nearest(cells.size(), std::numeric_limits<double>::infinity());
  while (picked.size() < std::min(k, cells.size())) {
    const auto last = static_cast<std::size_t>(std::lower_bound(cells.begin(), cells.end(), picked.back()) - cells.begin());
    std::size_t best = cells.size();
    for (std::size_t i = 0; i < cells.size(); ++i) {
      double d2 = 0.0;
      for (std::size_t j = 0; j < dims; ++j) d2 += (points[i][j] - points[last][j]) * (points[i][j] - points[last][j]);
      nearest[i] = std::min(nearest[i], d2);
      if (std::find(picked.begin(), picked.end(), cells[i]) != picked.end()) continue;
      if (best == cells.size() || nearest[i] > nearest[best]) best = i;
    }
    picked.push_back(cells[best]);
  }
  return picked;
}

/// Copies the elite in `cell` of `algo`'s archive out, with the run's evaluation settings.
template <class Algo>
Elite copy_elite(const Algo& algo, std::size_t cell, const EliteOrigins& origins) {
  const auto& archive = algo.archive();
  Elite e;
  e.cell = cell;
  e.fitness = archive.fitness(cell);
  const auto d = archive.descriptor(cell);
  e.descriptor.assign(d.begin(), d.end());
  const auto s = archive.solution(cell);
  e.solution.assign(s.begin(), s.end());
  e.layout = algo.layout();
  e.origin = origins.of(cell);
  e.seed = algo.params().seed;
  e.iteration = algo.iteration();
  e.init_teams = algo.params().init_teams;
  e.batch = algo.params().batch_size;
  e.rollout = algo.params().rollout;
  return e;
}

/// The stream an episode is replayed with and where it came from.
struct ReplayStream {
  miqd::Rng rng;
  std::optional<std::uint64_t> iteration, batch_index;  ///< the run's (i, j), when it is the run's stream
};

/**
 * The stream the run evaluated `e` with: Rng(seed, 2 i + 1).split(j) for its origin i (every
 * iteration, latest first, when unknown) and the j whose episode in `env` gives back its
 * fitness and descriptor exactly. Throws when none does.
 */
template <class Env>
ReplayStream find_run_stream(const Env& env, const Elite& e) {
  std::vector<std::uint64_t> iterations;
  if (e.origin != EliteOrigins::kUnknown) iterations.push_back(e.origin);
  else
    for (std::uint64_t i = e.iteration + 1; i-- > 0;) iterations.push_back(i);
  Env episode_env = env;
  miqd::nn::TeamPolicy<float> team(*e.layout, std::span<const float>(e.solution));
  std::size_t tried = 0;
  for (const std::uint64_t i : iterations) {
    const miqd::Rng root(e.seed, 2 * i + 1);
    const std::size_t n = i == 0 ? e.init_teams : e.batch;
    for (std::size_t j = 0; j < n; ++j, ++tried) {
      miqd::Rng rng = root.split(j);
      const auto r = miqd::env::evaluate(team, episode_env, rng, e.rollout);
      if (r.valid && r.fitness == e.fitness && r.descriptor == e.descriptor) return {root.split(j), i, j};
    }
  }
  throw std::runtime_error("evaluate: none of the " + std::to_string(tried) +
                           " evaluation streams tried gives back cell " + std::to_string(e.cell) + "'s fitness " +
                           std::to_string(e.fitness) + " (was the folder written by another build of miqd-run?)");
}

/// A double as the shortest text that reads back to it.
inline std::string exact(double v) {
  char text[32];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, v);
    if (std::strtod(text, nullptr) == v) break;
  }
  return text;
}

/// A float as the shortest text that reads back to it as a float.
inline std::string exact(float v) {
  char text[32];
  for (int digits = 1; digits <= 9; ++digits) {
    std::snprintf(text, sizeof text, "%.*g", digits, static_cast<double>(v));
    if (std::strtof(text, nullptr) == v) break;
  }
  return text;
}

/**
 * Replays `e` in `env` (a task, or a wrapper of one such as render::Filmed) with `stream` for
 * `episode_length` steps, its transitions recorded. Throws when the episode is invalid.
 */
template <class Env>
miqd::env::EpisodeResult replay_in(Env& env, const Elite& e, ReplayStream& stream, std::size_t episode_length) {
  miqd::nn::TeamPolicy<float> team(*e.layout, std::span<const float>(e.solution));
  miqd::env::RolloutOptions options = e.rollout;
  options.episode_length = episode_length;
  options.record_transitions = true;
  auto r = miqd::env::evaluate(team, env, stream.rng, options);
  if (!r.valid) throw std::runtime_error("evaluate: the replayed episode is invalid: " + r.problem);
  return r;
}

/// replay_in() on a copy of `env` and `stream`.
template <class Env>
miqd::env::EpisodeResult replay_episode(Env env, const Elite& e, ReplayStream stream, std::size_t episode_length) {
  return replay_in(env, e, stream, episode_length);
}

/**
 * Prints the replayed episode `r` of `e` to `out` as CSV: the step table (step, reward,
 * feature_0 .. feature_F-1), a blank line, then the summary table (cell, iteration,
 * batch_index, return, archive_fitness, steps, descriptor_0 .. descriptor_F-1).
 */
inline void print_replay(const Elite& e, const ReplayStream& stream, const miqd::env::EpisodeResult& r, std::FILE* out) {
  const auto& tr = r.transitions;
  std::fprintf(out, "step,reward");
  for (std::size_t k = 0; k < tr.feature_size; ++k) std::fprintf(out, ",feature_%zu", k);
  std::fprintf(out, "\n");
  for (std::size_t t = 0; t < tr.steps; ++t) {
    std::fprintf(out, "%zu,%s", t + 1, exact(tr.rewards[t]).c_str());
    for (const float f : tr.feature(t)) std::fprintf(out, ",%s", exact(f).c_str());
    std::fprintf(out, "\n");
  }
  std::fprintf(out, "\ncell,iteration,batch_index,return,archive_fitness,steps");
  for (std::size_t k = 0; k < r.descriptor.size(); ++k) std::fprintf(out, ",descriptor_%zu", k);
  auto optional_count = [](const std::optional<std::uint64_t>& v) { return v ? std::to_string(*v) : std::string(); };
  std::fprintf(out, "\n%zu,%s,%s,%s,%s,%zu", e.cell, optional_count(stream.iteration).c_str(),
               optional_count(stream.batch_index).c_str(), exact(r.fitness).c_str(), exact(e.fitness).c_str(), r.steps);
  for (const float d : r.descriptor) std::fprintf(out, ",%s", exact(d).c_str());
  std::fprintf(out, "\n");
}

}  // namespace run
