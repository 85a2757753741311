/**
 * @file
 * @brief PNG encoder and decoder for 8-bit RGB pictures (standard library only).
 *
 * The writer produces a conforming PNG (ISO/IEC 15948, W3C "Portable Network Graphics
 * Specification", 2nd ed., 2003): the 8-byte signature, an IHDR chunk (8-bit truecolour,
 * no interlace), the image data in IDAT chunks of at most 256 KiB, and IEND; every chunk
 * carries its CRC-32. Scanlines are filtered per row with the filter (None, Sub, Up, Average
 * or Paeth) that minimises the sum of absolute byte values, the heuristic recommended by the
 * specification (section 12.8), and then zlib-compressed (io/zlib.hpp).
 *
 * The reader accepts the subset needed to read such files back and most simple PNGs from
 * other tools: bit depth 8; colour types 0 (grey), 2 (RGB), 4 (grey + alpha) and 6 (RGBA),
 * with alpha dropped; no interlace; stored, fixed or dynamic DEFLATE blocks. Other files
 * raise miqd::FormatError naming the unsupported feature; corrupt files raise FormatError
 * naming the defect (bad signature, CRC mismatch in a named chunk, truncation, ...).
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/checksum.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/image.hpp>
#include <miqd/io/zlib.hpp>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace miqd::io {

/// @brief Options of encode_png() and write_png().
struct PngOptions {
  /// Block coding of the zlib stream; Deflate::stored also disables row filtering, giving
  /// the plainest possible file.
  Deflate deflate = Deflate::fixed;
};

namespace detail {

/// The 8-byte PNG signature.
inline constexpr std::array<std::uint8_t, 8> png_signature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};

inline void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>((v >> shift) & 0xFFU));
}

inline std::uint32_t get_be32(std::span<const std::uint8_t> b, std::size_t at) {
  return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) | (std::uint32_t{b[at + 2]} << 8) |
         std::uint32_t{b[at + 3]};
}

/// Appends one chunk: length, type, data, CRC-32 of type and data.
inline void put_chunk(std::vector<std::uint8_t>& out, const char (&type)[5], std::span<const std::uint8_t> data) {
  put_be32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_be32(out, crc32(std::span<const std::uint8_t>(out).subspan(type_at)));
}

/// The Paeth predictor of PNG filter type 4 (specification section 9.4).
inline int paeth(int a, int b, int c) noexcept {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

/// Filters one scanline with filter `type` into `out` (filter byte not included).
inline void filter_row(int type, std::span<const std::uint8_t> row, std::span<const std::uint8_t> up,
                       std::size_t bpp, std::uint8_t* out) {
  for (std::size_t i = 0; i < row.size(); ++i) {
    const int a = i >= bpp ? row[i - bpp] : 0;
    const int b = up.empty() ? 0 : up[i];
    const int c = (i >= bpp && !up.empty()) ? up[i - bpp] : 0;
    int pred = 0;
    switch (type) {
      case 1: pred = a; break;
      case 2: pred = b; break;
      case 3: pred = (a + b) / 2; break;
      case 4: pred = paeth(a, b, c); break;
      default: pred = 0; break;
    }
    out[i] = static_cast<std::uint8_t>((row[i] - pred) & 0xFF);
  }
}

}  // namespace detail

/**
 * @brief Encodes a picture as PNG bytes.
 *
 * @code{.cpp}
 * miqd::io::Image img(320, 200);
 * std::vector<std::uint8_t> png = miqd::io::encode_png(img);
 * miqd::io::Image back = miqd::io::decode_png(png);   // back == img
 * @endcode
 *
 * @param image    the picture; must have at least one pixel.
 * @param options  compression settings.
 * @return the complete PNG file content.
 * @throws miqd::DimensionError when the picture is empty.
 */
inline std::vector<std::uint8_t> encode_png(const Image& image, const PngOptions& options = {}) {
  if (image.empty()) throw DimensionError("encode_png: the picture has no pixels (PNG needs width, height >= 1)");
  const std::size_t w = static_cast<std::size_t>(image.width()), h = static_cast<std::size_t>(image.height());
  const std::size_t stride = w * 3;
  const std::vector<std::uint8_t>& px = image.data();

  // Raw stream: each scanline preceded by its filter-type byte.
  std::vector<std::uint8_t> raw((stride + 1) * h);
  std::vector<std::uint8_t> trial(stride);
  for (std::size_t y = 0; y < h; ++y) {
    const std::span<const std::uint8_t> row(px.data() + y * stride, stride);
    const std::span<const std::uint8_t> up =
        y == 0 ? std::span<const std::uint8_t>() : std::span<const std::uint8_t>(px.data() + (y - 1) * stride, stride);
    std::uint8_t* dst = raw.data() + y * (stride + 1);
    int best = 0;
    if (options.deflate != Deflate::stored) {
      long best_cost = -1;
      for (int type = 0; type < 5; ++type) {
        detail::filter_row(type, row, up, 3, trial.data());
        long cost = 0;
        for (const std::uint8_t v : trial) cost += v < 128 ? v : 256 - v;  // |signed byte|
        if (best_cost < 0 || cost < best_cost) {
          best_cost = cost;
          best = type;
        }
      }
    }
    dst[0] = static_cast<std::uint8_t>(best);
    detail::filter_row(best, row, up, 3, dst + 1);
  }

  std::vector<std::uint8_t> out(detail::png_signature.begin(), detail::png_signature.end());
  std::vector<std::uint8_t> ihdr;
  detail::put_be32(ihdr, static_cast<std::uint32_t>(w));
  detail::put_be32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // depth 8, truecolour, deflate, adaptive filter, no interlace
  detail::put_chunk(out, "IHDR", ihdr);
  const std::vector<std::uint8_t> z = zlib_compress(raw, options.deflate);
  constexpr std::size_t max_idat = std::size_t{1} << 18;
  for (std::size_t at = 0; at < z.size(); at += max_idat)
    detail::put_chunk(out, "IDAT", std::span<const std::uint8_t>(z).subspan(at, std::min(max_idat, z.size() - at)));
  detail::put_chunk(out, "IEND", {});
  return out;
}

/**
 * @brief Writes a picture to a PNG file, atomically (see write_file_atomic()).
 * @param path     the file to create or replace.
 * @param image    the picture; must have at least one pixel.
 * @param options  compression settings.
 * @throws miqd::DimensionError when the picture is empty; miqd::io::IoError when the file
 *         cannot be written.
 */
inline void write_png(const std::filesystem::path& path, const Image& image, const PngOptions& options = {}) {
  write_file_atomic(path, encode_png(image, options));
}

/**
 * @brief Decodes PNG bytes (the subset described in the file comment) into an RGB picture.
 * @param png   the complete file content.
 * @param name  how the data is named in error messages (e.g. the file name).
 * @return the picture.
 * @throws miqd::FormatError naming the defect or the unsupported feature.
 */
inline Image decode_png(std::span<const std::uint8_t> png, const std::string& name = "PNG data") {
  auto fail = [&](const std::string& what) -> FormatError { return FormatError(name + ": " + what); };
  if (png.size() < 8 || !std::equal(detail::png_signature.begin(), detail::png_signature.end(), png.begin()))
    throw fail("bad signature (not a PNG file)");
  std::size_t at = 8;
  std::uint32_t width = 0, height = 0;
  int color_type = -1;
  std::vector<std::uint8_t> z;
  bool seen_end = false;
  while (!seen_end) {
    if (png.size() - at < 12) throw fail("truncated (chunk header past the end of the data)");
    const std::uint32_t len = detail::get_be32(png, at);
    const std::string type(reinterpret_cast<const char*>(png.data() + at + 4), 4);
    if (len > png.size() - at - 12) throw fail("truncated (chunk " + type + " runs past the end of the data)");
    const std::span<const std::uint8_t> data = png.subspan(at + 8, len);
    const std::uint32_t crc = detail::get_be32(png, at + 8 + len);
    if (crc32(png.subspan(at + 4, len + 4)) != crc) throw fail("CRC mismatch in chunk " + type);
    at += 12 + static_cast<std::size_t>(len);
    if (color_type < 0 && type != "IHDR") throw fail("first chunk is " + type + ", not IHDR");
    if (type == "IHDR") {
      if (color_type >= 0) throw fail("more than one IHDR chunk");
      if (len != 13) throw fail("IHDR has length " + std::to_string(len) + ", not 13");
      width = detail::get_be32(data, 0);
      height = detail::get_be32(data, 4);
      const int depth = data[8];
      color_type = data[9];
      if (width == 0 || height == 0 || width > (1U << 24) || height > (1U << 24))
        throw fail("unsupported size " + std::to_string(width) + " x " + std::to_string(height));
      if (depth != 8) throw fail("unsupported bit depth " + std::to_string(depth) + " (only 8 is read)");
      if (color_type != 0 && color_type != 2 && color_type != 4 && color_type != 6)
        throw fail("unsupported colour type " + std::to_string(color_type) + " (0, 2, 4 and 6 are read)");
      if (data[10] != 0 || data[11] != 0) throw fail("unknown compression or filter method");
      if (data[12] != 0) throw fail("interlaced images are not supported");
    } else if (type == "IDAT") {
      z.insert(z.end(), data.begin(), data.end());
    } else if (type == "IEND") {
      seen_end = true;
    } else if ((type[0] & 0x20) == 0) {
      // Upper-case first letter: a critical chunk whose meaning we would have to know.
      throw fail("unsupported critical chunk " + type);
    }
  }
  if (z.empty()) throw fail("no IDAT chunk");
  const std::size_t channels = color_type == 0 ? 1 : color_type == 4 ? 2 : color_type == 2 ? 3 : 4;
  const std::size_t stride = width * channels;
  const std::size_t expected = (stride + 1) * height;
  std::vector<std::uint8_t> raw;
  try {
    raw = zlib_decompress(z, expected);
  } catch (const FormatError& e) {
    throw fail(std::string("image data: ") + e.what());
  }
  if (raw.size() != expected)
    throw fail("image data has " + std::to_string(raw.size()) + " bytes, expected " + std::to_string(expected));

  // Undo the filters in place; `prior` is the already reconstructed previous row.
  for (std::size_t y = 0; y < height; ++y) {
    std::uint8_t* row = raw.data() + y * (stride + 1);
    const int type = row[0];
    std::uint8_t* cur = row + 1;
    const std::uint8_t* prior = y == 0 ? nullptr : raw.data() + (y - 1) * (stride + 1) + 1;
    if (type > 4) throw fail("unknown filter type " + std::to_string(type) + " on row " + std::to_string(y));
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= channels ? cur[i - channels] : 0;
      const int b = prior ? prior[i] : 0;
      const int c = (prior && i >= channels) ? prior[i - channels] : 0;
      int pred = 0;
      switch (type) {
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) / 2; break;
        case 4: pred = detail::paeth(a, b, c); break;
        default: break;
      }
      cur[i] = static_cast<std::uint8_t>((cur[i] + pred) & 0xFF);
    }
  }
  Image image(static_cast<int>(width), static_cast<int>(height));
  std::vector<std::uint8_t>& px = image.data();
  for (std::size_t y = 0; y < height; ++y) {
    const std::uint8_t* src = raw.data() + y * (stride + 1) + 1;
    for (std::size_t x = 0; x < width; ++x) {
      const std::uint8_t* s = src + x * channels;
      std::uint8_t* d = px.data() + (y * width + x) * 3;
      if (channels <= 2) {
        d[0] = d[1] = d[2] = s[0];
      } else {
        d[0] = s[0];
        d[1] = s[1];
        d[2] = s[2];
      }
    }
  }
  return image;
}

/**
 * @brief Reads a PNG file (the subset described in the file comment).
 * @param path  the file.
 * @return the picture.
 * @throws miqd::io::IoError when the file cannot be read; miqd::FormatError naming the file
 *         and the defect when its content is not a readable PNG.
 */
inline Image read_png(const std::filesystem::path& path) { return decode_png(read_file(path), path.string()); }

}  // namespace miqd::io
