/**
 * @file
 * @brief Training curves: stacked line plots (by default QD-score, coverage and maximum
 * fitness) against iterations or evaluations, as a picture or a PNG file.
 *
 * Each series gets its own panel with its own y range, as in the learning-curve figures of
 * QD-RL papers, since the three metrics live on unrelated scales. Panels share the x axis.
 * Non-finite values (NaN, e.g. a metric not logged at an iteration) leave a gap in the line
 * instead of being drawn at a made-up height.
 *
 * Picture size: width = options.width; height = top + panels * options.panel_height + 20,
 * where top = 8, plus 26 when there is a title. In a panel, the plot box starts 18 px
 * below the panel top and ends 30 px above the panel bottom (room for the x tick labels);
 * it spans columns 80 .. width - 20.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/image.hpp>
#include <miqd/io/png.hpp>
#include <miqd/io/raster.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace miqd::io {

/// @brief One curve: a name (panel caption), values (one per x) and a colour.
struct CurveSeries {
  std::string name{};            ///< caption of the panel
  std::vector<double> values{};  ///< one value per x position; NaN leaves a gap
  Rgb color{31, 119, 180};       ///< line colour
};

/// @brief Options of render_curves().
struct CurvesOptions {
  std::string title{};                 ///< drawn at double size above the panels; none when empty
  std::string x_label = "iteration";   ///< caption of the shared x axis
  int width = 720;                     ///< picture width in pixels (>= 160)
  int panel_height = 180;              ///< height of each panel in pixels (>= 80)
  int line_px = 2;                     ///< line thickness in pixels
  int label_digits = 4;                ///< significant digits of tick labels
};

/// @brief Geometry of one panel's plot box, in pixels (see the file comment).
struct CurvePanelBox {
  int x = 0;  ///< left column of the plot box
  int y = 0;  ///< top row of the plot box
  int w = 0;  ///< width of the plot box
  int h = 0;  ///< height of the plot box
};

/**
 * @brief Where panel `k` of a curves picture draws its plot box.
 * @param k        panel index, 0 at the top.
 * @param options  the options render_curves() gets.
 * @return the plot box.
 */
inline CurvePanelBox curve_panel_box(int k, const CurvesOptions& options = {}) {
  const int top = 8 + (options.title.empty() ? 0 : 26);
  const int panel_y = top + k * options.panel_height;
  return {80, panel_y + 18, options.width - 100, options.panel_height - 48};
}

/**
 * @brief Draws stacked line plots sharing one x axis.
 *
 * @code{.cpp}
 * std::vector<double> it = {0, 10, 20, 30};
 * miqd::io::Image img = miqd::io::render_curves(
 *     it, std::vector<miqd::io::CurveSeries>{{"QD-score", {0, 50, 80, 95}}, {"coverage", {0, .1, .2, .25}}});
 * @endcode
 *
 * @param x        x positions (iterations or evaluations), one per point.
 * @param series   one panel per series, top to bottom; each has x.size() values.
 * @param options  size, title, captions.
 * @return the picture (size in the file comment).
 * @throws miqd::DimensionError when a series length differs from x.size(), there is no
 *         series, or the size options are too small; miqd::NumericError when an x value is
 *         not finite.
 */
inline Image render_curves(std::span<const double> x, std::span<const CurveSeries> series,
                           const CurvesOptions& options = {}) {
  if (series.empty()) throw DimensionError("render_curves: no series to draw");
  if (options.width < 160 || options.panel_height < 80)
    throw DimensionError("render_curves: width must be >= 160 and panel_height >= 80 (got " +
                         std::to_string(options.width) + ", " + std::to_string(options.panel_height) + ")");
  for (const auto& s : series) miqd::detail::check_size(("render_curves: series '" + s.name + "'").c_str(), s.values.size(), x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) throw NumericError("render_curves: x value " + std::to_string(i) + " is not finite");

  const int n = static_cast<int>(series.size());
  const int top = 8 + (options.title.empty() ? 0 : 26);
  Image img(options.width, top + n * options.panel_height + 20, colors::white);
  if (!options.title.empty()) draw_text(img, options.width / 2, 8, options.title, colors::black, 2, Anchor::top_center);

  double x0 = 0.0, x1 = 1.0;
  if (!x.empty()) {
    const auto [mn, mx] = std::minmax_element(x.begin(), x.end());
    x0 = *mn;
    x1 = *mx;
    if (x1 == x0) {
      x0 -= 0.5;
      x1 += 0.5;
    }
  }
  const int digits = options.label_digits;
  for (int k = 0; k < n; ++k) {
    const CurveSeries& s = series[static_cast<std::size_t>(k)];
    const CurvePanelBox b = curve_panel_box(k, options);
    double y0 = std::numeric_limits<double>::infinity(), y1 = -y0;
    for (const double v : s.values)
      if (std::isfinite(v)) {
        y0 = std::min(y0, v);
        y1 = std::max(y1, v);
      }
    const bool any = std::isfinite(y0);
    if (!any) {
      y0 = 0.0;
      y1 = 1.0;
    } else if (y1 == y0) {
      const double pad = y0 == 0.0 ? 1.0 : std::abs(y0) * 0.05;
      y0 -= pad;
      y1 += pad;
    } else {
      const double pad = 0.05 * (y1 - y0);  // keep the line off the frame
      y0 -= pad;
      y1 += pad;
    }
    auto px = [&](double v) { return b.x + static_cast<int>(std::lround((v - x0) / (x1 - x0) * (b.w - 1))); };
    auto py = [&](double v) { return b.y + b.h - 1 - static_cast<int>(std::lround((v - y0) / (y1 - y0) * (b.h - 1))); };

    // Horizontal grid and y ticks, then x ticks; the frame goes on top of the grid.
    const int max_y_ticks = std::max(2, std::min(6, b.h / 24));
    for (const double t : nice_ticks(y0, y1, max_y_ticks)) {
      const int yy = py(t);
      fill_rect(img, b.x, yy, b.w, 1, {235, 235, 235});
      fill_rect(img, b.x - 5, yy, 4, 1, colors::black);
      draw_text(img, b.x - 8, yy, format_number(t, digits), colors::black, 1, Anchor::middle_right);
    }
    for (const double t : nice_ticks(x0, x1, std::max(2, std::min(8, b.w / 70)))) {
      const int xx = px(t);
      fill_rect(img, xx, b.y + b.h, 1, 4, colors::black);
      draw_text(img, xx, b.y + b.h + 7, format_number(t, digits), colors::black, 1, Anchor::top_center);
    }
    draw_rect(img, b.x - 1, b.y - 1, b.w + 2, b.h + 2, colors::black);
    draw_text(img, b.x, b.y - 13, s.name, colors::black);
    if (!any) {
      draw_text(img, b.x + b.w / 2, b.y + b.h / 2, "no data", colors::gray, 1, Anchor::center);
      continue;
    }
    // The line; an isolated finite point (neighbours NaN or a single point) is a dot.
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!std::isfinite(s.values[i])) continue;
      const bool next = i + 1 < x.size() && std::isfinite(s.values[i + 1]);
      const bool prev = i > 0 && std::isfinite(s.values[i - 1]);
      if (next) draw_line(img, px(x[i]), py(s.values[i]), px(x[i + 1]), py(s.values[i + 1]), s.color, options.line_px);
      else if (!prev) fill_rect(img, px(x[i]) - 1, py(s.values[i]) - 1, 3, 3, s.color);
    }
  }
  draw_text(img, 80 + (options.width - 100) / 2, img.height() - 14, options.x_label, colors::black, 1,
            Anchor::top_center);
  return img;
}

/**
 * @brief The three standard QD panels: QD-score, coverage and maximum fitness.
 * @param x            iterations (or evaluations), one per logged point.
 * @param qd_score     QD-score per point.
 * @param coverage     coverage per point (fraction or percentage, as logged).
 * @param max_fitness  best fitness in the archive per point.
 * @param options      size, title, captions.
 * @return the picture.
 * @throws as render_curves().
 */
inline Image render_qd_curves(std::span<const double> x, std::span<const double> qd_score,
                              std::span<const double> coverage, std::span<const double> max_fitness,
                              const CurvesOptions& options = {}) {
  const std::array<CurveSeries, 3> series = {{
      {"QD-score", {qd_score.begin(), qd_score.end()}, {68, 1, 84}},
      {"coverage", {coverage.begin(), coverage.end()}, {33, 144, 140}},
      {"max fitness", {max_fitness.begin(), max_fitness.end()}, {200, 110, 0}},
  }};
  return render_curves(x, series, options);
}

/**
 * @brief Draws the three standard QD panels and writes them as a PNG file (atomically).
 * @param path         the PNG file.
 * @param x            iterations (or evaluations).
 * @param qd_score     QD-score per point.
 * @param coverage     coverage per point.
 * @param max_fitness  best fitness per point.
 * @param options      size, title, captions.
 * @throws as render_curves(), and miqd::io::IoError when the file cannot be written.
 */
inline void write_qd_curves_png(const std::filesystem::path& path, std::span<const double> x,
                                std::span<const double> qd_score, std::span<const double> coverage,
                                std::span<const double> max_fitness, const CurvesOptions& options = {}) {
  write_png(path, render_qd_curves(x, qd_score, coverage, max_fitness, options));
}

}  // namespace miqd::io
