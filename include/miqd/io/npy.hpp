/**
 * @file
 * @brief Arrays in NumPy's `.npy` format (version 1.0), which numpy.load(), QDax-style
 * tooling, Julia's NPZ and most array libraries read.
 *
 * A file is the 6-byte magic `\x93NUMPY`, the version bytes 1 and 0, a little-endian
 * uint16 header length, and an ASCII header: a Python dict literal such as
 * `{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }`, padded with spaces and
 * ended by `'\n'` so that the data starts at a multiple of 64 bytes (numpy's own
 * alignment). The data follows in C order (last index fastest), little-endian. Supported
 * element types: float (`<f4`), double (`<f8`) and std::int64_t (`<i8`).
 *
 * @code{.cpp}
 * std::vector<float> d = {1, 2, 3, 4, 5, 6};
 * miqd::io::write_npy("out/d.npy", std::span<const float>(d), {2, 3});   // np.load -> 2 x 3
 * @endcode
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/file.hpp>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace miqd::io {

/// @brief The `.npy` type string of an element type: `<f4`, `<f8` or `<i8`.
/// @tparam T float, double or std::int64_t.
template <class T>
constexpr const char* npy_descr() noexcept {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int64_t>,
                "npy: element type must be float, double or std::int64_t");
  if constexpr (std::is_same_v<T, float>) return "<f4";
  else if constexpr (std::is_same_v<T, double>) return "<f8";
  else return "<i8";
}

/**
 * @brief The header of a `.npy` file (magic, version, length and padded dict).
 * @tparam T the element type.
 * @param shape the array's shape (empty: a scalar).
 * @return the bytes before the data; their count is a multiple of 64.
 */
template <class T>
std::string npy_header(std::span<const std::size_t> shape) {
  std::string dict = std::string("{'descr': '") + npy_descr<T>() + "', 'fortran_order': False, 'shape': (";
  for (std::size_t k = 0; k < shape.size(); ++k) {
    if (k) dict += ", ";
    dict += std::to_string(shape[k]);
  }
  if (shape.size() == 1) dict += ',';  // a Python 1-tuple: (5,)
  dict += "), }";
  constexpr std::size_t kPrefix = 10;  // magic (6) + version (2) + header length (2)
  const std::size_t unpadded = kPrefix + dict.size() + 1;  // + the closing '\n'
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict += '\n';
  if (dict.size() > 0xffff) throw ConfigError("npy: shape too long for a version 1.0 header");
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(dict.size() & 0xff);
  out += static_cast<char>(dict.size() >> 8);
  return out + dict;
}

namespace detail {
/// npy_header() for `data`, after checking that it holds the shape's element count.
template <class T>
std::string checked_npy_header(std::span<const T> data, std::span<const std::size_t> shape) {
  std::size_t count = 1;
  for (const std::size_t n : shape) count *= n;
  miqd::detail::check_size("npy: data for the shape", data.size(), count);
  return npy_header<T>(shape);
}
}  // namespace detail

/**
 * @brief A whole `.npy` file in memory.
 * @tparam T float, double or std::int64_t.
 * @param data the elements in C order, as many as the product of `shape`.
 * @param shape the array's shape.
 * @return the file's bytes.
 * @throws miqd::DimensionError when data.size() is not the product of the shape.
 */
template <class T>
std::vector<std::uint8_t> encode_npy(std::span<const T> data, std::span<const std::size_t> shape) {
  const std::string header = detail::checked_npy_header(data, shape);
  std::vector<std::uint8_t> out(header.size() + data.size() * sizeof(T));
  std::memcpy(out.data(), header.data(), header.size());
  if (!data.empty()) std::memcpy(out.data() + header.size(), data.data(), data.size() * sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    // The format is little-endian everywhere: reverse each element's bytes.
    for (std::size_t i = header.size(); i < out.size(); i += sizeof(T))
      for (std::size_t a = 0, b = sizeof(T) - 1; a < b; ++a, --b) std::swap(out[i + a], out[i + b]);
  }
  return out;
}

/**
 * @brief Writes an array as a `.npy` file, atomically (see write_file_atomic()): a reader
 * sees the complete old file or the complete new one.
 * @tparam T float, double or std::int64_t.
 * @param path the file (conventionally ending in `.npy`); its folder must exist.
 * @param data the elements in C order.
 * @param shape the array's shape.
 * @throws miqd::DimensionError on a size mismatch; miqd::io::IoError when writing fails.
 */
template <class T>
void write_npy(const std::filesystem::path& path, std::span<const T> data, std::span<const std::size_t> shape) {
  if constexpr (std::endian::native == std::endian::little) {
    // The elements' bytes are the file's: written from `data`, not from a copy of it.
    const std::string header = detail::checked_npy_header(data, shape);
    const std::span<const std::uint8_t> pieces[2] = {
        {reinterpret_cast<const std::uint8_t*>(header.data()), header.size()},
        {reinterpret_cast<const std::uint8_t*>(data.data()), data.size_bytes()}};
    write_file_atomic(path, std::span<const std::span<const std::uint8_t>>(pieces));
  } else {
    write_file_atomic(path, encode_npy(data, shape));
  }
}

/// @brief write_npy() with a braced shape: `write_npy(p, data, {rows, cols})`.
/// @tparam T float, double or std::int64_t. @param path the file. @param data the
/// elements in C order. @param shape the array's shape.
template <class T>
void write_npy(const std::filesystem::path& path, std::span<const T> data, std::initializer_list<std::size_t> shape) {
  write_npy(path, data, std::span<const std::size_t>(shape.begin(), shape.size()));
}

}  // namespace miqd::io
