// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief Shared internals of miqd::intrinsic: argument checks.
 */
#pragma once

#include <cstddef>
#include <string>

#include <miqd/core/error.hpp>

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

}  // namespace miqd::intrinsic::detail
