/**
 * @file
 * @brief BinaryWriter and BinaryReader: portable little-endian serialisation of numbers,
 * vectors and strings into byte payloads (checkpoint sections, saved networks, buffers).
 *
 * Every value is written in little-endian byte order whatever the host, so a payload saved
 * on one machine loads on another. Only arithmetic types and enums are accepted: their
 * layout is fixed by their size and the IEEE 754 format (checked at compile time), whereas
 * structs carry padding and host-specific layout, so they are written field by field.
 *
 * The reader checks every read against the bytes left and raises miqd::FormatError naming
 * the payload, the offset, the type wanted and the bytes missing, so a truncated or corrupt
 * payload fails loudly instead of yielding garbage. Lengths read from the payload are
 * checked against the bytes left *before* anything is allocated, so a corrupt length cannot
 * trigger a huge allocation.
 */
#pragma once

#include <miqd/core/error.hpp>

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace miqd::io {

/**
 * @brief A type BinaryWriter/BinaryReader store directly: an arithmetic type other than
 * `long double` (whose size differs between platforms), or an enum.
 * @tparam T the type to check.
 */
template <class T>
concept BinaryScalar = (std::is_arithmetic_v<T> && !std::is_same_v<std::remove_cv_t<T>, long double>) ||
                       std::is_enum_v<T>;

static_assert(std::numeric_limits<double>::is_iec559 && std::numeric_limits<float>::is_iec559,
              "miqd::io binary payloads assume IEEE 754 floating point");

namespace detail {

/// Copies the bytes of `v` in little-endian order to `out`.
template <class T>
void store_le(T v, std::uint8_t* out) noexcept {
  std::memcpy(out, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(out[i], out[sizeof(T) - 1 - i]);
  }
}

/// Reads a little-endian `T` from `in`.
template <class T>
T load_le(const std::uint8_t* in) noexcept {
  std::uint8_t tmp[sizeof(T)];
  std::memcpy(tmp, in, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(tmp[i], tmp[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, tmp, sizeof(T));
  return v;
}

/// Types whose in-memory bytes are their stored bytes on this host, so arrays of them are
/// copied whole: little-endian arithmetic types other than bool (whose stored byte is
/// checked on reading).
template <class T>
inline constexpr bool stored_as_is =
    std::endian::native == std::endian::little && std::is_arithmetic_v<T> && !std::is_same_v<T, bool>;

}  // namespace detail

/**
 * @brief Appends numbers, arrays and strings to a growing byte payload.
 *
 * @code{.cpp}
 * miqd::io::BinaryWriter w;
 * w.put<std::uint32_t>(7);
 * w.put(3.5);
 * w.put_vector(std::vector<float>{1, 2, 3});    // count (u64) then elements
 * w.put_string("halfcheetah");                  // length (u64) then characters
 * std::vector<std::uint8_t> payload = w.take();
 * @endcode
 *
 * Booleans take one byte (0 or 1); sizes are written as 64-bit counts.
 */
class BinaryWriter {
 public:
  /**
   * @brief Appends one value.
   * @tparam T a miqd::io::BinaryScalar.
   * @param value the value.
   */
  template <BinaryScalar T>
  void put(T value) {
    if constexpr (std::is_same_v<T, bool>) {
      bytes_.push_back(value ? 1 : 0);
    } else if constexpr (std::is_enum_v<T>) {
      put(static_cast<std::underlying_type_t<T>>(value));
    } else {
      const std::size_t at = bytes_.size();
      bytes_.resize(at + sizeof(T));
      detail::store_le(value, bytes_.data() + at);
    }
  }

  /**
   * @brief Appends the elements of a range, without their count (the reader must know it).
   * @tparam T a miqd::io::BinaryScalar.
   * @param values the elements.
   */
  template <BinaryScalar T>
  void put_array(std::span<const T> values) {
    if constexpr (detail::stored_as_is<T>) {
      // The host's bytes are the stored ones: one copy (networks and buffers are large).
      const std::size_t at = bytes_.size();
      bytes_.resize(at + values.size_bytes());
      if (!values.empty()) std::memcpy(bytes_.data() + at, values.data(), values.size_bytes());
    } else {
      bytes_.reserve(bytes_.size() + values.size() * sizeof(T));
      for (const T& v : values) put(v);
    }
  }

  /**
   * @brief Appends a 64-bit element count followed by the elements.
   * @tparam T a miqd::io::BinaryScalar.
   * @param values the elements.
   */
  template <BinaryScalar T>
  void put_vector(std::span<const T> values) {
    put<std::uint64_t>(values.size());
    put_array(values);
  }

  /**
   * @brief Appends a 64-bit element count followed by the elements (vector overload).
   * @tparam T a miqd::io::BinaryScalar.
   * @param values the elements.
   */
  template <BinaryScalar T>
  void put_vector(const std::vector<T>& values) {
    put_vector(std::span<const T>(values));
  }

  /**
   * @brief Appends a 64-bit length followed by the characters.
   * @param text the string.
   */
  void put_string(std::string_view text) {
    put<std::uint64_t>(text.size());
    bytes_.insert(bytes_.end(), text.begin(), text.end());
  }

  /**
   * @brief Appends raw bytes, without a length.
   * @param raw the bytes.
   */
  void put_bytes(std::span<const std::uint8_t> raw) { bytes_.insert(bytes_.end(), raw.begin(), raw.end()); }

  /// @brief Bytes written so far.
  std::size_t size() const noexcept { return bytes_.size(); }
  /// @brief The payload written so far.
  const std::vector<std::uint8_t>& bytes() const noexcept { return bytes_; }
  /// @brief Moves the payload out, leaving the writer empty.
  std::vector<std::uint8_t> take() noexcept { return std::exchange(bytes_, {}); }

 private:
  std::vector<std::uint8_t> bytes_;
};

/**
 * @brief Reads back what a BinaryWriter wrote, with a bounds check on every read.
 *
 * @code{.cpp}
 * miqd::io::BinaryReader r(payload, "section 'rng'");
 * auto n = r.get<std::uint32_t>();
 * double x = r.get<double>();
 * std::vector<float> v = r.get_vector<float>();
 * std::string s = r.get_string();
 * r.expect_end();                               // no trailing bytes
 * @endcode
 *
 * The reader views the bytes; they must outlive it.
 */
class BinaryReader {
 public:
  /**
   * @param bytes    the payload (not copied).
   * @param context  how the payload is named in error messages.
   */
  explicit BinaryReader(std::span<const std::uint8_t> bytes, std::string context = "binary payload")
      : bytes_(bytes), context_(std::move(context)) {}

  /**
   * @brief Reads one value.
   * @tparam T a miqd::io::BinaryScalar.
   * @return the value.
   * @throws miqd::FormatError when fewer than sizeof(T) bytes are left, or a bool byte is
   *         neither 0 nor 1.
   */
  template <BinaryScalar T>
  T get() {
    if constexpr (std::is_same_v<T, bool>) {
      need(1, "bool");
      const std::uint8_t b = bytes_[pos_++];
      if (b > 1) fail("bool byte " + std::to_string(b) + " at offset " + std::to_string(pos_ - 1) + " is not 0 or 1");
      return b == 1;
    } else if constexpr (std::is_enum_v<T>) {
      return static_cast<T>(get<std::underlying_type_t<T>>());
    } else {
      need(sizeof(T), "value");
      const T v = detail::load_le<T>(bytes_.data() + pos_);
      pos_ += sizeof(T);
      return v;
    }
  }

  /**
   * @brief Reads exactly `out.size()` elements written without a count (put_array()).
   * @tparam T a miqd::io::BinaryScalar.
   * @param out where the elements go.
   * @throws miqd::FormatError when too few bytes are left.
   */
  template <BinaryScalar T>
  void get_array(std::span<T> out) {
    need_elements(out.size(), sizeof(T));
    if constexpr (detail::stored_as_is<T>) {
      if (!out.empty()) std::memcpy(out.data(), bytes_.data() + pos_, out.size_bytes());
      pos_ += out.size_bytes();
    } else {
      for (T& v : out) v = get<T>();
    }
  }

  /**
   * @brief Reads a count-prefixed vector (put_vector()).
   * @tparam T a miqd::io::BinaryScalar.
   * @return the elements.
   * @throws miqd::FormatError when the count exceeds the bytes left.
   */
  template <BinaryScalar T>
  std::vector<T> get_vector() {
    const std::uint64_t n = get<std::uint64_t>();
    need_elements(n, sizeof(T));
    std::vector<T> v(static_cast<std::size_t>(n));
    get_array(std::span<T>(v));
    return v;
  }

  /**
   * @brief Reads a count-prefixed vector whose length the caller knows, into `out`.
   * @tparam T a miqd::io::BinaryScalar.
   * @param out where the elements go; its size is the expected count.
   * @throws miqd::FormatError when the stored count differs from `out.size()` or the bytes
   *         run out.
   */
  template <BinaryScalar T>
  void get_vector_into(std::span<T> out) {
    const std::uint64_t n = get<std::uint64_t>();
    if (n != out.size())
      fail("expected " + std::to_string(out.size()) + " elements, found a count of " + std::to_string(n) +
           " at offset " + std::to_string(pos_ - 8));
    get_array(out);
  }

  /**
   * @brief Reads a length-prefixed string (put_string()).
   * @return the string.
   * @throws miqd::FormatError when the length exceeds the bytes left.
   */
  std::string get_string() {
    const std::uint64_t n = get<std::uint64_t>();
    need_elements(n, 1);
    std::string s(reinterpret_cast<const char*>(bytes_.data() + pos_), static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }

  /**
   * @brief Reads `n` raw bytes (put_bytes()).
   * @param n how many.
   * @return a view of them inside the payload.
   * @throws miqd::FormatError when fewer are left.
   */
  std::span<const std::uint8_t> get_bytes(std::size_t n) {
    need(n, "raw bytes");
    const auto s = bytes_.subspan(pos_, n);
    pos_ += n;
    return s;
  }

  /**
   * @brief Reads a 64-bit count and checks it against a bound, so that a damaged count
   * cannot make its reader allocate absurd amounts of memory.
   * @param what   the count's name, for the error message.
   * @param limit  the largest accepted value.
   * @return the count.
   * @throws miqd::FormatError naming `what` when the count exceeds `limit`.
   */
  std::size_t get_size(const char* what, std::uint64_t limit) {
    const auto v = get<std::uint64_t>();
    if (v > limit) fail(std::string(what) + " = " + std::to_string(v) + " exceeds the limit " + std::to_string(limit));
    return static_cast<std::size_t>(v);
  }

  /**
   * @brief Reads `n` elements written without a count into a new vector; the bytes are
   * checked to be there before the vector is allocated.
   * @tparam T a miqd::io::BinaryScalar.
   * @param n how many.
   * @return the elements.
   * @throws miqd::FormatError when too few bytes are left.
   */
  template <BinaryScalar T>
  std::vector<T> get_values(std::uint64_t n) {
    need_elements(n, sizeof(T));
    std::vector<T> v(static_cast<std::size_t>(n));
    get_array(std::span<T>(v));
    return v;
  }

  /**
   * @brief A FormatError whose message names this payload, for the caller's own checks.
   * @param what what is wrong.
   * @return the error, to throw.
   */
  [[nodiscard]] FormatError error(const std::string& what) const { return FormatError(context_ + ": " + what); }

  /// @brief Bytes not read yet.
  std::size_t remaining() const noexcept { return bytes_.size() - pos_; }
  /// @brief Offset of the next read.
  std::size_t position() const noexcept { return pos_; }
  /// @brief True when everything was read.
  bool at_end() const noexcept { return pos_ == bytes_.size(); }

  /// @brief Raises FormatError when bytes are left over: a payload longer than its reader
  /// expects was written by a different format or is corrupt.
  void expect_end() const {
    if (!at_end()) fail(std::to_string(remaining()) + " unexpected trailing bytes at offset " + std::to_string(pos_));
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw FormatError(context_ + ": " + what); }

  void need(std::size_t n, const char* what) const {
    if (n > remaining())
      fail(std::string("truncated: reading ") + what + " of " + std::to_string(n) + " bytes at offset " +
           std::to_string(pos_) + ", only " + std::to_string(remaining()) + " left");
  }

  void need_elements(std::uint64_t count, std::size_t size) const {
    // Division instead of multiplication: a corrupt count must not overflow the check.
    if (count > remaining() / size)
      fail("truncated: " + std::to_string(count) + " elements of " + std::to_string(size) + " bytes at offset " +
           std::to_string(pos_) + ", only " + std::to_string(remaining()) + " bytes left");
  }

  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
  std::string context_;
};

}  // namespace miqd::io
