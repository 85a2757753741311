/**
 * @file
 * @brief miqd::archive::Cvt, the MAP-Elites archive over a centroidal Voronoi tessellation.
 */
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <miqd/archive/basic_archive.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::archive {

/**
 * @brief Parameters of a centroidal Voronoi tessellation (CVT) of a box.
 *
 * @code{.cpp}
 * miqd::archive::CvtParams p{.num_cells = 1024, .dims = 2, .seed = 7};
 * @endcode
 *
 * Building costs O(num_samples x num_cells x dims) per k-means iteration: with the defaults
 * (those of the PGA-ME and QDax examples: 1024 cells from 50,000 samples) about a second;
 * tests use fewer samples.
 */
struct CvtParams {
  std::size_t num_cells = 1024;          ///< number of cells (centroids); >= 1
  std::size_t dims = 2;                  ///< descriptor dimension; >= 1
  std::vector<double> lower{};           ///< lower bound per dimension; empty (with upper): the task's box, 0 everywhere until a QdLoop gives it
  std::vector<double> upper{};           ///< upper bound per dimension; empty (with lower): the task's box, 1 everywhere until a QdLoop gives it
  std::size_t num_samples = 50000;       ///< uniform samples the k-means runs on; >= num_cells
  std::size_t kmeans_iterations = 30;    ///< maximum Lloyd iterations (stops early when no sample changes cell); 0 keeps the initial centroids
  std::uint64_t seed = 0;                ///< seed of the samples; the same seed gives the same centroids
};

/**
 * @brief A CVT of a box: cells are the Voronoi regions of centroids placed by k-means.
 *
 * Following Vassiliades, Chatzilygeroudis & Mouret (2018, "Using centroidal Voronoi
 * tessellations to scale up the multidimensional archive of phenotypic elites algorithm",
 * IEEE TEVC): `num_samples` points are drawn uniformly in the box from a miqd::Rng seeded
 * with `seed`, the first `num_cells` of them are the initial centroids, and Lloyd's
 * algorithm moves each centroid to the mean of its samples (a centroid that loses all its
 * samples stays where it is). Every centroid is a mean of points in the box, so it lies in
 * the box. A descriptor belongs to its nearest centroid (Euclidean, ties to the lower
 * index); as every centroid is inside the box, a descriptor outside the box lands in a cell
 * at the box's edge, which is the CVT form of clipping.
 *
 * The centroids are stored in archive files, so a loaded archive never recomputes them
 * (a build that lets the compiler fuse multiply-adds may compute other centroids from the
 * same seed; the project's own builds, native ones included, do not fuse). They can also
 * be given instead of computed (the constructor from centroids).
 *
 * Models archive::Tessellation.
 */
class CvtTessellation {
 public:
  /// Parameters the tessellation is built from.
  using params_type = CvtParams;
  /// Identifies CVTs in archive files.
  static constexpr std::uint32_t kind_tag = 2;

  /**
   * @brief Runs the seeded k-means.
   * @param params number of cells, dimension, bounds, samples, iterations and seed.
   * @throws miqd::ConfigError on zero cells or dimension, num_samples < num_cells, bounds of
   *         the wrong size, non-finite bounds or lower >= upper.
   */
  explicit CvtTessellation(CvtParams params)
      : CvtTessellation(std::move(params), [](std::size_t, std::size_t) {}) {}

  /**
   * @brief As above, reporting progress: a large CVT takes a while to build (16384 cells
   * in 4-D: about a minute), and a program can say so.
   * @param params as above.
   * @param progress called as `progress(done, total)` after each Lloyd iteration, with
   *        total = kmeans_iterations (the build may stop early, when no sample moves).
   */
  template <class Progress>
    requires std::invocable<Progress&, std::size_t, std::size_t>
  CvtTessellation(CvtParams params, Progress progress) : p_(std::move(params)) {
    task_box_ = p_.lower.empty() && p_.upper.empty();
    validate();
    Rng rng(p_.seed);
    const std::size_t d = p_.dims;
    std::vector<float> samples(p_.num_samples * d);
    for (std::size_t i = 0; i < p_.num_samples; ++i) {
      for (std::size_t k = 0; k < d; ++k) {
        samples[i * d + k] = static_cast<float>(rng.uniform(p_.lower[k], p_.upper[k]));
      }
    }
    centroids_.assign(samples.begin(),
                      samples.begin() + static_cast<std::ptrdiff_t>(p_.num_cells * d));
    build_soa();
    std::vector<std::size_t> assign(p_.num_samples, p_.num_cells);
    std::vector<double> sums(p_.num_cells * d);
    std::vector<std::size_t> counts(p_.num_cells);
    for (std::size_t it = 0; it < p_.kmeans_iterations; ++it) {
      bool changed = false;
      for (std::size_t i = 0; i < p_.num_samples; ++i) {
        const std::size_t c = cell_of({samples.data() + i * d, d});
        changed |= (c != assign[i]);
        assign[i] = c;
      }
      progress(it + 1, p_.kmeans_iterations);
      if (!changed) break;
      std::fill(sums.begin(), sums.end(), 0.0);
      std::fill(counts.begin(), counts.end(), std::size_t{0});
      for (std::size_t i = 0; i < p_.num_samples; ++i) {
        ++counts[assign[i]];
        for (std::size_t k = 0; k < d; ++k) sums[assign[i] * d + k] += samples[i * d + k];
      }
      for (std::size_t c = 0; c < p_.num_cells; ++c) {
        if (counts[c] == 0) continue;
        for (std::size_t k = 0; k < d; ++k) {
          centroids_[c * d + k] =
              static_cast<float>(sums[c * d + k] / static_cast<double>(counts[c]));
        }
      }
      build_soa();
    }
  }

  /**
   * @brief A tessellation of given centroids: a k-means of one's own, another library's CVT
   * or a hand-placed set. Nothing is sampled; params() reports num_samples = num_cells,
   * kmeans_iterations = 0 and seed 0.
   * @param centroids num_cells x dims floats, each centroid contiguous (num_cells >= 1).
   * @param dims the descriptor dimension, >= 1.
   * @param lower lower corner of the box, dims entries.
   * @param upper upper corner, dims entries, each above lower's.
   * @throws miqd::ConfigError when `centroids` is not a whole number of `dims`-vectors, or
   *         holds more than 2^32 of them (the lookup packs a cell into 32 bits), when the box
   *         is not one, or when a centroid is not finite or lies outside the box (every
   *         centroid inside it is what sends a descriptor outside the box to an edge cell);
   *         the message names the centroid.
   */
  CvtTessellation(std::span<const float> centroids, std::size_t dims, std::vector<double> lower,
                  std::vector<double> upper) {
    if (dims == 0) throw ConfigError("cvt archive: dims is 0");
    if (centroids.empty() || centroids.size() % dims != 0) {
      throw ConfigError("cvt archive: " + std::to_string(centroids.size()) + " centroid values are not a positive " +
                        "number of " + std::to_string(dims) + "-dimensional centroids");
    }
    p_.dims = dims;
    p_.num_cells = centroids.size() / dims;
    if (p_.num_cells > (std::size_t{1} << 32)) {
      throw ConfigError("cvt archive: " + std::to_string(p_.num_cells) + " centroids; at most 2^32");
    }
    p_.num_samples = p_.num_cells;
    p_.kmeans_iterations = 0;
    p_.seed = 0;
    p_.lower = std::move(lower);
    p_.upper = std::move(upper);
    if (p_.lower.empty() || p_.upper.empty()) {
      throw ConfigError("cvt archive: given centroids need their box (lower and upper)");
    }
    validate();
    for (std::size_t c = 0; c < p_.num_cells; ++c) {
      for (std::size_t k = 0; k < dims; ++k) {
        const float x = centroids[c * dims + k];
        if (!std::isfinite(x) || x < p_.lower[k] || x > p_.upper[k]) {
          throw ConfigError("cvt archive: centroid " + std::to_string(c) + " component " + std::to_string(k) + " is " +
                            std::to_string(x) + ", outside [" + std::to_string(p_.lower[k]) + ", " +
                            std::to_string(p_.upper[k]) + "]");
        }
      }
    }
    centroids_.assign(centroids.begin(), centroids.end());
    build_soa();
  }

  /// Number of cells.
  [[nodiscard]] std::size_t num_cells() const noexcept { return p_.num_cells; }
  /// Descriptor dimension.
  [[nodiscard]] std::size_t dims() const noexcept { return p_.dims; }
  /// The parameters, with default bounds filled in.
  [[nodiscard]] const CvtParams& params() const noexcept { return p_; }
  /// Whether the bounds were left empty, for the task's descriptor box: a QdLoop then
  /// rebuilds the CVT over env::descriptor_box(environment) (computing its centroids again)
  /// when that box is not the unit box.
  [[nodiscard]] bool uses_task_box() const noexcept { return task_box_; }
  /// The same CVT parameters over another box (its centroids computed for it).
  /// @param lower lower corner. @param upper upper corner.
  [[nodiscard]] CvtTessellation with_box(std::vector<double> lower, std::vector<double> upper) const {
    CvtParams p = p_;
    p.lower = std::move(lower);
    p.upper = std::move(upper);
    CvtTessellation t(std::move(p));
    t.task_box_ = task_box_;
    return t;
  }
  /// All centroids, num_cells() x dims() floats, each centroid contiguous.
  [[nodiscard]] std::span<const float> centroids() const noexcept { return centroids_; }
  /// The centroid of one cell. @param cell index in [0, num_cells()).
  [[nodiscard]] std::span<const float> centroid(std::size_t cell) const {
    if (cell >= p_.num_cells) {
      throw DimensionError("cvt centroid: cell index " + std::to_string(cell) +
                           " out of range [0, " + std::to_string(p_.num_cells) + ")");
    }
    return {centroids_.data() + cell * p_.dims, p_.dims};
  }

  /**
   * @brief The nearest centroid to `d` (ties to the lower index); no checks. About 0.2 us for
   * 1024 cells in 2-D when built for AVX-512 (-march=native), several times more for plain
   * x86-64.
   * @param d dims() finite values.
   */
  [[nodiscard]] std::size_t cell_of(std::span<const float> d) const noexcept {
    // Brute force over dimension-major centroids, a chunk at a time. A squared distance is
    // a non-negative float, whose bit pattern orders like the number itself, so the key
    // (bits << 32 | cell) orders by distance and then by cell: one unsigned 64-bit minimum,
    // which compilers vectorise (unlike a float argmin, a serial chain of compares), gives
    // the nearest centroid with ties to the lower cell.
    constexpr std::size_t kChunk = 512;
    std::array<float, kChunk> dist;
    std::uint64_t best = std::numeric_limits<std::uint64_t>::max();
    const std::size_t n = p_.num_cells;
    for (std::size_t b = 0; b < n; b += kChunk) {
      const std::size_t m = std::min(kChunk, n - b);
      {
        const float x = d[0];
        const float* col = soa_.data() + b;
        for (std::size_t j = 0; j < m; ++j) dist[j] = (col[j] - x) * (col[j] - x);
      }
      for (std::size_t k = 1; k < p_.dims; ++k) {
        const float x = d[k];
        const float* col = soa_.data() + k * n + b;
        for (std::size_t j = 0; j < m; ++j) dist[j] += (col[j] - x) * (col[j] - x);
      }
      for (std::size_t j = 0; j < m; ++j) {
        const std::uint64_t key = (std::uint64_t{std::bit_cast<std::uint32_t>(dist[j])} << 32) |
                                  static_cast<std::uint64_t>(b + j);
        best = key < best ? key : best;
      }
    }
    return static_cast<std::size_t>(best & 0xffffffffULL);
  }

  /// Equal parameters and centroids. @param a one tessellation. @param o the other.
  friend bool operator==(const CvtTessellation& a, const CvtTessellation& o) noexcept {
    return a.p_.dims == o.p_.dims && a.p_.num_cells == o.p_.num_cells &&
           a.p_.lower == o.p_.lower && a.p_.upper == o.p_.upper && a.centroids_ == o.centroids_;
  }

  /// Writes the parameters and centroids (archive records). @param w the writer.
  void write(io::BinaryWriter& w) const {
    w.put<std::uint64_t>(p_.num_cells);
    w.put<std::uint64_t>(p_.dims);
    w.put<std::uint64_t>(p_.num_samples);
    w.put<std::uint64_t>(p_.kmeans_iterations);
    w.put<std::uint64_t>(p_.seed);
    w.put_array(std::span<const double>(p_.lower));
    w.put_array(std::span<const double>(p_.upper));
    w.put_array(std::span<const float>(centroids_));
  }

  /// Reads what write() wrote, without rerunning k-means. @param r the reader.
  static CvtTessellation read(io::BinaryReader& r) {
    CvtTessellation t;
    t.p_.num_cells = r.get_size("cvt number of cells", std::uint64_t{1} << 32);
    t.p_.dims = r.get_size("cvt dimension", 1024);
    t.p_.num_samples = r.get_size("cvt number of samples", std::uint64_t{1} << 40);
    t.p_.kmeans_iterations = r.get_size("cvt iterations", std::uint64_t{1} << 40);
    t.p_.seed = r.get<std::uint64_t>();
    t.p_.lower = r.get_values<double>(t.p_.dims);
    t.p_.upper = r.get_values<double>(t.p_.dims);
    // The centroids must be in the payload: checked before they are allocated.
    t.centroids_ = r.get_values<float>(std::uint64_t{t.p_.num_cells} * t.p_.dims);
    try {
      t.validate();
    } catch (const ConfigError& e) {
      throw r.error(std::string("invalid cvt: ") + e.what());
    }
    for (float c : t.centroids_) {
      if (!std::isfinite(c)) throw r.error("non-finite cvt centroid");
    }
    t.build_soa();
    return t;
  }

 private:
  CvtTessellation() = default;

  void validate() {
    if (p_.num_cells == 0) throw ConfigError("cvt archive: num_cells is 0");
    if (p_.dims == 0) throw ConfigError("cvt archive: dims is 0");
    if (p_.num_samples < p_.num_cells) {
      throw ConfigError("cvt archive: num_samples (" + std::to_string(p_.num_samples) +
                        ") must be at least num_cells (" + std::to_string(p_.num_cells) + ")");
    }
    if (p_.lower.empty()) p_.lower.assign(p_.dims, 0.0);
    if (p_.upper.empty()) p_.upper.assign(p_.dims, 1.0);
    if (p_.lower.size() != p_.dims || p_.upper.size() != p_.dims) {
      throw ConfigError("cvt archive: lower/upper have " + std::to_string(p_.lower.size()) +
                        "/" + std::to_string(p_.upper.size()) + " entries, dims is " +
                        std::to_string(p_.dims));
    }
    for (std::size_t k = 0; k < p_.dims; ++k) {
      if (!std::isfinite(p_.lower[k]) || !std::isfinite(p_.upper[k]) ||
          !(p_.lower[k] < p_.upper[k])) {
        throw ConfigError("cvt archive: bounds of dimension " + std::to_string(k) + " are [" +
                          std::to_string(p_.lower[k]) + ", " + std::to_string(p_.upper[k]) +
                          "]; need finite lower < upper");
      }
    }
  }

  void build_soa() {
    const std::size_t n = p_.num_cells, d = p_.dims;
    soa_.resize(n * d);
    for (std::size_t c = 0; c < n; ++c) {
      for (std::size_t k = 0; k < d; ++k) soa_[k * n + c] = centroids_[c * d + k];
    }
  }

  CvtParams p_;
  bool task_box_ = false;  // bounds left empty at construction
  std::vector<float> centroids_;  // num_cells x dims, centroid-major
  std::vector<float> soa_;        // dims x num_cells, for the lookup
};

/**
 * @brief MAP-Elites archive over a centroidal Voronoi tessellation (CVT-MAP-Elites,
 * Vassiliades et al., 2018, IEEE TEVC).
 *
 * @code{.cpp}
 * miqd::archive::Cvt archive(miqd::archive::CvtParams{.num_cells = 1024, .dims = 2}, 1500);
 * archive.add(solutions, fitness, descriptors);
 * @endcode
 *
 * @see archive::BasicArchive for the members, archive::CvtTessellation for the cells.
 */
using Cvt = BasicArchive<CvtTessellation>;

}  // namespace miqd::archive
