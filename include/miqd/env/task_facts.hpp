/**
 * @file
 * @brief What a task may declare about itself beyond env::Environment, its descriptor box
 * and its lowest per-step reward, and the defaults the library takes when it does not.
 *
 * Cheap to include: no Eigen, no MuJoCo.
 */
#pragma once

#include <cmath>
#include <concepts>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::env {

/// @brief The box the episode descriptors lie in: lower and upper corners, one per feature.
struct DescriptorBox {
  std::vector<double> lower;  ///< lower corner
  std::vector<double> upper;  ///< upper corner

  /// Whether this is the unit box [0, 1]^F.
  [[nodiscard]] bool unit() const {
    for (double v : lower) {
      if (v != 0.0) return false;
    }
    for (double v : upper) {
      if (v != 1.0) return false;
    }
    return true;
  }
};

/**
 * @brief The task's descriptor box: `e.descriptor_lower()` and `e.descriptor_upper()`
 * (each `feature_size()` values) where the environment declares them, else the unit box
 * [0, 1]^F (the Environment concept's default: features such as feet contacts in [0, 1]).
 *
 * An archive built without bounds covers this box (archive::GridParams, archive::CvtParams
 * left empty, taken by the QdLoop it is given to), and DCG-ME's normalisation and MIQD's
 * uniform fd* draws use it.
 * @param e the environment.
 * @throws miqd::ConfigError when the declared corners have the wrong size or are not
 *         finite with lower < upper.
 */
template <class E>
[[nodiscard]] DescriptorBox descriptor_box(const E& e) {
  const std::size_t f = e.feature_size();
  if constexpr (requires {
                  { e.descriptor_lower() } -> std::convertible_to<std::vector<double>>;
                  { e.descriptor_upper() } -> std::convertible_to<std::vector<double>>;
                }) {
    DescriptorBox box{e.descriptor_lower(), e.descriptor_upper()};
    if (box.lower.size() != f || box.upper.size() != f) {
      throw ConfigError("environment: descriptor_lower()/descriptor_upper() have " + std::to_string(box.lower.size()) +
                        "/" + std::to_string(box.upper.size()) + " values for a feature size of " + std::to_string(f));
    }
    for (std::size_t k = 0; k < f; ++k) {
      if (!std::isfinite(box.lower[k]) || !std::isfinite(box.upper[k]) || !(box.lower[k] < box.upper[k])) {
        throw ConfigError("environment: descriptor box dimension " + std::to_string(k) + " is [" +
                          std::to_string(box.lower[k]) + ", " + std::to_string(box.upper[k]) +
                          "]; need finite lower < upper");
      }
    }
    return box;
  } else {
    return {std::vector<double>(f, 0.0), std::vector<double>(f, 1.0)};
  }
}

/**
 * @brief The lowest reward one step of the task is expected to give, `e.lowest_step_reward()`,
 * where the environment declares it (MaMuJoCo: QDax's per-robot reward offsets, negated;
 * env::CoopPoint: its exact bound), else nothing.
 * @param e the environment.
 * @throws miqd::ConfigError when the declared value is not finite.
 */
template <class E>
[[nodiscard]] std::optional<double> lowest_step_reward(const E& e) {
  if constexpr (requires { { e.lowest_step_reward() } -> std::convertible_to<double>; }) {
    const double r = e.lowest_step_reward();
    if (!std::isfinite(r)) throw ConfigError("environment: lowest_step_reward() is not finite");
    return r;
  } else {
    return std::nullopt;
  }
}

/**
 * @brief The QD-score's offset for episodes of `steps` steps: the lowest return the task
 * can give, min(0, lowest_step_reward(e) x steps) (an episode that ends early returns less
 * than a full one only when step rewards can be negative), or 0 where the task declares no
 * lowest reward.
 * @param e the environment. @param steps the episode length the loop evaluates with.
 */
template <class E>
[[nodiscard]] double fitness_offset(const E& e, std::size_t steps) {
  const auto r = lowest_step_reward(e);
  if (!r || *r >= 0.0) return 0.0;
  return *r * static_cast<double>(steps);
}

}  // namespace miqd::env
