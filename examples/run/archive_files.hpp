// The archive as files other tools read: one NumPy .npy file per array and archive.json
// (docs/pages/formats.md), in the run folder's archive/ subfolder, as QDax saves its
// repertoires.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/io/csv.hpp>
#include <miqd/io/npy.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/version.hpp>

#include "algorithms.hpp"  // config.hpp names its ArchiveShape
#include "config.hpp"
#include "output.hpp"

#ifndef MIQD_GIT_COMMIT
// Set by examples/CMakeLists.txt from `git rev-parse HEAD` when CMake configures.
#define MIQD_GIT_COMMIT "unknown"
#endif

namespace run {

/// What archive.json says about the run besides the archive itself.
struct ArchiveInfo {
  std::string task, algorithm;
  std::uint64_t seed = 0;
  std::size_t iteration = 0, evaluations = 0;
  std::vector<std::string> descriptor_names;
};

namespace detail {

inline std::string json_number(double v) {
  std::string s;
  miqd::io::detail::append_number(s, v);  // finite here: shortest round-trip text
  return s;
}

template <class Range, class Format>
std::string json_list(const Range& r, Format&& format) {
  std::string s = "[";
  for (const auto& x : r) s += (s.size() > 1 ? ", " : "") + format(x);
  return s + "]";
}

inline std::string json_numbers(std::span<const double> v) { return json_list(v, json_number); }

inline std::string json_counts(std::span<const std::size_t> v) {
  return json_list(v, [](std::size_t n) { return std::to_string(n); });
}

/// The team layout: per agent its sizes, activations and slice of a solution row.
inline std::string team_json(const miqd::nn::TeamLayout& layout) {
  std::string s = "{\n    \"parameters\": " + std::to_string(layout.num_parameters()) +
                  ",\n    \"parameter_order\": \"agents in order; per agent its layers in order; per layer "
                  "the weight matrix (out x in, column-major), then the bias (out)\",\n    \"agents\": [";
  for (std::size_t i = 0; i < layout.num_agents(); ++i) {
    const auto& a = layout.agent(i);
    s += std::string(i ? "," : "") + "\n      {\"observation_size\": " + std::to_string(a.input_size()) +
         ", \"action_size\": " + std::to_string(a.output_size()) + ", \"offset\": " +
         std::to_string(layout.agent_offset(i)) + ", \"parameters\": " + std::to_string(a.num_parameters()) +
         ", \"sizes\": " + json_counts(a.sizes()) + ", \"activations\": " +
         json_list(a.activations(), [](miqd::nn::Activation x) { return json_string(miqd::nn::to_string(x)); }) +
         "}";
  }
  return s + "\n    ]\n  }";
}

}  // namespace detail

/**
 * Writes `archive` into the folder `dir` (created if missing): fitnesses.npy (float64, one
 * per cell, -inf where empty), descriptors.npy (float32, cells x F, NaN where empty),
 * cells.npy (int64, the occupied cells in increasing order), solutions.npy (float32, one
 * row per occupied cell in the order of cells.npy), centroids.npy (float32, cells x F: the
 * CVT's centroids or the grid cells' centres) and archive.json. Each file is replaced
 * atomically and archive.json comes last, so once it names an iteration every array file
 * is at least that new.
 */
template <class Archive>
void write_archive_folder(const std::filesystem::path& dir, const Archive& archive,
                          const miqd::nn::TeamLayout& layout, const ArchiveInfo& info) {
  std::filesystem::create_directories(dir);
  const std::size_t n = archive.capacity(), dims = archive.descriptor_size(), p = archive.solution_size();
  std::vector<double> fitness(n, -std::numeric_limits<double>::infinity());
  std::vector<float> descriptors(n * dims, std::numeric_limits<float>::quiet_NaN());
  std::vector<std::int64_t> cells(archive.occupied_cells().begin(), archive.occupied_cells().end());
  std::sort(cells.begin(), cells.end());
  std::vector<float> solutions;
  solutions.reserve(cells.size() * p);
  for (const std::int64_t c : cells) {
    const auto cell = static_cast<std::size_t>(c);
    fitness[cell] = archive.fitness(cell);
    std::ranges::copy(archive.descriptor(cell), descriptors.begin() + static_cast<std::ptrdiff_t>(cell * dims));
    const auto s = archive.solution(cell);
    solutions.insert(solutions.end(), s.begin(), s.end());
  }
  miqd::io::write_npy(dir / "fitnesses.npy", std::span<const double>(fitness), {n});
  miqd::io::write_npy(dir / "descriptors.npy", std::span<const float>(descriptors), {n, dims});
  miqd::io::write_npy(dir / "cells.npy", std::span<const std::int64_t>(cells), {cells.size()});
  miqd::io::write_npy(dir / "solutions.npy", std::span<const float>(solutions), {cells.size(), p});

  const auto& tess = archive.tessellation();
  using Tess = std::remove_cvref_t<decltype(tess)>;
  std::string shape;
  std::vector<double> lower, upper;
  std::vector<float> centroids;
  if constexpr (std::is_same_v<Tess, miqd::archive::GridTessellation>) {
    lower = tess.params().lower;
    upper = tess.params().upper;
    for (std::size_t c = 0; c < n; ++c)
      for (const double x : tess.centre(c)) centroids.push_back(static_cast<float>(x));
    shape = "\"kind\": \"grid\",\n  \"cells_per_dim\": " + detail::json_counts(tess.cells_per_dim());
  } else {
    static_assert(std::is_same_v<Tess, miqd::archive::CvtTessellation>, "archive files: grid or CVT archives");
    lower = tess.params().lower;
    upper = tess.params().upper;
    centroids.assign(tess.centroids().begin(), tess.centroids().end());
    shape = "\"kind\": \"cvt\",\n  \"cvt_seed\": " + std::to_string(tess.params().seed);
  }
  miqd::io::write_npy(dir / "centroids.npy", std::span<const float>(centroids), {n, dims});

  std::vector<std::string> names = info.descriptor_names;
  for (std::size_t k = names.size(); k < dims; ++k) names.push_back("descriptor " + std::to_string(k));
  const std::string json =
      "{\n  \"format\": \"miqd archive\",\n  \"format_version\": 1,\n  " + shape + ",\n  \"cells\": " +
      std::to_string(n) + ",\n  \"occupied\": " + std::to_string(cells.size()) + ",\n  \"descriptor_size\": " +
      std::to_string(dims) + ",\n  \"descriptor_names\": " + detail::json_list(names, json_string) +
      ",\n  \"lower\": " + detail::json_numbers(lower) + ",\n  \"upper\": " + detail::json_numbers(upper) +
      ",\n  \"solution_size\": " + std::to_string(p) + ",\n  \"team\": " + detail::team_json(layout) +
      ",\n  \"task\": " + json_string(info.task) + ",\n  \"algorithm\": " + json_string(info.algorithm) +
      ",\n  \"seed\": " + std::to_string(info.seed) + ",\n  \"iteration\": " + std::to_string(info.iteration) +
      ",\n  \"evaluations\": " + std::to_string(info.evaluations) + ",\n  \"miqd_version\": " +
      json_string(MIQD_VERSION_STRING) + ",\n  \"git_commit\": " + json_string(MIQD_GIT_COMMIT) + "\n}\n";
  write_text_atomic(dir / "archive.json", json);
}

}  // namespace run
