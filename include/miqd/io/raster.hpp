/**
 * @file
 * @brief A tiny raster toolkit: rectangles, lines and text in a built-in 5 x 7 bitmap font,
 * plus the tick placement shared by the plots (number labels: io/format.hpp).
 *
 * Everything draws into a miqd::io::Image and clips at its border, so callers may draw
 * shapes that cross the edge. The font covers printable ASCII (32..126); its glyphs were
 * drawn for this library, 5 pixels wide and 7 high, with a 1-pixel gap between characters
 * (a cell of 6 x 7) and integer scaling for titles. Characters outside that range are drawn
 * as a hollow box so that missing glyphs are visible rather than silently dropped.
 */
#pragma once

#include <miqd/io/format.hpp>
#include <miqd/io/image.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace miqd::io {

namespace detail {

/// Rows of the glyphs for characters 32..126, top row first; bit 4 is the leftmost pixel.
inline constexpr std::array<std::array<std::uint8_t, 7>, 95> font5x7 = {{
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00},  // ' '
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04},  // '!'
    {0x0A, 0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00},  // '"'
    {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A},  // '#'
    {0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04},  // '$'
    {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03},  // '%'
    {0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D},  // '&'
    {0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00},  // "'"
    {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02},  // '('
    {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08},  // ')'
    {0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00},  // '*'
    {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00},  // '+'
    {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08},  // ','
    {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00},  // '-'
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C},  // '.'
    {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00},  // '/'
    {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E},  // '0'
    {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},  // '1'
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F},  // '2'
    {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E},  // '3'
    {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02},  // '4'
    {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},  // '5'
    {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E},  // '6'
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},  // '7'
    {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E},  // '8'
    {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C},  // '9'
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00},  // ':'
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x04, 0x08},  // ';'
    {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02},  // '<'
    {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00},  // '='
    {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08},  // '>'
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04},  // '?'
    {0x0E, 0x11, 0x01, 0x0D, 0x15, 0x15, 0x0E},  // '@'
    {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // 'A'
    {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},  // 'B'
    {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E},  // 'C'
    {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C},  // 'D'
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F},  // 'E'
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},  // 'F'
    {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F},  // 'G'
    {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // 'H'
    {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // 'I'
    {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},  // 'J'
    {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11},  // 'K'
    {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},  // 'L'
    {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11},  // 'M'
    {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},  // 'N'
    {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // 'O'
    {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},  // 'P'
    {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D},  // 'Q'
    {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},  // 'R'
    {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E},  // 'S'
    {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // 'T'
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // 'U'
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},  // 'V'
    {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A},  // 'W'
    {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},  // 'X'
    {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04},  // 'Y'
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F},  // 'Z'
    {0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E},  // '['
    {0x00, 0x10, 0x08, 0x04, 0x02, 0x01, 0x00},  // '\\'
    {0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E},  // ']'
    {0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00},  // '^'
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F},  // '_'
    {0x08, 0x04, 0x02, 0x00, 0x00, 0x00, 0x00},  // '`'
    {0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F},  // 'a'
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E},  // 'b'
    {0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E},  // 'c'
    {0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F},  // 'd'
    {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E},  // 'e'
    {0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08},  // 'f'
    {0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E},  // 'g'
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11},  // 'h'
    {0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E},  // 'i'
    {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C},  // 'j'
    {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12},  // 'k'
    {0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // 'l'
    {0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11},  // 'm'
    {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11},  // 'n'
    {0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E},  // 'o'
    {0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10},  // 'p'
    {0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01},  // 'q'
    {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10},  // 'r'
    {0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E},  // 's'
    {0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06},  // 't'
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D},  // 'u'
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04},  // 'v'
    {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A},  // 'w'
    {0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11},  // 'x'
    {0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E},  // 'y'
    {0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F},  // 'z'
    {0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02},  // '{'
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // '|'
    {0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08},  // '}'
    {0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00},  // '~'
}};

/// Hollow box drawn for characters outside the font.
inline constexpr std::array<std::uint8_t, 7> missing_glyph = {0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F};

inline const std::array<std::uint8_t, 7>& glyph(char c) noexcept {
  const int code = static_cast<unsigned char>(c);
  return (code >= 32 && code <= 126) ? font5x7[static_cast<std::size_t>(code - 32)] : missing_glyph;
}

}  // namespace detail

/// @brief Width of one glyph of the built-in font, in font pixels.
inline constexpr int glyph_width = 5;
/// @brief Height of one glyph of the built-in font, in font pixels.
inline constexpr int glyph_height = 7;
/// @brief Horizontal advance per character (glyph plus gap), in font pixels.
inline constexpr int glyph_advance = 6;

/// @brief Where the point given to draw_text() sits relative to the text's bounding box.
enum class Anchor {
  top_left,       ///< the point is the top-left corner
  top_center,     ///< the point is the middle of the top edge
  top_right,      ///< the point is the top-right corner
  middle_left,    ///< the point is the middle of the left edge
  center,         ///< the point is the centre
  middle_right,   ///< the point is the middle of the right edge
  bottom_center,  ///< the point is the middle of the bottom edge
};

/**
 * @brief Fills an axis-aligned rectangle, clipped to the picture.
 * @param img the picture. @param x left column. @param y top row.
 * @param w width in pixels (nothing drawn when <= 0). @param h height in pixels.
 * @param color the colour.
 */
inline void fill_rect(Image& img, int x, int y, int w, int h, Rgb color) {
  const int x0 = std::max(x, 0), y0 = std::max(y, 0);
  const int x1 = std::min(x + w, img.width()), y1 = std::min(y + h, img.height());
  for (int yy = y0; yy < y1; ++yy)
    for (int xx = x0; xx < x1; ++xx) img.set_clipped(xx, yy, color);
}

/**
 * @brief Draws the 1-pixel outline of a rectangle, clipped to the picture.
 * @param img the picture. @param x left column. @param y top row.
 * @param w width in pixels. @param h height in pixels. @param color the colour.
 */
inline void draw_rect(Image& img, int x, int y, int w, int h, Rgb color) {
  if (w <= 0 || h <= 0) return;
  fill_rect(img, x, y, w, 1, color);
  fill_rect(img, x, y + h - 1, w, 1, color);
  fill_rect(img, x, y, 1, h, color);
  fill_rect(img, x + w - 1, y, 1, h, color);
}

/**
 * @brief Draws a straight line between two pixels (Bresenham), clipped to the picture.
 * @param img the picture.
 * @param x0 first end, column. @param y0 first end, row.
 * @param x1 second end, column. @param y1 second end, row.
 * @param color the colour.
 * @param thickness side of the square brush, in pixels (>= 1).
 */
inline void draw_line(Image& img, int x0, int y0, int x1, int y1, Rgb color, int thickness = 1) {
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  const int t = std::max(thickness, 1), off = (t - 1) / 2;
  int err = dx + dy;
  for (;;) {
    fill_rect(img, x0 - off, y0 - off, t, t, color);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) {
      err += dy;
      x0 += sx;
    }
    if (e2 <= dx) {
      err += dx;
      y0 += sy;
    }
  }
}

/**
 * @brief Width in pixels of a line of text in the built-in font.
 * @param text the characters (no line breaks). @param scale integer magnification (>= 1).
 * @return 0 for empty text, otherwise characters * 6 * scale - scale (no trailing gap).
 */
inline int text_width(std::string_view text, int scale = 1) noexcept {
  const int s = std::max(scale, 1);
  return text.empty() ? 0 : static_cast<int>(text.size()) * glyph_advance * s - s;
}

/// @brief Height in pixels of a line of text (7 * scale). @param scale magnification (>= 1).
inline int text_height(int scale = 1) noexcept { return glyph_height * std::max(scale, 1); }

/**
 * @brief Draws one line of text in the built-in font, clipped to the picture.
 * @param img the picture.
 * @param x column of the anchor point. @param y row of the anchor point.
 * @param text the characters (no line breaks).
 * @param color the ink.
 * @param scale integer magnification (>= 1).
 * @param anchor which point of the text's box (x, y) is.
 */
inline void draw_text(Image& img, int x, int y, std::string_view text, Rgb color, int scale = 1,
                      Anchor anchor = Anchor::top_left) {
  const int s = std::max(scale, 1);
  const int w = text_width(text, s), h = text_height(s);
  switch (anchor) {
    case Anchor::top_left: break;
    case Anchor::top_center: x -= w / 2; break;
    case Anchor::top_right: x -= w; break;
    case Anchor::middle_left: y -= h / 2; break;
    case Anchor::center: x -= w / 2; y -= h / 2; break;
    case Anchor::middle_right: x -= w; y -= h / 2; break;
    case Anchor::bottom_center: x -= w / 2; y -= h; break;
  }
  for (const char c : text) {
    const auto& g = detail::glyph(c);
    for (int row = 0; row < glyph_height; ++row)
      for (int col = 0; col < glyph_width; ++col)
        if ((g[static_cast<std::size_t>(row)] >> (glyph_width - 1 - col)) & 1U)
          fill_rect(img, x + col * s, y + row * s, s, s, color);
    x += glyph_advance * s;
  }
}

/**
 * @brief Draws text rotated 90 degrees counter-clockwise (reading upwards), as for a y-axis
 * caption; (x, y) is the centre of the rotated text.
 * @param img the picture. @param x centre column. @param y centre row.
 * @param text the characters. @param color the ink. @param scale magnification (>= 1).
 */
inline void draw_text_vertical(Image& img, int x, int y, std::string_view text, Rgb color, int scale = 1) {
  const int s = std::max(scale, 1);
  const int len = text_width(text, s), h = text_height(s);
  // In the rotated frame, text column u runs from the bottom up and glyph row v from left
  // to right: pixel (u, v) of the unrotated text lands at (left + v, bottom - u).
  const int left = x - h / 2, bottom = y + len / 2;
  int u0 = 0;
  for (const char c : text) {
    const auto& g = detail::glyph(c);
    for (int row = 0; row < glyph_height; ++row)
      for (int col = 0; col < glyph_width; ++col)
        if ((g[static_cast<std::size_t>(row)] >> (glyph_width - 1 - col)) & 1U)
          fill_rect(img, left + row * s, bottom - u0 - (col + 1) * s + 1, s, s, color);
    u0 += glyph_advance * s;
  }
}

/**
 * @brief Round tick positions covering [lo, hi]: multiples of 1, 2 or 5 times a power of
 * ten, about `target` of them, all inside the closed range (Heckbert, 1990, "Nice numbers
 * for graph labels", Graphics Gems).
 * @param lo range start. @param hi range end (if equal to lo, that single value is returned).
 * @param target wanted number of intervals (>= 1).
 * @return increasing tick values.
 */
inline std::vector<double> nice_ticks(double lo, double hi, int target = 5) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  const double raw = (hi - lo) / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double step = (f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0) * mag;
  std::vector<double> ticks;
  const double eps = step * 1e-9;
  for (double k = std::ceil((lo - eps) / step);; k += 1.0) {
    const double t = k * step;
    if (t > hi + eps) break;
    ticks.push_back(std::abs(t) < eps ? 0.0 : t);
  }
  return ticks;
}

}  // namespace miqd::io
