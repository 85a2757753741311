// Checksummed little-endian binary reading and writing for archive files.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::archive::detail {

// FNV-1a over 64-bit words rather than bytes: archives hold megabytes of solutions and a
// byte-wise hash would cost more than the copy itself. The tail is folded byte by byte.
class Checksum {
 public:
  void update(const void* data, std::size_t n) noexcept {
    const auto* p = static_cast<const unsigned char*>(data);
    while (pending_ != 0 && n != 0) {
      push_byte(*p++);
      --n;
    }
    while (n >= 8) {
      std::uint64_t w;
      std::memcpy(&w, p, 8);
      mix(w);
      p += 8;
      n -= 8;
    }
    while (n != 0) {
      push_byte(*p++);
      --n;
    }
  }
  [[nodiscard]] std::uint64_t value() const noexcept {
    std::uint64_t h = h_;
    if (pending_ != 0) h = (h ^ (buf_ | (std::uint64_t{pending_} << 56))) * kPrime;
    return h ^ (count_ * kPrime);
  }

 private:
  static constexpr std::uint64_t kPrime = 0x100000001b3ULL;
  void mix(std::uint64_t w) noexcept {
    h_ = (h_ ^ w) * kPrime;
    h_ ^= h_ >> 29;
    ++count_;
  }
  void push_byte(unsigned char b) noexcept {
    buf_ |= std::uint64_t{b} << (8 * pending_);
    if (++pending_ == 8) {
      mix(buf_);
      buf_ = 0;
      pending_ = 0;
    }
  }
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
  std::uint64_t buf_ = 0;
  std::uint64_t count_ = 0;
  unsigned pending_ = 0;
};

// Writes raw bytes (the machine's own representation: x86-64 and AArch64 are both
// little-endian with IEEE floats) and hashes them as it goes.
class BinaryWriter {
 public:
  explicit BinaryWriter(std::ostream& os) : os_(os) {}
  void bytes(const void* data, std::size_t n) {
    sum_.update(data, n);
    os_.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    if (!os_) throw FormatError("archive: writing to the output stream failed");
  }
  template <class T>
    requires std::is_trivially_copyable_v<T>
  void value(const T& v) {
    bytes(&v, sizeof(T));
  }
  template <class T>
  void values(std::span<const T> v) {
    bytes(v.data(), v.size_bytes());
  }
  void u64(std::size_t v) { value(static_cast<std::uint64_t>(v)); }
  // Appends the checksum of everything written since the last checksum.
  void checksum() {
    const std::uint64_t c = sum_.value();
    os_.write(reinterpret_cast<const char*>(&c), sizeof c);
    if (!os_) throw FormatError("archive: writing to the output stream failed");
    sum_ = Checksum{};
  }

 private:
  std::ostream& os_;
  Checksum sum_;
};

class BinaryReader {
 public:
  explicit BinaryReader(std::istream& is) : is_(is) {}
  void bytes(void* data, std::size_t n, const char* what) {
    is_.read(static_cast<char*>(data), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(is_.gcount()) != n) {
      throw FormatError(std::string("archive file truncated while reading ") + what);
    }
    sum_.update(data, n);
  }
  template <class T>
    requires std::is_trivially_copyable_v<T>
  T value(const char* what) {
    T v;
    bytes(&v, sizeof(T), what);
    return v;
  }
  template <class T>
  void values(std::span<T> v, const char* what) {
    bytes(v.data(), v.size_bytes(), what);
  }
  // Reads `n` values into `out`, growing it as the data arrives: a count read before its
  // checksum is verified may be corrupt, and must fail at the end of a truncated stream
  // rather than allocate the whole claimed size first.
  template <class T>
  void values_growing(std::vector<T>& out, std::size_t n, const char* what) {
    constexpr std::size_t chunk = std::size_t{1} << 16;
    out.clear();
    while (out.size() < n) {
      const std::size_t at = out.size();
      const std::size_t k = std::min(chunk, n - at);
      out.resize(at + k);
      values(std::span<T>(out.data() + at, k), what);
    }
  }
  // Reads a size and rejects values above `limit`, so that a corrupted header cannot make
  // the reader allocate absurd amounts of memory before the checksum is verified.
  std::size_t u64(const char* what, std::uint64_t limit) {
    const auto v = value<std::uint64_t>(what);
    if (v > limit) {
      throw FormatError(std::string("archive file: ") + what + " = " + std::to_string(v) +
                        " exceeds the limit " + std::to_string(limit));
    }
    return static_cast<std::size_t>(v);
  }
  // Reads a stored checksum and compares it with the hash of what was read since the last.
  void checksum(const char* section) {
    const std::uint64_t expected = sum_.value();
    std::uint64_t stored;
    is_.read(reinterpret_cast<char*>(&stored), sizeof stored);
    if (is_.gcount() != sizeof stored) {
      throw FormatError(std::string("archive file truncated before the checksum of the ") +
                        section);
    }
    if (stored != expected) {
      throw FormatError(std::string("archive file: checksum mismatch in the ") + section +
                        " (corrupted data)");
    }
    sum_ = Checksum{};
  }

 private:
  std::istream& is_;
  Checksum sum_;
};

}  // namespace miqd::archive::detail
