/**
 * @file
 * @brief The episode descriptor (paper eq. 15): the mean of the per-step features.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::descriptor {

namespace detail {

// Checks the step-major feature layout and returns the number of steps T.
inline std::size_t steps_of(const char* who, std::span<const float> phi, std::size_t feature_size) {
  if (feature_size == 0) throw DimensionError(std::string(who) + ": feature_size is 0");
  if (phi.size() % feature_size != 0) {
    throw DimensionError(std::string(who) + ": " + std::to_string(phi.size()) +
                         " features are not a whole number of steps of " +
                         std::to_string(feature_size));
  }
  const std::size_t steps = phi.size() / feature_size;
  if (steps == 0) throw DimensionError(std::string(who) + ": the episode has no steps");
  return steps;
}

}  // namespace detail

/**
 * @brief The episode descriptor, BD = (1/T) sum_t phi(s_t) (paper eq. 15; for feet contacts
 * the fraction of steps each foot touches the ground).
 *
 * @code{.cpp}
 * // phi: T steps of F features, step t at phi[t*F .. t*F+F)
 * std::vector<float> bd = miqd::descriptor::episode_descriptor(phi, F);
 * @endcode
 *
 * The sum is accumulated in double, so long episodes lose no precision.
 *
 * @param phi the per-step features, feature_size x T, one step's features contiguous.
 * @param feature_size features per step (F).
 * @param out receives the F means.
 * @throws miqd::DimensionError when F is 0, phi is not a whole number of steps, the
 *         episode is empty, or out.size() != F.
 */
inline void episode_descriptor(std::span<const float> phi, std::size_t feature_size,
                               std::span<float> out) {
  const std::size_t steps = detail::steps_of("episode_descriptor", phi, feature_size);
  miqd::detail::check_size("episode_descriptor: out", out.size(), feature_size);
  std::vector<double> sum(feature_size, 0.0);
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t k = 0; k < feature_size; ++k) sum[k] += phi[t * feature_size + k];
  }
  for (std::size_t k = 0; k < feature_size; ++k) {
    out[k] = static_cast<float>(sum[k] / static_cast<double>(steps));
  }
}

/**
 * @brief As above, returning the descriptor.
 * @param phi the per-step features, feature_size x T, step-major.
 * @param feature_size features per step.
 * @return the F means.
 */
[[nodiscard]] inline std::vector<float> episode_descriptor(std::span<const float> phi,
                                                           std::size_t feature_size) {
  std::vector<float> out(feature_size);
  episode_descriptor(phi, feature_size, out);
  return out;
}

/**
 * @brief The StepDescriptor that gives every step its episode's descriptor (eq. 15): the
 * full-episode conditioning of MIQD's ablation (paper Figure 3) and of DCG-MAP-Elites.
 *
 * @code{.cpp}
 * miqd::descriptor::EpisodeDescriptor d;
 * d.per_step(phi, F, episode, out);   // out = episode, repeated for every step
 * @endcode
 */
class EpisodeDescriptor {
 public:
  /**
   * @brief Writes `episode` into every step of `out`.
   * @param phi the episode's features, F x T (only its length is read).
   * @param feature_size F.
   * @param episode the episode descriptor, F values.
   * @param out F x T values.
   * @throws miqd::DimensionError on a size mismatch.
   */
  void per_step(std::span<const float> phi, std::size_t feature_size,
                std::span<const float> episode, std::span<float> out) const {
    const std::size_t steps = detail::steps_of("EpisodeDescriptor::per_step", phi, feature_size);
    miqd::detail::check_size("EpisodeDescriptor::per_step: episode", episode.size(), feature_size);
    miqd::detail::check_size("EpisodeDescriptor::per_step: out", out.size(), phi.size());
    for (std::size_t t = 0; t < steps; ++t) {
      std::copy(episode.begin(), episode.end(), out.begin() + static_cast<std::ptrdiff_t>(t * feature_size));
    }
  }
};

}  // namespace miqd::descriptor
