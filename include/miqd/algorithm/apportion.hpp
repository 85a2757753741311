/**
 * @file
 * @brief algorithm::apportion: how the generic loop splits a batch among its emitters.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::algorithm {

/**
 * @brief Splits `batch` offspring among emitters in proportion to their shares, by the
 * largest-remainder (Hamilton) method.
 *
 * Emitter i's quota is q_i = batch x share_i / sum_j share_j; it first gets floor(q_i), and
 * the offspring left over go one each to the largest fractional parts q_i - floor(q_i),
 * ties to the earlier emitter. The counts always add up to `batch`, differ from the exact
 * quotas by less than one, and do not depend on how the shares are scaled: {1/2, 1/2} and
 * {1, 1} split alike. For example shares {1/4, 1/2, 1/4} (MIQD's) give {2, 4, 2} of 8,
 * {3, 5, 2} of 10 and {0, 1, 0} of 1.
 *
 * @param batch offspring per iteration.
 * @param shares each emitter's share, finite and >= 0, not all 0.
 * @return one count per share.
 * @throws miqd::ConfigError when a share is negative or not finite, or all are 0.
 */
inline std::vector<std::size_t> apportion(std::size_t batch, std::span<const double> shares) {
  double total = 0.0;
  for (std::size_t i = 0; i < shares.size(); ++i) {
    if (!(shares[i] >= 0.0) || !std::isfinite(shares[i])) {
      throw ConfigError("apportion: the share of emitter " + std::to_string(i) +
                        " must be finite and >= 0, got " + std::to_string(shares[i]));
    }
    total += shares[i];
  }
  if (!(total > 0.0)) throw ConfigError("apportion: every emitter's share is 0");
  std::vector<std::size_t> counts(shares.size());
  std::vector<double> remainder(shares.size());
  std::size_t given = 0;
  for (std::size_t i = 0; i < shares.size(); ++i) {
    const double quota = static_cast<double>(batch) * shares[i] / total;
    // The epsilon keeps quotas that are whole numbers in exact arithmetic (0.3 x 10)
    // from flooring one low.
    counts[i] = std::min(batch, static_cast<std::size_t>(std::floor(quota + 1e-9)));
    remainder[i] = quota - static_cast<double>(counts[i]);
    given += counts[i];
  }
  std::vector<std::size_t> order(shares.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return remainder[a] > remainder[b]; });
  // The floors add up to at least batch - n + 1 and, as the quotas add up to batch, to at
  // most batch: fewer than n offspring are left, one for each of the largest remainders.
  for (std::size_t k = 0; given < batch; ++k, ++given) ++counts[order[k]];
  return counts;
}

}  // namespace miqd::algorithm
