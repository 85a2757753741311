/**
 * @file
 * @brief The exception types miqd throws.
 *
 * Every error names what was wrong: the component, the quantity and the values seen, so
 * that a user reading only the message knows what to fix. All derive from miqd::Error, so
 * `catch (const miqd::Error&)` catches everything miqd raises on bad input.
 */
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace miqd {

/// @brief Base of every exception miqd throws on bad input or corrupted data.
class Error : public std::runtime_error {
 public:
  /// @param what the message, naming what was wrong.
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// @brief A vector, matrix or span had the wrong size.
class DimensionError : public Error {
 public:
  /// @param what the message, naming the quantity and both sizes.
  explicit DimensionError(const std::string& what) : Error(what) {}
};

/// @brief A file or buffer (weights, checkpoint, model, config) is malformed, truncated or
/// fails its checksum.
class FormatError : public Error {
 public:
  /// @param what the message, naming the file or section and the defect.
  explicit FormatError(const std::string& what) : Error(what) {}
};

/// @brief A configuration value or parameter is outside what the component accepts.
class ConfigError : public Error {
 public:
  /// @param what the message, naming the key, the value and what is accepted.
  explicit ConfigError(const std::string& what) : Error(what) {}
};

/// @brief A number that must be finite was NaN or infinite.
class NumericError : public Error {
 public:
  /// @param what the message, naming where the non-finite value appeared.
  explicit NumericError(const std::string& what) : Error(what) {}
};

namespace detail {

/// Throws DimensionError unless `got == expected`; `what` names the quantity.
inline void check_size(const char* what, std::size_t got, std::size_t expected) {
  if (got != expected) {
    throw DimensionError(std::string(what) + ": expected size " + std::to_string(expected) +
                         ", got " + std::to_string(got));
  }
}

}  // namespace detail
}  // namespace miqd
