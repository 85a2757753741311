/**
 * @file
 * @brief miqd::io::Image, an 8-bit RGB raster, and miqd::io::Rgb, its pixel type.
 *
 * The picture type shared by the PNG codec (io/png.hpp), the drawing toolkit
 * (io/raster.hpp) and the plots (io/heatmap.hpp, io/curves.hpp). Pixels are stored row by
 * row from the top-left corner, three bytes (red, green, blue) each, which is exactly the
 * scanline layout of an 8-bit RGB PNG.
 */
#pragma once

#include <miqd/core/error.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace miqd::io {

/// @brief An 8-bit sRGB colour.
struct Rgb {
  std::uint8_t r = 0;  ///< red, 0..255
  std::uint8_t g = 0;  ///< green, 0..255
  std::uint8_t b = 0;  ///< blue, 0..255

  /// @brief Component-wise equality.
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

/// @brief Common colours used by the plots.
namespace colors {
inline constexpr Rgb white{255, 255, 255};  ///< background and empty archive cells
inline constexpr Rgb black{0, 0, 0};        ///< text, axes and frames
inline constexpr Rgb light_gray{220, 220, 220};  ///< grid lines
inline constexpr Rgb gray{128, 128, 128};   ///< secondary lines
}  // namespace colors

/**
 * @brief An RGB raster of `width` x `height` pixels, origin at the top-left corner.
 *
 * @code{.cpp}
 * miqd::io::Image img(64, 32);                  // white
 * img.set(3, 4, {255, 0, 0});                   // checked: throws outside the picture
 * img.set_clipped(-1, 4, {0, 0, 0});            // drawing helper: ignored outside
 * miqd::io::Rgb c = img.at(3, 4);
 * @endcode
 */
class Image {
 public:
  /// @brief An empty (0 x 0) picture.
  Image() = default;

  /**
   * @brief A picture filled with one colour.
   * @param width   pixels per row, 0..2^24.
   * @param height  rows, 0..2^24.
   * @param fill    initial colour of every pixel.
   * @throws miqd::DimensionError when a size is negative or larger than 2^24.
   */
  Image(int width, int height, Rgb fill = colors::white) : width_(width), height_(height) {
    constexpr int limit = 1 << 24;
    if (width < 0 || height < 0 || width > limit || height > limit)
      throw DimensionError("Image: size " + std::to_string(width) + " x " + std::to_string(height) +
                           " is outside 0..2^24");
    data_.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
    for (std::size_t i = 0; i < data_.size(); i += 3) {
      data_[i] = fill.r;
      data_[i + 1] = fill.g;
      data_[i + 2] = fill.b;
    }
  }

  /// @brief Pixels per row.
  int width() const noexcept { return width_; }
  /// @brief Number of rows.
  int height() const noexcept { return height_; }
  /// @brief True when the picture has no pixels.
  bool empty() const noexcept { return data_.empty(); }

  /// @brief Whether (x, y) lies inside the picture.
  /// @param x column. @param y row.
  bool contains(int x, int y) const noexcept { return x >= 0 && y >= 0 && x < width_ && y < height_; }

  /**
   * @brief The colour at column `x`, row `y`.
   * @param x column, 0 at the left. @param y row, 0 at the top.
   * @throws miqd::DimensionError outside the picture.
   */
  Rgb at(int x, int y) const {
    check(x, y);
    const std::size_t i = index(x, y);
    return {data_[i], data_[i + 1], data_[i + 2]};
  }

  /**
   * @brief Sets the colour at (x, y).
   * @param x column. @param y row. @param c the colour.
   * @throws miqd::DimensionError outside the picture.
   */
  void set(int x, int y, Rgb c) {
    check(x, y);
    put(index(x, y), c);
  }

  /**
   * @brief Sets the colour at (x, y) when inside the picture and does nothing otherwise;
   * drawing code uses it so that shapes crossing the border are simply cut.
   * @param x column. @param y row. @param c the colour.
   */
  void set_clipped(int x, int y, Rgb c) noexcept {
    if (contains(x, y)) put(index(x, y), c);
  }

  /// @brief The pixel bytes, rows top to bottom, R G B per pixel, no padding.
  const std::vector<std::uint8_t>& data() const noexcept { return data_; }
  /// @brief Mutable pixel bytes (same layout as data()).
  std::vector<std::uint8_t>& data() noexcept { return data_; }

  /// @brief Pixel-wise equality (sizes and every byte).
  friend bool operator==(const Image&, const Image&) = default;

 private:
  std::size_t index(int x, int y) const noexcept {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x)) * 3;
  }
  void put(std::size_t i, Rgb c) noexcept {
    data_[i] = c.r;
    data_[i + 1] = c.g;
    data_[i + 2] = c.b;
  }
  void check(int x, int y) const {
    if (!contains(x, y))
      throw DimensionError("Image: pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                           ") outside the " + std::to_string(width_) + " x " + std::to_string(height_) +
                           " picture");
  }

  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> data_;
};

}  // namespace miqd::io
