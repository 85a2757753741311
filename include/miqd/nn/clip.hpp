/**
 * @file
 * @brief miqd::nn::clip_grad_norm: rescales a flat gradient to a maximum Euclidean norm.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <string>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>

namespace miqd::nn {

/**
 * @brief Scales `grad` so that its Euclidean norm is at most `max_norm`; returns the norm
 * it had before.
 *
 * Clipping by the global norm (Pascanu, Mikolov & Bengio, 2013, "On the difficulty of
 * training recurrent neural networks", ICML) keeps the direction of the step. Unlike
 * PyTorch's `clip_grad_norm_`, which divides by norm + 1e-6, the scale here is exactly
 * max_norm / norm, so a clipped gradient has norm max_norm to rounding.
 *
 * @tparam T scalar type.
 * @param grad the gradient, modified in place when its norm exceeds `max_norm`.
 * @param max_norm the largest norm allowed, positive.
 * @return the norm of `grad` before clipping.
 * @throws ConfigError when `max_norm` is not positive.
 * @throws NumericError when the gradient holds NaN or infinity (then nothing is scaled).
 *
 * @code{.cpp}
 * const float norm = miqd::nn::clip_grad_norm(std::span<float>(grad.data(), n), 10.0f);
 * @endcode
 */
template <class T>
T clip_grad_norm(std::span<T> grad, T max_norm) {
  if (!(max_norm > T(0))) {
    throw ConfigError("clip_grad_norm: max_norm must be positive, got " +
                      std::to_string(static_cast<double>(max_norm)));
  }
  VectorMap<T> g(grad.data(), static_cast<Eigen::Index>(grad.size()));
  const T norm = g.norm();
  if (!std::isfinite(norm)) {
    throw NumericError("clip_grad_norm: the gradient (" + std::to_string(grad.size()) +
                       " entries) holds NaN or infinity");
  }
  if (norm > max_norm) g *= max_norm / norm;
  return norm;
}

/// @brief As clip_grad_norm(std::span<T>, T) for an Eigen vector.
/// @tparam T scalar type. @param grad the gradient. @param max_norm the largest norm allowed.
/// @return the norm before clipping.
template <class T>
T clip_grad_norm(VectorX<T>& grad, T max_norm) {
  return clip_grad_norm(std::span<T>(grad.data(), static_cast<std::size_t>(grad.size())),
                        max_norm);
}

}  // namespace miqd::nn
