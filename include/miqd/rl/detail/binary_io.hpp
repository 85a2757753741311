// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief Little helpers for the checksummed binary formats of the rl family.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <ostream>
#include <string>

#include <miqd/core/error.hpp>

namespace miqd::rl::detail {

// FNV-1a over the bytes written or read so far. Cheap, order-sensitive and good enough to
// catch truncated or bit-rotted checkpoints; it is not meant to resist tampering.
class Fnv1a {
 public:
  void update(const void* data, std::size_t n) noexcept {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      hash_ ^= p[i];
      hash_ *= 0x100000001b3ULL;
    }
  }
  [[nodiscard]] std::uint64_t value() const noexcept { return hash_; }

 private:
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};

// Writes raw bytes and feeds them to the running checksum.
class Writer {
 public:
  explicit Writer(std::ostream& os) : os_(os) {}
  void bytes(const void* data, std::size_t n) {
    sum_.update(data, n);
    os_.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
  }
  void u64(std::uint64_t v) { bytes(&v, sizeof v); }
  // The checksum itself is written last and is not part of what it covers.
  void finish(const char* what) {
    const std::uint64_t s = sum_.value();
    os_.write(reinterpret_cast<const char*>(&s), sizeof s);
    if (!os_) throw FormatError(std::string(what) + ": write failed");
  }

 private:
  std::ostream& os_;
  Fnv1a sum_;
};

// Reads raw bytes, throwing FormatError naming `what` on a short read.
class Reader {
 public:
  Reader(std::istream& is, const char* what) : is_(is), what_(what) {}
  void bytes(void* data, std::size_t n) {
    is_.read(static_cast<char*>(data), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(is_.gcount()) != n) {
      throw FormatError(std::string(what_) + ": truncated data (wanted " + std::to_string(n) +
                        " more bytes, got " + std::to_string(is_.gcount()) + ")");
    }
    sum_.update(data, n);
  }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    bytes(&v, sizeof v);
    return v;
  }
  void finish() {
    const std::uint64_t expected = sum_.value();
    std::uint64_t stored = 0;
    is_.read(reinterpret_cast<char*>(&stored), sizeof stored);
    if (static_cast<std::size_t>(is_.gcount()) != sizeof stored) {
      throw FormatError(std::string(what_) + ": truncated data (checksum missing)");
    }
    if (stored != expected) throw FormatError(std::string(what_) + ": checksum mismatch");
  }

 private:
  std::istream& is_;
  const char* what_;
  Fnv1a sum_;
};

}  // namespace miqd::rl::detail
