/**
 * @file
 * @brief miqd::archive::Grid, the MAP-Elites archive over a regular grid of cells.
 */
#pragma once

#include <cmath>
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

namespace miqd::archive {

/**
 * @brief Shape and bounds of a regular grid over the descriptor space.
 *
 * @code{.cpp}
 * miqd::archive::GridParams p{.cells_per_dim = {32, 32}};   // [0, 1]^2, 1024 cells
 * @endcode
 */
struct GridParams {
  std::vector<std::size_t> cells_per_dim{};///< cells along each descriptor dimension (its size is the descriptor dimension); each >= 1
  std::vector<double> lower{};             ///< lower bound per dimension; empty (with upper): the task's box, 0 everywhere until a QdLoop gives it
  std::vector<double> upper{};             ///< upper bound per dimension; empty (with lower): the task's box, 1 everywhere until a QdLoop gives it
};

/**
 * @brief A regular grid tessellation: each dimension [lower, upper) is cut into equal bins.
 *
 * Dimension k of a descriptor d falls into bin floor((d_k - lower_k) / (upper_k - lower_k)
 * * n_k), clipped to [0, n_k - 1]: a descriptor outside the bounds (or exactly on the upper
 * bound) belongs to the edge cell. A descriptor within four float ulps below a bin edge
 * counts as on the edge (float rounding of an exact fraction such as 7/10 must not move
 * it down a cell). The cell index is row-major with the first dimension
 * most significant (C order, as numpy's ravel_multi_index), so for a 2-D grid cell =
 * i_0 * n_1 + i_1.
 *
 * Models archive::Tessellation.
 */
class GridTessellation {
 public:
  /// Parameters the grid is built from.
  using params_type = GridParams;
  /// Identifies grids in archive files.
  static constexpr std::uint32_t kind_tag = 1;

  /**
   * @brief Validates `params` and fills in default bounds.
   * @param params the grid's shape and bounds.
   * @throws miqd::ConfigError on an empty shape, a zero count, bounds of the wrong size,
   *         non-finite bounds, lower >= upper, or more than 2^32 cells.
   */
  explicit GridTessellation(GridParams params) : p_(std::move(params)) {
    task_box_ = p_.lower.empty() && p_.upper.empty();
    const std::size_t d = p_.cells_per_dim.size();
    if (d == 0) throw ConfigError("grid archive: cells_per_dim is empty");
    if (p_.lower.empty()) p_.lower.assign(d, 0.0);
    if (p_.upper.empty()) p_.upper.assign(d, 1.0);
    if (p_.lower.size() != d || p_.upper.size() != d) {
      throw ConfigError("grid archive: lower/upper have " + std::to_string(p_.lower.size()) +
                        "/" + std::to_string(p_.upper.size()) + " entries, cells_per_dim has " +
                        std::to_string(d));
    }
    num_cells_ = 1;
    for (std::size_t k = 0; k < d; ++k) {
      if (p_.cells_per_dim[k] == 0) {
        throw ConfigError("grid archive: cells_per_dim[" + std::to_string(k) + "] is 0");
      }
      if (!std::isfinite(p_.lower[k]) || !std::isfinite(p_.upper[k]) ||
          !(p_.lower[k] < p_.upper[k])) {
        throw ConfigError("grid archive: bounds of dimension " + std::to_string(k) + " are [" +
                          std::to_string(p_.lower[k]) + ", " + std::to_string(p_.upper[k]) +
                          "]; need finite lower < upper");
      }
      if (num_cells_ > (std::size_t{1} << 32) / p_.cells_per_dim[k]) {
        throw ConfigError("grid archive: more than 2^32 cells");
      }
      num_cells_ *= p_.cells_per_dim[k];
    }
  }

  /// Total number of cells (the product of cells_per_dim).
  [[nodiscard]] std::size_t num_cells() const noexcept { return num_cells_; }
  /// Descriptor dimension.
  [[nodiscard]] std::size_t dims() const noexcept { return p_.cells_per_dim.size(); }
  /// The parameters, with default bounds filled in.
  [[nodiscard]] const GridParams& params() const noexcept { return p_; }
  /// Whether the bounds were left empty, for the task's descriptor box: a QdLoop then
  /// rebuilds the grid over env::descriptor_box(environment).
  [[nodiscard]] bool uses_task_box() const noexcept { return task_box_; }
  /// The same grid over another box. @param lower lower corner. @param upper upper corner.
  [[nodiscard]] GridTessellation with_box(std::vector<double> lower, std::vector<double> upper) const {
    GridParams p = p_;
    p.lower = std::move(lower);
    p.upper = std::move(upper);
    GridTessellation t(std::move(p));
    t.task_box_ = task_box_;
    return t;
  }
  /// Cells along each dimension.
  [[nodiscard]] std::span<const std::size_t> cells_per_dim() const noexcept {
    return p_.cells_per_dim;
  }

  /**
   * @brief The cell of a descriptor (clipped to the bounds); no checks.
   * @param d dims() finite values.
   */
  [[nodiscard]] std::size_t cell_of(std::span<const float> d) const noexcept {
    std::size_t cell = 0;
    for (std::size_t k = 0; k < p_.cells_per_dim.size(); ++k) {
      const std::size_t n = p_.cells_per_dim[k];
      const double v = static_cast<double>(d[k]);
      const double width = p_.upper[k] - p_.lower[k];
      // A float descriptor is the exact value rounded to float: a fraction k/T on a bin
      // edge j/n (feet contacts are such fractions) may be stored a few ulps below it, and
      // would floor into the lower bin. Values within four float ulps below an edge are
      // taken to be on it, so edges go to the upper bin as exact arithmetic says.
      const double slack = 4.0 * std::numeric_limits<float>::epsilon() *
                           (std::abs(v) + std::abs(p_.lower[k])) / width * static_cast<double>(n);
      const double x = (v - p_.lower[k]) / width * static_cast<double>(n) + slack;
      std::size_t i = 0;
      if (x >= static_cast<double>(n)) {
        i = n - 1;
      } else if (x > 0.0) {
        i = static_cast<std::size_t>(x);
      }
      cell = cell * n + i;
    }
    return cell;
  }

  /**
   * @brief The per-dimension bin indices of a cell (the inverse of the row-major index).
   * @param cell index in [0, num_cells()).
   * @param out receives dims() indices.
   */
  void coordinates(std::size_t cell, std::span<std::size_t> out) const {
    miqd::detail::check_size("grid coordinates: out", out.size(), dims());
    for (std::size_t k = dims(); k-- > 0;) {
      out[k] = cell % p_.cells_per_dim[k];
      cell /= p_.cells_per_dim[k];
    }
  }

  /**
   * @brief The centre of a cell in descriptor space.
   * @param cell index in [0, num_cells()).
   * @return dims() values.
   */
  [[nodiscard]] std::vector<double> centre(std::size_t cell) const {
    std::vector<std::size_t> idx(dims());
    coordinates(cell, idx);
    std::vector<double> c(dims());
    for (std::size_t k = 0; k < dims(); ++k) {
      c[k] = p_.lower[k] + (static_cast<double>(idx[k]) + 0.5) * (p_.upper[k] - p_.lower[k]) /
                               static_cast<double>(p_.cells_per_dim[k]);
    }
    return c;
  }

  /// Equal shape and bounds. @param a one grid. @param o the other.
  friend bool operator==(const GridTessellation& a, const GridTessellation& o) noexcept {
    return a.p_.cells_per_dim == o.p_.cells_per_dim && a.p_.lower == o.p_.lower &&
           a.p_.upper == o.p_.upper;
  }

  /// Writes the grid's parameters (archive records). @param w the writer.
  void write(io::BinaryWriter& w) const {
    w.put<std::uint64_t>(dims());
    for (std::size_t k = 0; k < dims(); ++k) {
      w.put<std::uint64_t>(p_.cells_per_dim[k]);
      w.put(p_.lower[k]);
      w.put(p_.upper[k]);
    }
  }

  /// Reads parameters written by write(). @param r the reader.
  static GridTessellation read(io::BinaryReader& r) {
    GridParams p;
    const std::size_t d = r.get_size("grid dimension", 1024);
    for (std::size_t k = 0; k < d; ++k) {
      p.cells_per_dim.push_back(r.get_size("grid cells per dimension", std::uint64_t{1} << 32));
      p.lower.push_back(r.get<double>());
      p.upper.push_back(r.get<double>());
    }
    try {
      return GridTessellation(std::move(p));
    } catch (const ConfigError& e) {
      throw r.error(std::string("invalid grid: ") + e.what());
    }
  }

 private:
  GridParams p_;
  bool task_box_ = false;  // bounds left empty at construction
  std::size_t num_cells_ = 0;
};

/**
 * @brief MAP-Elites archive over a regular grid (Mouret & Clune, 2015, arXiv:1504.04909).
 *
 * @code{.cpp}
 * miqd::archive::Grid archive(miqd::archive::GridParams{.cells_per_dim = {32, 32}}, 1500);
 * archive.add(solutions, fitness, descriptors);
 * @endcode
 *
 * @see archive::BasicArchive for the members, archive::GridTessellation for the cells.
 */
using Grid = BasicArchive<GridTessellation>;

}  // namespace miqd::archive
