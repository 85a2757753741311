/**
 * @file
 * @brief CRC-32, the one checksum of miqd's records and checkpoints.
 *
 * The standard CRC-32 (ISO 3309 / ITU-T V.42, reflected polynomial 0xEDB88320, initial
 * value and final XOR 0xFFFFFFFF: the variant of zlib, gzip, PNG and Ethernet; see RFC 1952
 * section 8), so a record's checksum can be checked by any tool (Python's `zlib.crc32`).
 * It can be fed in pieces: pass the value returned for the first piece as the running value
 * for the next.
 */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace miqd::io {

namespace detail {

/// CRC-32 lookup tables for slicing-by-8 (Kounavis & Berry, 2005, "A systematic approach
/// to building high performance software-based CRC generators", ISCC): table 0 is the
/// classic byte table; table k advances a byte's contribution by k further bytes, so eight
/// bytes are folded per step with eight independent lookups. Built at compile time, so no
/// mutable global exists.
constexpr std::array<std::array<std::uint32_t, 256>, 8> make_crc32_tables() noexcept {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? (0xEDB88320U ^ (c >> 1)) : (c >> 1);
    t[0][n] = c;
  }
  for (std::size_t k = 1; k < 8; ++k)
    for (std::size_t n = 0; n < 256; ++n) t[k][n] = (t[k - 1][n] >> 8) ^ t[0][t[k - 1][n] & 0xFFU];
  return t;
}

/// Read-only CRC-32 lookup tables.
inline constexpr std::array<std::array<std::uint32_t, 256>, 8> crc32_tables = make_crc32_tables();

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
  const auto& t = detail::crc32_tables;
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  const std::uint8_t* p = data.data();
  std::size_t n = data.size();
  // Bytes are assembled explicitly (not loaded as words), so the result is the same on
  // any host byte order.
  for (; n >= 8; n -= 8, p += 8) {
    const std::uint32_t one = c ^ (std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) |
                                   (std::uint32_t{p[3]} << 24));
    c = t[7][one & 0xFFU] ^ t[6][(one >> 8) & 0xFFU] ^ t[5][(one >> 16) & 0xFFU] ^ t[4][one >> 24] ^
        t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
  }
  for (; n > 0; --n, ++p) c = t[0][(c ^ *p) & 0xFFU] ^ (c >> 8);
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

namespace detail {

/// The product a * b mod the CRC-32 polynomial, in the reflected bit order of the CRC's
/// register (bit 31 holds x^0).
constexpr std::uint32_t crc32_multiply(std::uint32_t a, std::uint32_t b) noexcept {
  std::uint32_t product = 0;
  for (std::uint32_t m = 1U << 31; m != 0; m >>= 1) {
    if ((a & m) != 0) product ^= b;
    b = (b & 1U) != 0 ? (b >> 1) ^ 0xEDB88320U : b >> 1;  // b * x
  }
  return product;
}

/// x^(2^k) mod the polynomial for k = 0..66 (x^(8 n) for any 64-bit n), built at compile
/// time by squaring.
constexpr std::array<std::uint32_t, 67> make_crc32_powers() noexcept {
  std::array<std::uint32_t, 67> t{};
  t[0] = 1U << 30;  // x^1
  for (std::size_t k = 1; k < t.size(); ++k) t[k] = crc32_multiply(t[k - 1], t[k - 1]);
  return t;
}

/// Read-only powers of x for crc32_combine().
inline constexpr std::array<std::uint32_t, 67> crc32_powers = make_crc32_powers();

}  // namespace detail

/**
 * @brief The CRC-32 of the concatenation of two byte ranges, from their CRC-32s and the
 * second one's length: two ranges checksummed apart (or one already checksummed for
 * another record) need no second pass over their bytes.
 *
 * @code{.cpp}
 * crc32_combine(crc32(a), crc32(b), b.size()) == crc32(b, crc32(a))  // for any a, b
 * @endcode
 *
 * The first CRC's register is advanced over the second range's length in zero bytes, a
 * multiplication by x^(8 n) modulo the polynomial, assembled from the powers x^(2^k): the
 * pre- and post-conditioning of the two values cancel.
 *
 * @param first   the CRC-32 of the first range.
 * @param second  the CRC-32 of the second range.
 * @param length  the second range's length in bytes.
 * @return the CRC-32 of the first range followed by the second.
 */
constexpr std::uint32_t crc32_combine(std::uint32_t first, std::uint32_t second, std::uint64_t length) noexcept {
  std::uint32_t shift = 1U << 31;  // x^0
  for (std::size_t k = 3; length != 0; length >>= 1, ++k) {  // 8 n = n << 3
    if ((length & 1U) != 0) shift = detail::crc32_multiply(detail::crc32_powers[k], shift);
  }
  return detail::crc32_multiply(shift, first) ^ second;
}

}  // namespace miqd::io
