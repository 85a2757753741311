/**
 * @file
 * @brief Archive heatmaps in the style of Figure 4 of the MIQD paper: one coloured square
 * per grid cell, white for empty cells, axes with the descriptor bounds, a title and a
 * vertical colour bar.
 *
 * The functions take plain vectors, not archive classes, so any archive (grid, CVT binned
 * onto a grid, a replay of a saved file) can be drawn:
 * - `values`: one number per cell, NaN for an empty cell, in row-major (C) order over the
 *   cell counts `cells` (first dimension most significant: a 2-D grid stores cell (i0, i1)
 *   at `i0 * cells[1] + i1`, as numpy's ravel_multi_index and miqd::archive::Grid do);
 * - `lower`, `upper`: the descriptor bounds per dimension, used for the tick labels.
 *
 * Orientation: descriptor dimension 0 runs left to right, dimension 1 bottom to top (the
 * usual plot orientation; the top picture row is the highest dimension-1 cell).
 *
 * More than two dimensions are drawn with the nested layout common in QD papers (e.g.
 * Cully et al., 2015, "Robots that can adapt like animals", Nature 521, for 6-D behaviour
 * grids; the 4-D feet-contact grids of QD-RL benchmarks): the dimensions are taken in pairs
 * (0, 1), (2, 3), (4, 5), ...; pair (0, 1) forms the inner grids, each placed in an outer
 * grid over pair (2, 3), and so on outwards. With cell counts n0..n3, cell (i0, i1, i2, i3)
 * is drawn at column `i2 * n0 + i0` and row-from-bottom `i3 * n1 + i1`. An odd number of
 * dimensions is padded with a last dimension of one cell (so 1-D becomes one row, 3-D an
 * outer row of inner grids). Dark separators mark the inner-grid borders. max_projection()
 * gives the other common view, the best value over all but two dimensions.
 *
 * Picture size (HeatmapLayout, all in pixels): with C columns, R rows and cell side s,
 * width = 70 + C*s + 20 + 20 + 70 (left axis, cells, gap, colour bar, bar labels) and
 * height = top + R*s + 44, where top = 12, plus 26 when there is a title.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/colormap.hpp>
#include <miqd/io/image.hpp>
#include <miqd/io/png.hpp>
#include <miqd/io/raster.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace miqd::io {

/// @brief Options of render_heatmap().
struct HeatmapOptions {
  std::string title{};                ///< drawn above the grid at double size; none when empty
  int cell_px = 0;                  ///< side of a cell in pixels; 0 chooses plot_px / max(C, R)
  int plot_px = 480;                ///< target side of the cell area when cell_px is 0
  bool grid_lines = true;           ///< thin light lines between cells (when cells are >= 4 px)
  double vmin = std::numeric_limits<double>::quiet_NaN();  ///< colour-bar bottom; NaN: data minimum
  double vmax = std::numeric_limits<double>::quiet_NaN();  ///< colour-bar top; NaN: data maximum
  std::vector<std::string> axis_names{};  ///< caption per descriptor dimension; default "d0", "d1", ...
  int label_digits = 4;             ///< significant digits of tick and colour-bar labels
};

/// @brief Geometry of a heatmap picture (see the file comment for the formulas).
struct HeatmapLayout {
  int width = 0;    ///< picture width
  int height = 0;   ///< picture height
  int cols = 0;     ///< cells across (product of the even-indexed dimensions' counts)
  int rows = 0;     ///< cells down (product of the odd-indexed dimensions' counts)
  int cell_px = 0;  ///< side of one cell
  int plot_x = 0;   ///< left column of the cell area
  int plot_y = 0;   ///< top row of the cell area
  int bar_x = 0;    ///< left column of the colour bar
  int bar_w = 0;    ///< width of the colour bar (its height is rows * cell_px, from plot_y)
};

/// @brief A 2-D grid of values (row-major, first dimension most significant).
struct Grid2D {
  std::vector<double> values{};  ///< cols * rows values, NaN for empty cells
  int cols = 0;                ///< cells along the first dimension kept
  int rows = 0;                ///< cells along the second dimension kept
};

namespace detail {

inline std::size_t checked_cell_count(const std::vector<int>& cells, const char* who) {
  if (cells.empty()) throw DimensionError(std::string(who) + ": no dimensions (cells is empty)");
  std::size_t n = 1;
  for (std::size_t d = 0; d < cells.size(); ++d) {
    if (cells[d] < 1)
      throw DimensionError(std::string(who) + ": dimension " + std::to_string(d) + " has " +
                           std::to_string(cells[d]) + " cells (must be >= 1)");
    n *= static_cast<std::size_t>(cells[d]);
  }
  return n;
}

/// Cell counts padded to an even number of dimensions with a last dimension of one cell.
inline std::vector<int> padded_cells(const std::vector<int>& cells) {
  std::vector<int> c(cells.begin(), cells.end());
  if (c.size() % 2 == 1) c.push_back(1);
  return c;
}

}  // namespace detail

/**
 * @brief Picture geometry for a grid with the given cell counts (no drawing).
 * @param cells    cells per descriptor dimension (any number of dimensions >= 1).
 * @param options  the options render_heatmap() will get.
 * @return the layout.
 * @throws miqd::DimensionError when a count is < 1.
 */
inline HeatmapLayout heatmap_layout(const std::vector<int>& cells, const HeatmapOptions& options = {}) {
  (void)detail::checked_cell_count(cells, "heatmap_layout");
  const std::vector<int> c = detail::padded_cells(cells);
  HeatmapLayout L;
  L.cols = 1;
  L.rows = 1;
  for (std::size_t d = 0; d < c.size(); d += 2) {
    L.cols *= c[d];
    L.rows *= c[d + 1];
  }
  L.cell_px = options.cell_px > 0 ? options.cell_px : std::max(1, options.plot_px / std::max(L.cols, L.rows));
  const int top = 12 + (options.title.empty() ? 0 : 26);
  L.plot_x = 70;
  L.plot_y = top;
  L.bar_x = L.plot_x + L.cols * L.cell_px + 20;
  L.bar_w = 20;
  L.width = L.bar_x + L.bar_w + 70;
  L.height = top + L.rows * L.cell_px + 44;
  return L;
}

/**
 * @brief Picture column and row-from-bottom of a cell in the nested layout.
 * @param index  per-dimension cell indices.
 * @param cells  cells per dimension (same length as index).
 * @return {column, row from the bottom}, both 0-based.
 * @throws miqd::DimensionError on mismatched lengths or an index out of range.
 */
inline std::array<int, 2> heatmap_cell_position(const std::vector<int>& index, const std::vector<int>& cells) {
  miqd::detail::check_size("heatmap_cell_position: index", index.size(), cells.size());
  std::vector<int> idx(index.begin(), index.end());
  const std::vector<int> c = detail::padded_cells(cells);
  if (idx.size() % 2 == 1) idx.push_back(0);
  int col = 0, row = 0, span_c = 1, span_r = 1;
  for (std::size_t d = 0; d < c.size(); d += 2) {
    for (std::size_t k = d; k < d + 2; ++k)
      if (idx[k] < 0 || idx[k] >= c[k])
        throw DimensionError("heatmap_cell_position: index " + std::to_string(idx[k]) + " of dimension " +
                             std::to_string(k) + " is outside 0.." + std::to_string(c[k] - 1));
    col += idx[d] * span_c;
    row += idx[d + 1] * span_r;
    span_c *= c[d];
    span_r *= c[d + 1];
  }
  return {col, row};
}

/**
 * @brief The best (largest) value over all dimensions but two, as a 2-D grid: the other
 * usual way to show a many-dimensional archive.
 * @param values  one value per cell, NaN for empty (row-major over `cells`).
 * @param cells   cells per dimension.
 * @param dim_x   dimension kept as the first (horizontal) axis.
 * @param dim_y   dimension kept as the second (vertical) axis; must differ from dim_x.
 * @return the projected grid; a cell is NaN when every cell projected onto it is empty.
 * @throws miqd::DimensionError on a size mismatch or an invalid dimension.
 */
inline Grid2D max_projection(std::span<const double> values, const std::vector<int>& cells, std::size_t dim_x,
                             std::size_t dim_y) {
  const std::size_t n = detail::checked_cell_count(cells, "max_projection");
  miqd::detail::check_size("max_projection: values", values.size(), n);
  if (dim_x >= cells.size() || dim_y >= cells.size() || dim_x == dim_y)
    throw DimensionError("max_projection: dimensions (" + std::to_string(dim_x) + ", " + std::to_string(dim_y) +
                         ") must be two different indices below " + std::to_string(cells.size()));
  Grid2D g;
  g.cols = cells[dim_x];
  g.rows = cells[dim_y];
  g.values.assign(static_cast<std::size_t>(g.cols) * static_cast<std::size_t>(g.rows),
                  std::numeric_limits<double>::quiet_NaN());
  std::vector<int> idx(cells.size(), 0);
  for (std::size_t flat = 0; flat < n; ++flat) {
    const double v = values[flat];
    double& dst = g.values[static_cast<std::size_t>(idx[dim_x]) * static_cast<std::size_t>(g.rows) +
                           static_cast<std::size_t>(idx[dim_y])];
    if (!std::isnan(v) && (std::isnan(dst) || v > dst)) dst = v;
    for (std::size_t d = cells.size(); d-- > 0;) {  // odometer in row-major order
      if (++idx[d] < cells[d]) break;
      idx[d] = 0;
    }
  }
  return g;
}

/**
 * @brief Draws an archive heatmap (see the file comment for the layout).
 *
 * @code{.cpp}
 * std::vector<double> fit(32 * 32, std::nan(""));   // from the archive: NaN = empty
 * fit[5 * 32 + 7] = 812.0;
 * miqd::io::Image img = miqd::io::render_heatmap(fit, {32, 32}, {0, 0}, {1, 1},
 *                                                {.title = "MIQD, HalfCheetah 2x3"});
 * miqd::io::write_png("archive.png", img);
 * @endcode
 *
 * @param values   one value per cell, NaN for empty cells (row-major over `cells`).
 * @param cells    cells per descriptor dimension (>= 1 dimension).
 * @param lower    descriptor lower bound per dimension (same length as `cells`).
 * @param upper    descriptor upper bound per dimension.
 * @param options  title, sizes, colour range, captions.
 * @return the picture; its size is heatmap_layout(cells, options).width x .height.
 * @throws miqd::DimensionError on mismatched sizes; miqd::NumericError when a value is
 *         infinite (only NaN may mark an empty cell).
 */
inline Image render_heatmap(std::span<const double> values, const std::vector<int>& cells,
                            const std::vector<double>& lower, const std::vector<double>& upper,
                            const HeatmapOptions& options = {}) {
  const std::size_t n = detail::checked_cell_count(cells, "render_heatmap");
  miqd::detail::check_size("render_heatmap: values", values.size(), n);
  miqd::detail::check_size("render_heatmap: lower bounds", lower.size(), cells.size());
  miqd::detail::check_size("render_heatmap: upper bounds", upper.size(), cells.size());

  // Colour range: given, or the data's extent.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::size_t filled = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = values[i];
    if (std::isnan(v)) continue;
    if (std::isinf(v)) throw NumericError("render_heatmap: value of cell " + std::to_string(i) + " is infinite");
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    ++filled;
  }
  if (!std::isnan(options.vmin)) lo = options.vmin;
  if (!std::isnan(options.vmax)) hi = options.vmax;
  const bool have_range = std::isfinite(lo) && std::isfinite(hi);
  auto to_t = [&](double v) {
    // A zero-width range (one elite, or all equal) shows the top colour.
    return hi > lo ? (v - lo) / (hi - lo) : 1.0;
  };

  const HeatmapLayout L = heatmap_layout(cells, options);
  Image img(L.width, L.height, colors::white);
  const int s = L.cell_px;
  const int plot_w = L.cols * s, plot_h = L.rows * s;
  const int bottom = L.plot_y + plot_h;

  // Cells.
  std::vector<int> idx(cells.size(), 0);
  for (std::size_t flat = 0; flat < n; ++flat) {
    if (!std::isnan(values[flat])) {
      const auto pos = heatmap_cell_position(idx, cells);
      fill_rect(img, L.plot_x + pos[0] * s, bottom - (pos[1] + 1) * s, s, s, viridis(to_t(values[flat])));
    }
    for (std::size_t d = cells.size(); d-- > 0;) {
      if (++idx[d] < cells[d]) break;
      idx[d] = 0;
    }
  }
  // Grid lines on cell borders, then darker inner-grid separators for nested layouts.
  const std::vector<int> c = detail::padded_cells(cells);
  if (options.grid_lines && s >= 4) {
    for (int k = 1; k < L.cols; ++k) fill_rect(img, L.plot_x + k * s, L.plot_y, 1, plot_h, colors::light_gray);
    for (int k = 1; k < L.rows; ++k) fill_rect(img, L.plot_x, L.plot_y + k * s, plot_w, 1, colors::light_gray);
  }
  if (c.size() > 2) {
    for (int k = c[0]; k < L.cols; k += c[0]) fill_rect(img, L.plot_x + k * s - 1, L.plot_y, 2, plot_h, colors::gray);
    for (int k = c[1]; k < L.rows; k += c[1]) fill_rect(img, L.plot_x, bottom - k * s - 1, plot_w, 2, colors::gray);
  }
  draw_rect(img, L.plot_x - 1, L.plot_y - 1, plot_w + 2, plot_h + 2, colors::black);

  // Axes: ticks over the outermost pair of dimensions (for 2-D, the only pair).
  auto name = [&](std::size_t d) {
    if (d < options.axis_names.size()) return options.axis_names[d];
    std::string s = "d";  // appended, not `"d" + ...`: GCC 12 -Wrestrict misfires on that
    s += std::to_string(d);
    return s;
  };
  const std::size_t ox = c.size() - 2, oy = c.size() - 1;  // outermost pair
  const int digits = options.label_digits;
  auto range_text = [&](std::size_t d) {
    std::string s = " ";
    s += name(d);
    s += ' ';
    s += format_number(lower[d], digits);
    s += "..";
    s += format_number(upper[d], digits);
    return s;
  };
  auto nested_caption = [&](std::size_t outer) {
    std::string s = "blocks: ";
    s += name(outer);
    s += "; inside:";
    for (std::size_t d = outer; d >= 2; d -= 2) s += range_text(d - 2);
    return s;
  };
  auto axis = [&](std::size_t d, bool horizontal) {
    const int len = horizontal ? plot_w : plot_h;
    const bool real_dim = d < cells.size();
    const double a = real_dim ? lower[d] : 0.0, b = real_dim ? upper[d] : 1.0;
    if (!real_dim) return;
    // Labels at most every 40 px (horizontal) / 14 px (vertical) so they never overlap.
    const int max_ticks = std::max(1, len / (horizontal ? 40 : 14));
    for (const double t : nice_ticks(a, b, std::min(max_ticks, 6))) {
      const double u = b != a ? (t - a) / (b - a) : 0.0;
      const int p = static_cast<int>(std::lround(u * len));
      const std::string label = format_number(t, digits);
      if (horizontal) {
        const int x = L.plot_x + std::min(p, len - 1);
        fill_rect(img, x, bottom + 1, 1, 4, colors::black);
        draw_text(img, x, bottom + 7, label, colors::black, 1, Anchor::top_center);
      } else {
        const int y = bottom - 1 - std::min(p, len - 1);
        fill_rect(img, L.plot_x - 5, y, 4, 1, colors::black);
        draw_text(img, L.plot_x - 8, y, label, colors::black, 1, Anchor::middle_right);
      }
    }
  };
  axis(ox, true);
  axis(oy, false);
  std::string x_caption = name(ox), y_caption = oy < cells.size() ? name(oy) : std::string();
  if (c.size() > 2) {
    // Nested: the ticks are the outer dimension's; the caption lists the inner ones.
    x_caption = nested_caption(ox);
    if (!y_caption.empty()) y_caption = nested_caption(oy);
  }
  draw_text(img, L.plot_x + plot_w / 2, bottom + 22, x_caption, colors::black, 1, Anchor::top_center);
  if (!y_caption.empty()) draw_text_vertical(img, 8, L.plot_y + plot_h / 2, y_caption, colors::black);
  if (!options.title.empty())
    draw_text(img, L.width / 2, 8, options.title, colors::black, 2, Anchor::top_center);

  // Colour bar: top row is exactly viridis(1), bottom row viridis(0).
  for (int j = 0; j < plot_h; ++j) {
    const double t = plot_h > 1 ? 1.0 - static_cast<double>(j) / (plot_h - 1) : 1.0;
    fill_rect(img, L.bar_x, L.plot_y + j, L.bar_w, 1, viridis(t));
  }
  draw_rect(img, L.bar_x - 1, L.plot_y - 1, L.bar_w + 2, plot_h + 2, colors::black);
  const int lx = L.bar_x + L.bar_w + 6;
  if (have_range && filled + (std::isnan(options.vmin) ? 0 : 1) > 0) {
    const double mid = 0.5 * (lo + hi);
    const int ys[3] = {L.plot_y, L.plot_y + plot_h / 2, bottom - 1};
    const double vs[3] = {hi, mid, lo};
    for (int k = 0; k < (hi > lo ? 3 : 1); ++k) {
      fill_rect(img, L.bar_x + L.bar_w + 1, ys[k], 3, 1, colors::black);
      const Anchor a = k == 0 ? Anchor::top_left : k == 1 ? Anchor::middle_left : Anchor::middle_left;
      draw_text(img, lx, k == 2 ? ys[k] - 3 : ys[k], format_number(vs[k], digits), colors::black, 1, a);
    }
  } else {
    draw_text(img, lx, L.plot_y, "empty", colors::black);
  }
  return img;
}

/**
 * @brief Draws an archive heatmap and writes it as a PNG file (atomically).
 * @param path     the PNG file.
 * @param values   one value per cell, NaN for empty cells (row-major over `cells`).
 * @param cells    cells per descriptor dimension.
 * @param lower    descriptor lower bound per dimension.
 * @param upper    descriptor upper bound per dimension.
 * @param options  title, sizes, colour range, captions.
 * @throws as render_heatmap(), and miqd::io::IoError when the file cannot be written.
 */
inline void write_heatmap_png(const std::filesystem::path& path, std::span<const double> values,
                              const std::vector<int>& cells, const std::vector<double>& lower,
                              const std::vector<double>& upper, const HeatmapOptions& options = {}) {
  write_png(path, render_heatmap(values, cells, lower, upper, options));
}

}  // namespace miqd::io
