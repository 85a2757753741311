/**
 * @file
 * @brief miqd::nn::Sgd, plain stochastic gradient descent over a flat parameter vector.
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
 * @brief Plain gradient descent: theta -= lr * grad. Stateless apart from the rate.
 *
 * @tparam T scalar type.
 *
 * @code{.cpp}
 * miqd::nn::Sgd<float> opt(0.01);
 * opt.step(net.parameter_span(), grad);
 * @endcode
 */
template <class T = float>
class Sgd {
 public:
  /// @brief A descent with learning rate `lr`.
  /// @param lr step size, positive and finite.
  /// @throws ConfigError otherwise.
  explicit Sgd(double lr) : lr_(validated(lr)) {}

  /**
   * @brief theta -= lr * grad.
   * @param theta parameters, updated in place.
   * @param grad gradient, as many entries as `theta`.
   * @throws DimensionError when the sizes differ.
   */
  void step(std::span<T> theta, std::span<const T> grad) const {
    miqd::detail::check_size("Sgd::step: gradient", grad.size(), theta.size());
    const auto n = static_cast<Eigen::Index>(theta.size());
    VectorMap<T>(theta.data(), n) -= static_cast<T>(lr_) * ConstVectorMap<T>(grad.data(), n);
  }

  /// @brief As step(span, span) with an Eigen gradient (e.g. the buffer backward() filled).
  /// @param theta parameters, updated in place. @param grad gradient.
  void step(std::span<T> theta, const Eigen::Ref<const VectorX<T>>& grad) const {
    step(theta, std::span<const T>(grad.data(), static_cast<std::size_t>(grad.size())));
  }

  /// @brief As step(span, span) with Eigen vectors.
  /// @param theta parameters, updated in place. @param grad gradient.
  void step(Eigen::Ref<VectorX<T>> theta, const Eigen::Ref<const VectorX<T>>& grad) const {
    step(std::span<T>(theta.data(), static_cast<std::size_t>(theta.size())),
         std::span<const T>(grad.data(), static_cast<std::size_t>(grad.size())));
  }

  /// @brief The learning rate.
  [[nodiscard]] double lr() const noexcept { return lr_; }
  /// @brief Changes the learning rate.
  /// @param lr the new rate, positive and finite.
  /// @throws ConfigError otherwise.
  void set_lr(double lr) { lr_ = validated(lr); }

 private:
  static double validated(double lr) {
    if (!(lr > 0) || !std::isfinite(lr)) {
      throw ConfigError("Sgd: lr must be positive and finite, got " + std::to_string(lr));
    }
    return lr;
  }
  double lr_;
};

}  // namespace miqd::nn
