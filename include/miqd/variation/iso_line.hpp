/**
 * @file
 * @brief miqd::variation::IsoLine, the Iso+LineDD variation of PGA-MAP-Elites' GA half.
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
 * @brief Parameters of variation::IsoLine; the defaults are PGA-MAP-Elites'.
 */
struct IsoLineParams {
  double iso_sigma = 0.005;   ///< standard deviation of the isotropic Gaussian term (PGA-ME: 0.005)
  double line_sigma = 0.05;   ///< standard deviation of the step along y - x (PGA-ME: 0.05)
  float lower = -std::numeric_limits<float>::infinity();  ///< children are clipped to [lower, upper]; no clipping by default
  float upper = std::numeric_limits<float>::infinity();   ///< upper clipping bound
};

/**
 * @brief Iso+LineDD (Vassiliades & Mouret, 2018, "Discovering the elite hypervolume by
 * leveraging interspecies correlation", GECCO): child = x + iso_sigma * N(0, I) +
 * line_sigma * N(0, 1) * (y - x).
 *
 * The isotropic term explores around x; the line term, one scalar draw per child, moves
 * along the direction to another elite, exploiting the correlation between elites. Applied
 * to a whole team vector it perturbs every agent with one shared line coefficient.
 *
 * @code{.cpp}
 * miqd::variation::IsoLine iso_line;   // iso 0.005, line 0.05
 * iso_line.vary(rng, archive.solution(a), archive.solution(b), child);
 * @endcode
 *
 * Models variation::Variation.
 */
class IsoLine {
 public:
  /**
   * @param params the two standard deviations and optional clipping bounds.
   * @throws miqd::ConfigError on a negative or non-finite sigma, or lower > upper.
   */
  explicit IsoLine(IsoLineParams params = {}) : p_(params) {
    if (!(p_.iso_sigma >= 0.0) || !(p_.line_sigma >= 0.0) || !std::isfinite(p_.iso_sigma) ||
        !std::isfinite(p_.line_sigma)) {
      throw ConfigError("iso_line: sigmas must be finite and >= 0, got iso " +
                        std::to_string(p_.iso_sigma) + ", line " + std::to_string(p_.line_sigma));
    }
    if (!(p_.lower <= p_.upper)) throw ConfigError("iso_line: lower must be <= upper");
  }

  /// The parameters.
  [[nodiscard]] const IsoLineParams& params() const noexcept { return p_; }

  /**
   * @brief Writes one child.
   * @param rng the random stream (1 + size normal draws).
   * @param x the parent being varied. @param y the other elite giving the line direction.
   * @param child receives the child; may be `x` itself.
   * @throws miqd::DimensionError when the sizes differ.
   */
  void vary(Rng& rng, std::span<const float> x, std::span<const float> y,
            std::span<float> child) const {
    miqd::detail::check_size("iso_line: parent y", y.size(), x.size());
    miqd::detail::check_size("iso_line: child", child.size(), x.size());
    const double line = p_.line_sigma * rng.normal();
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double xi = x[i];
      const double v = xi + p_.iso_sigma * rng.normal() + line * (static_cast<double>(y[i]) - xi);
      child[i] = std::clamp(static_cast<float>(v), p_.lower, p_.upper);
    }
  }

 private:
  IsoLineParams p_;
};

}  // namespace miqd::variation
