// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief Shared internals of miqd::intrinsic: argument checks and the checksummed record
 * that stateful components save.
 */
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/io/checksum.hpp>

namespace miqd::intrinsic::detail {

// Throws DimensionError unless the output is 1 x n.
inline void check_out(const char* who, std::size_t rows, std::size_t cols, std::size_t n) {
  if (rows != 1 || cols != n) {
    throw DimensionError(std::string(who) + ": output must be 1 x " + std::to_string(n) +
                         " (one reward per transition), got " + std::to_string(rows) + " x " +
                         std::to_string(cols));
  }
}

// Targets are either one column per transition or a single column for all of them.
inline void check_targets(const char* who, std::size_t rows, std::size_t cols, std::size_t dim,
                          std::size_t n) {
  if (rows != dim) {
    throw DimensionError(std::string(who) + ": target descriptors must have " +
                         std::to_string(dim) + " rows, got " + std::to_string(rows));
  }
  if (cols != n && cols != 1) {
    throw DimensionError(std::string(who) + ": target descriptors must have 1 or " +
                         std::to_string(n) + " columns, got " + std::to_string(cols));
  }
}

// Record layout, little-endian:
//   8 magic "MIQDIR\r\n" (the CR LF catches text-mode streams), u32 version (1),
//   u32 kind, u64 payload length, payload, u32 CRC-32 of every byte before it.
inline constexpr char record_magic[8] = {'M', 'I', 'Q', 'D', 'I', 'R', '\r', '\n'};
inline constexpr std::uint32_t record_version = 1;
inline constexpr std::uint32_t kind_novelty = 1;
inline constexpr std::uint32_t kind_mine = 2;
// A damaged length must not request an absurd allocation; the payload is also read in
// chunks, so a truncated stream fails at its real end.
inline constexpr std::uint64_t max_payload = std::uint64_t{1} << 36;

inline void put_u32(std::vector<std::uint8_t>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xffU));
}
inline void put_u64(std::vector<std::uint8_t>& b, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xffU));
}
inline void put_f64(std::vector<std::uint8_t>& b, double v) { put_u64(b, std::bit_cast<std::uint64_t>(v)); }
template <class T>
void put_scalar(std::vector<std::uint8_t>& b, T v) {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>);
  if constexpr (std::is_same_v<T, float>) {
    put_u32(b, std::bit_cast<std::uint32_t>(v));
  } else {
    put_u64(b, std::bit_cast<std::uint64_t>(v));
  }
}
inline std::uint64_t get_le(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

inline void write_record(std::ostream& os, std::uint32_t kind, std::span<const std::uint8_t> payload,
                         const std::string& who) {
  std::vector<std::uint8_t> head;
  head.insert(head.end(), record_magic, record_magic + sizeof record_magic);
  put_u32(head, record_version);
  put_u32(head, kind);
  put_u64(head, payload.size());
  std::uint32_t crc = io::crc32(std::span<const std::uint8_t>(head));
  crc = io::crc32(payload, crc);
  std::vector<std::uint8_t> tail;
  put_u32(tail, crc);
  os.write(reinterpret_cast<const char*>(head.data()), static_cast<std::streamsize>(head.size()));
  os.write(reinterpret_cast<const char*>(payload.data()),
           static_cast<std::streamsize>(payload.size()));
  os.write(reinterpret_cast<const char*>(tail.data()), static_cast<std::streamsize>(tail.size()));
  if (!os) throw FormatError(who + ": writing to the stream failed");
}

inline void read_exact(std::istream& is, std::uint8_t* out, std::size_t n, const std::string& who,
                       const char* field) {
  is.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
  const auto got = static_cast<std::size_t>(is.gcount());
  if (got != n) {
    throw FormatError(who + ": truncated stream: " + field + " needs " + std::to_string(n) +
                      " bytes, only " + std::to_string(got) + " left");
  }
}

// Reads and verifies a whole record of the given kind; returns its payload.
inline std::vector<std::uint8_t> read_record(std::istream& is, std::uint32_t kind,
                                             const std::string& who) {
  std::uint8_t head[24];
  read_exact(is, head, sizeof head, who, "record header");
  if (!std::equal(record_magic, record_magic + 8, reinterpret_cast<const char*>(head))) {
    throw FormatError(who + ": bad magic: not a miqd::intrinsic record (or opened in text mode)");
  }
  const auto version = static_cast<std::uint32_t>(get_le(head + 8, 4));
  if (version != record_version) {
    throw FormatError(who + ": unsupported record version " + std::to_string(version) +
                      " (this build reads version " + std::to_string(record_version) + ")");
  }
  const auto got_kind = static_cast<std::uint32_t>(get_le(head + 12, 4));
  if (got_kind != kind) {
    throw FormatError(who + ": expected record kind " + std::to_string(kind) + ", found " +
                      std::to_string(got_kind));
  }
  const std::uint64_t length = get_le(head + 16, 8);
  if (length > max_payload) {
    throw FormatError(who + ": implausible payload length " + std::to_string(length));
  }
  std::vector<std::uint8_t> payload;
  constexpr std::size_t chunk = std::size_t{1} << 16;
  while (payload.size() < length) {
    const std::size_t at = payload.size();
    const std::size_t k = std::min<std::size_t>(chunk, static_cast<std::size_t>(length) - at);
    payload.resize(at + k);
    read_exact(is, payload.data() + at, k, who, "payload");
  }
  std::uint8_t tail[4];
  read_exact(is, tail, sizeof tail, who, "checksum");
  std::uint32_t crc = io::crc32(std::span<const std::uint8_t>(head, sizeof head));
  crc = io::crc32(std::span<const std::uint8_t>(payload), crc);
  if (crc != static_cast<std::uint32_t>(get_le(tail, 4))) {
    throw FormatError(who + ": checksum mismatch (the data is corrupted)");
  }
  return payload;
}

}  // namespace miqd::intrinsic::detail
