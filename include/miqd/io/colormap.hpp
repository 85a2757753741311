/**
 * @file
 * @brief Colour maps for the archive heatmaps: a viridis approximation and piecewise-linear
 * maps from control points.
 *
 * viridis (van der Walt & Smith, 2015, the matplotlib default colour map) is perceptually
 * uniform, readable in grey scale and by colour-blind readers, which is why QD papers, the
 * MIQD paper's Figure 4 included, colour archives with it. miqd does not ship the 256-entry
 * table: viridis() interpolates linearly, in sRGB, between nine samples of it taken at
 * t = 0, 1/8, ..., 1. This is an approximation: it matches the sampled colours exactly and
 * stays within a few units per channel of the true map in between, which is invisible in a
 * plot, but it is not bit-identical to matplotlib.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/image.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

namespace miqd::io {

/// @brief One control point of a piecewise-linear colour map.
struct ColorStop {
  double t = 0.0;  ///< position in [0, 1]; stops are sorted by it
  Rgb color{};       ///< the colour at that position
};

/**
 * @brief Piecewise-linear interpolation between colour stops.
 * @param stops control points sorted by increasing t (at least one).
 * @param t position; clamped to [stops.front().t, stops.back().t]; NaN gives the first stop.
 * @return the interpolated colour, each channel rounded to the nearest integer.
 * @throws miqd::DimensionError when `stops` is empty.
 */
inline Rgb interpolate_colormap(std::span<const ColorStop> stops, double t) {
  if (stops.empty()) throw DimensionError("interpolate_colormap: no colour stops");
  if (!(t > stops.front().t)) return stops.front().color;
  if (t >= stops.back().t) return stops.back().color;
  std::size_t i = 1;
  while (stops[i].t < t) ++i;
  const ColorStop& a = stops[i - 1];
  const ColorStop& b = stops[i];
  const double u = b.t > a.t ? (t - a.t) / (b.t - a.t) : 1.0;
  auto mix = [u](std::uint8_t p, std::uint8_t q) {
    return static_cast<std::uint8_t>(std::lround(p + (q - p) * u));
  };
  return {mix(a.color.r, b.color.r), mix(a.color.g, b.color.g), mix(a.color.b, b.color.b)};
}

/// @brief The nine viridis samples (t = k/8) that viridis() interpolates between.
inline constexpr std::array<ColorStop, 9> viridis_stops = {{
    {0.000, {68, 1, 84}},  // #440154
    {0.125, {71, 45, 123}},  // #472D7B
    {0.250, {59, 82, 139}},  // #3B528B
    {0.375, {44, 114, 142}},  // #2C728E
    {0.500, {33, 144, 140}},  // #21908C
    {0.625, {39, 173, 129}},  // #27AD81
    {0.750, {93, 200, 99}},  // #5DC863
    {0.875, {170, 220, 50}},  // #AADC32
    {1.000, {253, 231, 37}},  // #FDE725
}};

/**
 * @brief The viridis colour map (approximation, see the file comment): dark purple at 0,
 * teal at 0.5, yellow at 1.
 * @param t position in [0, 1] (clamped).
 * @return the colour.
 */
inline Rgb viridis(double t) { return interpolate_colormap(viridis_stops, t); }

}  // namespace miqd::io
