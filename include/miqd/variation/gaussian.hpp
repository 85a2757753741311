/**
 * @file
 * @brief miqd::variation::Gaussian, isotropic Gaussian mutation.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::variation {

/**
 * @brief Parameters of variation::Gaussian.
 */
struct GaussianParams {
  double sigma = 0.01;  ///< standard deviation added to every parameter
  float lower = -std::numeric_limits<float>::infinity();  ///< children are clipped to [lower, upper]; no clipping by default
  float upper = std::numeric_limits<float>::infinity();   ///< upper clipping bound
};

/**
 * @brief Gaussian mutation: child = x + sigma * N(0, I), the classic MAP-Elites operator
 * (Mouret & Clune, 2015, arXiv:1504.04909).
 *
 * @code{.cpp}
 * miqd::variation::Gaussian mutation({.sigma = 0.02});
 * mutation.mutate(rng, parent, child);
 * @endcode
 *
 * Models variation::Mutation, and variation::Variation by ignoring the second parent.
 */
class Gaussian {
 public:
  /**
   * @param params sigma and optional clipping bounds.
   * @throws miqd::ConfigError on a negative or non-finite sigma, or lower > upper.
   */
  explicit Gaussian(GaussianParams params = {}) : p_(params) {
    if (!(p_.sigma >= 0.0) || !std::isfinite(p_.sigma)) {
      throw ConfigError("gaussian mutation: sigma must be finite and >= 0, got " +
                        std::to_string(p_.sigma));
    }
    if (!(p_.lower <= p_.upper)) throw ConfigError("gaussian mutation: lower must be <= upper");
  }

  /// The parameters.
  [[nodiscard]] const GaussianParams& params() const noexcept { return p_; }

  /**
   * @brief Writes one child.
   * @param rng the random stream (size normal draws).
   * @param x the parent.
   * @param child receives the child; may be `x` itself.
   * @throws miqd::DimensionError when the sizes differ.
   */
  void mutate(Rng& rng, std::span<const float> x, std::span<float> child) const {
    miqd::detail::check_size("gaussian mutation: child", child.size(), x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double v = static_cast<double>(x[i]) + p_.sigma * rng.normal();
      child[i] = std::clamp(static_cast<float>(v), p_.lower, p_.upper);
    }
  }

  /**
   * @brief As mutate(); `y` is ignored (so the operator fits where two parents are given).
   * @param rng the random stream. @param x the parent. @param y ignored.
   * @param child receives the child.
   */
  void vary(Rng& rng, std::span<const float> x, std::span<const float> y,
            std::span<float> child) const {
    (void)y;
    mutate(rng, x, child);
  }

 private:
  GaussianParams p_;
};

}  // namespace miqd::variation
