/**
 * @file
 * @brief Little-endian byte writer and reader with a running FNV-1a 64 checksum, for the
 * miqd::nn binary formats.
 */
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>

#include <miqd/core/error.hpp>

namespace miqd::nn::detail {

// FNV-1a 64 (Fowler, Noll, Vo): not cryptographic, but every single-byte change alters
// it, and it needs no table, which is all a guard against truncated or damaged files needs.
inline constexpr std::uint64_t fnv1a_offset = 0xcbf29ce484222325ULL;
inline constexpr std::uint64_t fnv1a_prime = 0x100000001b3ULL;

inline std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h = fnv1a_offset) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= fnv1a_prime;
  }
  return h;
}

// Integers are written byte by byte, least significant first, so files are identical on
// every host whatever its endianness; floating point goes through its bit pattern.
class ByteWriter {
 public:
  void u8(std::uint8_t v) { buf_.push_back(static_cast<char>(v)); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) buf_.push_back(static_cast<char>((v >> (8 * i)) & 0xffU));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) buf_.push_back(static_cast<char>((v >> (8 * i)) & 0xffU));
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  template <class T>
  void scalar(T v) {
    static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>);
    if constexpr (std::is_same_v<T, float>) {
      u32(std::bit_cast<std::uint32_t>(v));
    } else {
      u64(std::bit_cast<std::uint64_t>(v));
    }
  }
  void raw(const char* data, std::size_t n) { buf_.append(data, n); }

  // Appends the checksum of everything so far and writes the record in one go.
  void finish(std::ostream& os, const char* what) {
    u64(fnv1a(buf_.data(), buf_.size()));
    os.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    if (!os) throw FormatError(std::string(what) + ": writing to the stream failed");
  }

 private:
  std::string buf_;
};

class ByteReader {
 public:
  ByteReader(std::istream& is, std::string what) : is_(is), what_(std::move(what)) {}

  void raw(char* out, std::size_t n, const char* field) {
    is_.read(out, static_cast<std::streamsize>(n));
    const auto got = static_cast<std::size_t>(is_.gcount());
    if (got != n) {
      throw FormatError(what_ + ": truncated stream: " + field + " needs " + std::to_string(n) +
                        " bytes, only " + std::to_string(got) + " left (after " +
                        std::to_string(consumed_) + " bytes)");
    }
    hash_ = fnv1a(out, n, hash_);
    consumed_ += n;
  }
  std::uint8_t u8(const char* field) {
    char c = 0;
    raw(&c, 1, field);
    return static_cast<std::uint8_t>(c);
  }
  std::uint32_t u32(const char* field) {
    char b[4];
    raw(b, 4, field);
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[i]);
    return v;
  }
  std::uint64_t u64(const char* field) {
    char b[8];
    raw(b, 8, field);
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[i]);
    return v;
  }
  double f64(const char* field) { return std::bit_cast<double>(u64(field)); }
  template <class T>
  T scalar(const char* field) {
    if constexpr (std::is_same_v<T, float>) {
      return std::bit_cast<float>(u32(field));
    } else {
      return std::bit_cast<double>(u64(field));
    }
  }

  // Reads the stored checksum (not itself hashed) and compares it with the running one.
  void verify_checksum() {
    const std::uint64_t expected = hash_;
    const std::uint64_t stored = u64("checksum");
    if (stored != expected) {
      throw FormatError(what_ + ": checksum mismatch (the data is corrupted): stored " +
                        hex(stored) + ", computed " + hex(expected));
    }
  }

  [[nodiscard]] const std::string& what() const noexcept { return what_; }

 private:
  static std::string hex(std::uint64_t v) {
    static const char* digits = "0123456789abcdef";
    std::string s = "0x";
    for (int i = 15; i >= 0; --i) s.push_back(digits[(v >> (4 * i)) & 0xfU]);
    return s;
  }

  std::istream& is_;
  std::string what_;
  std::uint64_t hash_ = fnv1a_offset;
  std::size_t consumed_ = 0;
};

}  // namespace miqd::nn::detail
