/**
 * @file
 * @brief A small zlib (RFC 1950) / DEFLATE (RFC 1951) compressor and decompressor.
 *
 * Written for the PNG files miqd produces, with the standard library only:
 * - zlib_compress() emits either stored (uncompressed) blocks, or one block coded with the
 *   fixed Huffman code of RFC 1951 section 3.2.6 after greedy LZ77 matching with hash
 *   chains. Archive heatmaps and curve plots are mostly flat colour, which LZ77 shrinks by
 *   one to two orders of magnitude, so the dynamic-Huffman refinement is not worth its code.
 * - zlib_decompress() reads all three block types (stored, fixed and dynamic Huffman), so
 *   it also decodes streams written by zlib itself; its Huffman decoder is the canonical
 *   code-length-count scheme described in RFC 1951 section 3.2.2.
 *
 * Corrupt input never reads out of bounds: every defect raises miqd::FormatError naming it
 * (truncated stream, bad header, bad block type, invalid code, distance too far back,
 * Adler-32 mismatch, output larger than allowed).
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/checksum.hpp>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace miqd::io {

/// @brief How zlib_compress() codes its output.
enum class Deflate {
  stored,  ///< uncompressed blocks only (fastest; output slightly larger than the input)
  fixed,   ///< LZ77 + fixed Huffman code (small output for flat images; the default)
};

namespace detail {

/// Base match lengths of length symbols 257..285 (RFC 1951, 3.2.5).
inline constexpr std::array<std::uint16_t, 29> deflate_len_base = {
    3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
    31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
/// Extra bits of length symbols 257..285.
inline constexpr std::array<std::uint8_t, 29> deflate_len_extra = {
    0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
/// Base distances of distance symbols 0..29.
inline constexpr std::array<std::uint16_t, 30> deflate_dist_base = {
    1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
    193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
/// Extra bits of distance symbols 0..29.
inline constexpr std::array<std::uint8_t, 30> deflate_dist_extra = {
    0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

/// LSB-first bit packer (DEFLATE packs data elements starting at the least significant bit).
class BitWriter {
 public:
  explicit BitWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  void bits(std::uint32_t value, int n) {
    acc_ |= static_cast<std::uint64_t>(value) << fill_;
    fill_ += n;
    while (fill_ >= 8) {
      out_.push_back(static_cast<std::uint8_t>(acc_ & 0xFFU));
      acc_ >>= 8;
      fill_ -= 8;
    }
  }
  /// Huffman codes are defined most-significant-bit first, hence the reversal.
  void code(std::uint32_t code, int len) {
    std::uint32_t r = 0;
    for (int i = 0; i < len; ++i) r |= ((code >> i) & 1U) << (len - 1 - i);
    bits(r, len);
  }
  void flush() {
    if (fill_ > 0) bits(0, 8 - fill_);
  }

 private:
  std::vector<std::uint8_t>& out_;
  std::uint64_t acc_ = 0;
  int fill_ = 0;
};

/// Writes literal/length symbol `s` with the fixed code of RFC 1951, 3.2.6.
inline void fixed_litlen(BitWriter& w, unsigned s) {
  if (s < 144) w.code(0x30U + s, 8);
  else if (s < 256) w.code(0x190U + (s - 144U), 9);
  else if (s < 280) w.code(s - 256U, 7);
  else w.code(0xC0U + (s - 280U), 8);
}

/// Emits a match of `len` (3..258) bytes at distance `dist` (1..32768) with the fixed code.
inline void fixed_match(BitWriter& w, unsigned len, unsigned dist) {
  unsigned li = 28;
  while (deflate_len_base[li] > len) --li;
  fixed_litlen(w, 257U + li);
  w.bits(len - deflate_len_base[li], deflate_len_extra[li]);
  unsigned di = 29;
  while (deflate_dist_base[di] > dist) --di;
  w.code(di, 5);
  w.bits(dist - deflate_dist_base[di], deflate_dist_extra[di]);
}

/// DEFLATE stream of fixed-Huffman blocks after greedy LZ77 with bounded hash chains.
inline void deflate_fixed(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
  constexpr std::size_t window = 32768, hash_size = 1U << 15, max_chain = 48;
  constexpr std::size_t min_match = 3, max_match = 258;
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> head(hash_size, none);
  std::vector<std::uint32_t> prev(window, none);
  auto hash = [&](std::size_t i) {
    const std::uint32_t v = (std::uint32_t{in[i]} << 16) | (std::uint32_t{in[i + 1]} << 8) | in[i + 2];
    return (v * 2654435761U) >> 17;  // Knuth's multiplicative hash, top 15 bits
  };
  auto insert = [&](std::size_t i) {
    if (i + min_match > in.size()) return;
    const std::uint32_t h = hash(i);
    prev[i % window] = head[h];
    head[h] = static_cast<std::uint32_t>(i);
  };

  BitWriter w(out);
  w.bits(1, 1);  // BFINAL: one block holds everything (fixed blocks have no size limit)
  w.bits(1, 2);  // BTYPE = 01, fixed Huffman
  std::size_t i = 0;
  while (i < in.size()) {
    std::size_t best_len = 0, best_dist = 0;
    if (i + min_match <= in.size()) {
      const std::size_t limit = std::min(max_match, in.size() - i);
      std::uint32_t cand = head[hash(i)];
      for (std::size_t chain = 0; cand != none && chain < max_chain; ++chain) {
        const std::size_t dist = i - cand;
        if (dist == 0 || dist > window) break;
        std::size_t len = 0;
        while (len < limit && in[cand + len] == in[i + len]) ++len;
        if (len > best_len) {
          best_len = len;
          best_dist = dist;
          if (len == limit) break;
        }
        const std::uint32_t next = prev[cand % window];
        // A chain entry older than the window, or not older than its successor, was
        // overwritten by the ring buffer: stop rather than follow a stale link.
        if (next == none || next >= cand) break;
        cand = next;
      }
    }
    if (best_len >= min_match) {
      fixed_match(w, static_cast<unsigned>(best_len), static_cast<unsigned>(best_dist));
      for (std::size_t k = 0; k < best_len; ++k) insert(i + k);
      i += best_len;
    } else {
      fixed_litlen(w, in[i]);
      insert(i);
      ++i;
    }
  }
  fixed_litlen(w, 256);  // end of block
  w.flush();
}

/// DEFLATE stream of stored blocks (each at most 65535 bytes, RFC 1951, 3.2.4).
inline void deflate_stored(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
  std::size_t pos = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, in.size() - pos);
    const bool last = pos + n == in.size();
    out.push_back(last ? 1 : 0);  // BFINAL, BTYPE = 00, then padding to the byte boundary
    out.push_back(static_cast<std::uint8_t>(n & 0xFFU));
    out.push_back(static_cast<std::uint8_t>(n >> 8));
    out.push_back(static_cast<std::uint8_t>(~n & 0xFFU));
    out.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xFFU));
    out.insert(out.end(), in.begin() + static_cast<std::ptrdiff_t>(pos),
               in.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
  } while (pos < in.size());
}

/// LSB-first bit reader that raises FormatError instead of reading past the end.
class BitReader {
 public:
  explicit BitReader(std::span<const std::uint8_t> in) : in_(in) {}
  std::uint32_t bits(int n) {
    std::uint32_t v = 0;
    for (int k = 0; k < n; ++k) {
      if (byte_ >= in_.size()) throw FormatError("zlib: truncated stream (ran out of input)");
      v |= static_cast<std::uint32_t>((in_[byte_] >> bit_) & 1U) << k;
      if (++bit_ == 8) {
        bit_ = 0;
        ++byte_;
      }
    }
    return v;
  }
  void align() {
    if (bit_ != 0) {
      bit_ = 0;
      ++byte_;
    }
  }
  std::uint8_t byte() {
    if (byte_ >= in_.size()) throw FormatError("zlib: truncated stream (ran out of input)");
    return in_[byte_++];
  }
  std::size_t position() const noexcept { return byte_; }

 private:
  std::span<const std::uint8_t> in_;
  std::size_t byte_ = 0;
  int bit_ = 0;
};

/// Canonical Huffman decoding table: number of codes per length and symbols in code order.
struct Huffman {
  std::array<std::uint16_t, 16> count{};
  std::vector<std::uint16_t> symbol;

  /// Builds the table from code lengths; rejects over-subscribed sets of lengths.
  explicit Huffman(std::span<const std::uint8_t> lengths) : symbol(lengths.size()) {
    for (const std::uint8_t l : lengths) ++count[l];
    count[0] = 0;
    int left = 1;
    for (int len = 1; len < 16; ++len) {
      left = 2 * left - count[static_cast<std::size_t>(len)];
      if (left < 0) throw FormatError("zlib: over-subscribed Huffman code lengths");
    }
    std::array<std::uint16_t, 16> offs{};
    for (std::size_t len = 1; len < 15; ++len) offs[len + 1] = static_cast<std::uint16_t>(offs[len] + count[len]);
    for (std::size_t s = 0; s < lengths.size(); ++s)
      if (lengths[s] != 0) symbol[offs[lengths[s]]++] = static_cast<std::uint16_t>(s);
  }

  /// Decodes one symbol, reading the code one bit at a time (codes are MSB-first).
  int decode(BitReader& r) const {
    int code = 0, first = 0, index = 0;
    for (std::size_t len = 1; len < 16; ++len) {
      code |= static_cast<int>(r.bits(1));
      const int c = count[len];
      if (code - first < c) return symbol[static_cast<std::size_t>(index + code - first)];
      index += c;
      first = (first + c) << 1;
      code <<= 1;
    }
    throw FormatError("zlib: invalid Huffman code in compressed data");
  }
};

/// Decodes the symbols of one Huffman block into `out`.
inline void inflate_codes(BitReader& r, std::vector<std::uint8_t>& out, const Huffman& lit,
                          const Huffman& dist, std::size_t max_out) {
  for (;;) {
    const int sym = lit.decode(r);
    if (sym < 256) {
      if (out.size() >= max_out) throw FormatError("zlib: output larger than the allowed size");
      out.push_back(static_cast<std::uint8_t>(sym));
    } else if (sym == 256) {
      return;
    } else {
      const std::size_t li = static_cast<std::size_t>(sym - 257);
      if (li >= 29) throw FormatError("zlib: invalid length symbol " + std::to_string(sym));
      const std::size_t len = deflate_len_base[li] + r.bits(deflate_len_extra[li]);
      const std::size_t di = static_cast<std::size_t>(dist.decode(r));
      if (di >= 30) throw FormatError("zlib: invalid distance symbol " + std::to_string(di));
      const std::size_t d = deflate_dist_base[di] + r.bits(deflate_dist_extra[di]);
      if (d > out.size()) throw FormatError("zlib: distance too far back (" + std::to_string(d) +
                                            " > " + std::to_string(out.size()) + " bytes)");
      if (out.size() + len > max_out) throw FormatError("zlib: output larger than the allowed size");
      const std::size_t from = out.size() - d;
      // Byte by byte on purpose: a match may overlap the bytes it is producing.
      for (std::size_t k = 0; k < len; ++k) out.push_back(out[from + k]);
    }
  }
}

}  // namespace detail

/**
 * @brief Compresses bytes into a zlib stream (2-byte header, DEFLATE data, Adler-32).
 *
 * @code{.cpp}
 * std::vector<std::uint8_t> z = miqd::io::zlib_compress(raw);          // LZ77 + fixed Huffman
 * std::vector<std::uint8_t> s = miqd::io::zlib_compress(raw, miqd::io::Deflate::stored);
 * assert(miqd::io::zlib_decompress(z) == raw);
 * @endcode
 *
 * @param data  the bytes to compress (may be empty).
 * @param mode  block coding, see miqd::io::Deflate.
 * @return the complete zlib stream.
 */
inline std::vector<std::uint8_t> zlib_compress(std::span<const std::uint8_t> data,
                                               Deflate mode = Deflate::fixed) {
  std::vector<std::uint8_t> out;
  out.reserve(mode == Deflate::stored ? data.size() + data.size() / 65535 * 5 + 16 : data.size() / 4 + 64);
  // CMF 0x78: method 8 (deflate), 32 KiB window. FLG chosen so that CMF*256+FLG is a
  // multiple of 31 (RFC 1950 FCHECK); its level bits are informational only.
  out.push_back(0x78);
  out.push_back(mode == Deflate::stored ? 0x01 : 0x5E);
  if (mode == Deflate::stored) detail::deflate_stored(data, out);
  else detail::deflate_fixed(data, out);
  const std::uint32_t a = adler32(data);
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>((a >> shift) & 0xFFU));
  return out;
}

/**
 * @brief Decompresses a zlib stream (stored, fixed- and dynamic-Huffman blocks).
 *
 * @param stream   the complete zlib stream.
 * @param max_out  the largest output accepted; a stream that would decode to more raises
 *                 FormatError (protects against corrupt sizes and decompression bombs).
 * @return the decompressed bytes.
 * @throws miqd::FormatError naming the defect when the stream is malformed, truncated or its
 *         Adler-32 does not match.
 */
inline std::vector<std::uint8_t> zlib_decompress(std::span<const std::uint8_t> stream,
                                                 std::size_t max_out = std::size_t{1} << 32) {
  using detail::BitReader;
  using detail::Huffman;
  if (stream.size() < 6) throw FormatError("zlib: truncated stream (" + std::to_string(stream.size()) + " bytes)");
  const unsigned cmf = stream[0], flg = stream[1];
  if ((cmf & 0x0FU) != 8 || (cmf >> 4) > 7)
    throw FormatError("zlib: bad header (compression method is not deflate)");
  if ((cmf * 256U + flg) % 31U != 0) throw FormatError("zlib: bad header check bits");
  if (flg & 0x20U) throw FormatError("zlib: preset dictionaries are not supported");

  BitReader r(stream.subspan(2));
  std::vector<std::uint8_t> out;
  bool last = false;
  while (!last) {
    last = r.bits(1) != 0;
    const std::uint32_t type = r.bits(2);
    if (type == 0) {
      r.align();
      const unsigned len = r.byte() | (unsigned{r.byte()} << 8);
      const unsigned nlen = r.byte() | (unsigned{r.byte()} << 8);
      if ((len ^ 0xFFFFU) != nlen) throw FormatError("zlib: stored block length check failed");
      if (out.size() + len > max_out) throw FormatError("zlib: output larger than the allowed size");
      for (unsigned k = 0; k < len; ++k) out.push_back(r.byte());
    } else if (type == 1) {
      std::array<std::uint8_t, 288> ll{};
      for (std::size_t s = 0; s < 288; ++s) ll[s] = s < 144 ? 8 : s < 256 ? 9 : s < 280 ? 7 : 8;
      std::array<std::uint8_t, 30> dl{};
      dl.fill(5);
      detail::inflate_codes(r, out, Huffman(ll), Huffman(dl), max_out);
    } else if (type == 2) {
      const std::size_t nlen = r.bits(5) + 257, ndist = r.bits(5) + 1, ncode = r.bits(4) + 4;
      if (nlen > 286 || ndist > 30) throw FormatError("zlib: bad dynamic block code counts");
      static constexpr std::array<std::uint8_t, 19> order = {16, 17, 18, 0, 8,  7, 9,  6, 10, 5,
                                                             11, 4,  12, 3, 13, 2, 14, 1, 15};
      std::array<std::uint8_t, 19> cl{};
      for (std::size_t k = 0; k < ncode; ++k) cl[order[k]] = static_cast<std::uint8_t>(r.bits(3));
      const Huffman lencode(cl);
      std::vector<std::uint8_t> lengths(nlen + ndist, 0);
      for (std::size_t k = 0; k < nlen + ndist;) {
        const int sym = lencode.decode(r);
        if (sym < 16) {
          lengths[k++] = static_cast<std::uint8_t>(sym);
          continue;
        }
        std::uint8_t value = 0;
        std::size_t rep = 0;
        if (sym == 16) {
          if (k == 0) throw FormatError("zlib: repeat of a code length with no previous length");
          value = lengths[k - 1];
          rep = 3 + r.bits(2);
        } else if (sym == 17) {
          rep = 3 + r.bits(3);
        } else {
          rep = 11 + r.bits(7);
        }
        if (k + rep > nlen + ndist) throw FormatError("zlib: too many code lengths in dynamic block");
        while (rep-- > 0) lengths[k++] = value;
      }
      if (lengths[256] == 0) throw FormatError("zlib: dynamic block has no end-of-block code");
      const Huffman lit(std::span<const std::uint8_t>(lengths).first(nlen));
      const Huffman dist(std::span<const std::uint8_t>(lengths).subspan(nlen));
      detail::inflate_codes(r, out, lit, dist, max_out);
    } else {
      throw FormatError("zlib: invalid block type 3");
    }
  }
  r.align();
  std::uint32_t stored = 0;
  for (int k = 0; k < 4; ++k) stored = (stored << 8) | r.byte();
  const std::uint32_t actual = adler32(out);
  if (stored != actual) throw FormatError("zlib: Adler-32 mismatch (corrupt data)");
  return out;
}

}  // namespace miqd::io
