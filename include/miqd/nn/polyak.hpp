/**
 * @file
 * @brief miqd::nn::soft_update: Polyak averaging of a target network towards its source.
 */
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

/**
 * @brief target = tau * source + (1 - tau) * target, element-wise over flat parameters.
 *
 * The slowly-moving target networks of DDPG (Lillicrap et al., 2016, "Continuous control
 * with deep reinforcement learning", ICLR) and TD3, which PGA-MAP-Elites and MIQD's
 * critics use with tau = 0.005.
 *
 * @tparam T scalar type.
 * @param target parameters to update in place.
 * @param source parameters to move towards.
 * @param tau averaging weight in [0, 1]; 1 copies `source`, 0 leaves `target` unchanged.
 * @throws DimensionError when the spans differ in size.
 * @throws ConfigError when `tau` is outside [0, 1].
 */
template <class T>
void soft_update(std::span<T> target, std::span<const T> source, double tau) {
  miqd::detail::check_size("soft_update: source parameters", source.size(), target.size());
  if (!(tau >= 0.0 && tau <= 1.0)) {
    throw ConfigError("soft_update: tau must be in [0, 1], got " + std::to_string(tau));
  }
  const auto n = static_cast<Eigen::Index>(target.size());
  VectorMap<T> t(target.data(), n);
  ConstVectorMap<T> s(source.data(), n);
  const auto a = static_cast<T>(tau), b = static_cast<T>(1.0 - tau);
  t = a * s + b * t;
}

/**
 * @brief Polyak update of a target network from a source network of the same layout.
 *
 * @code{.cpp}
 * miqd::nn::Mlp<float> critic = ..., critic_target = critic;
 * miqd::nn::soft_update(critic_target, critic, 0.005);
 * @endcode
 *
 * @tparam T scalar type.
 * @param target network to update (an Mlp or an MlpView).
 * @param source network to move towards.
 * @param tau averaging weight in [0, 1].
 * @throws DimensionError when the layouts differ (both are named).
 * @throws ConfigError when `tau` is outside [0, 1].
 */
template <class T>
void soft_update(MlpView<T>& target, const BasicMlp<T>& source, double tau) {
  if (!(target.layout() == source.layout())) {
    throw DimensionError("soft_update: target layout " + target.layout().to_string() +
                         " differs from source layout " + source.layout().to_string());
  }
  soft_update(target.parameter_span(), source.parameter_span(), tau);
}

}  // namespace miqd::nn
