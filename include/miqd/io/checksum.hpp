/**
 * @file
 * @brief CRC-32 and Adler-32 checksums, as used by PNG, zlib and miqd checkpoints.
 *
 * Both are defined by their standards and are reproduced bit-exactly here, so that files
 * written by miqd are read by any PNG viewer and the checkpoint checksum is well specified:
 * - CRC-32: ISO 3309 / ITU-T V.42, reflected polynomial 0xEDB88320, initial value and final
 *   XOR 0xFFFFFFFF (the variant in PNG, zlib, gzip and Ethernet; see RFC 1952 section 8 and
 *   the PNG specification, annex D).
 * - Adler-32: RFC 1950 section 9, modulus 65521.
 *
 * Both functions can be fed in pieces: pass the value returned for the first piece as the
 * running value for the next.
 */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace miqd::io {

namespace detail {

/// The 256-entry CRC-32 table, built at compile time so that no mutable global exists.
constexpr std::array<std::uint32_t, 256> make_crc32_table() noexcept {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? (0xEDB88320U ^ (c >> 1)) : (c >> 1);
    table[n] = c;
  }
  return table;
}

/// Read-only CRC-32 lookup table.
inline constexpr std::array<std::uint32_t, 256> crc32_table = make_crc32_table();

}  // namespace detail

/**
 * @brief CRC-32 (PNG / zlib variant) of a byte range, optionally continuing a running value.
 *
 * @code{.cpp}
 * std::uint32_t c = miqd::io::crc32(bytes);           // whole buffer
 * std::uint32_t d = miqd::io::crc32(tail, crc32(head)); // same as crc32(head + tail)
 * @endcode
 *
 * @param data  the bytes to checksum.
 * @param crc   the CRC of the bytes before `data` (0 for a fresh start).
 * @return the CRC-32 of the concatenation of the earlier bytes and `data`.
 */
inline std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept {
  // The register holds the complemented CRC; complementing on entry and exit lets the
  // caller chain calls with the plain, finished value.
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  for (const std::uint8_t b : data) c = detail::crc32_table[(c ^ b) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

/**
 * @brief CRC-32 of the bytes of a string (convenience overload).
 * @param text  the characters, taken as bytes.
 * @param crc   the CRC of the bytes before `text` (0 for a fresh start).
 * @return the CRC-32 of the concatenation.
 */
inline std::uint32_t crc32(std::string_view text, std::uint32_t crc = 0) noexcept {
  return crc32(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                              text.size()),
               crc);
}

/**
 * @brief Adler-32 (RFC 1950) of a byte range, optionally continuing a running value.
 *
 * @param data   the bytes to checksum.
 * @param adler  the Adler-32 of the bytes before `data` (1 for a fresh start, which is the
 *               default: the empty string has Adler-32 equal to 1).
 * @return the Adler-32 of the concatenation of the earlier bytes and `data`.
 */
inline std::uint32_t adler32(std::span<const std::uint8_t> data, std::uint32_t adler = 1) noexcept {
  constexpr std::uint32_t mod = 65521U;
  std::uint32_t a = adler & 0xFFFFU;
  std::uint32_t b = adler >> 16;
  // 5552 is the largest block for which the sums cannot overflow 32 bits before the
  // modulus is taken (RFC 1950 reference code, NMAX); it saves a division per byte.
  std::size_t i = 0;
  while (i < data.size()) {
    const std::size_t end = (data.size() - i > 5552) ? i + 5552 : data.size();
    for (; i < end; ++i) {
      a += data[i];
      b += a;
    }
    a %= mod;
    b %= mod;
  }
  return (b << 16) | a;
}

/**
 * @brief Adler-32 of the bytes of a string (convenience overload).
 * @param text   the characters, taken as bytes.
 * @param adler  the running value (1 for a fresh start).
 * @return the Adler-32 of the concatenation.
 */
inline std::uint32_t adler32(std::string_view text, std::uint32_t adler = 1) noexcept {
  return adler32(std::span<const std::uint8_t>(
                     reinterpret_cast<const std::uint8_t*>(text.data()), text.size()),
                 adler);
}

}  // namespace miqd::io
