// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief A small Adam optimiser over flat parameter spans, used by the rl trainers.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>

namespace miqd::rl::detail {

// Adam (Kingma & Ba, 2015) with PyTorch's defaults and bias correction folded into the
// step size. Kept here so that the critic, the greedy actor and every policy-gradient
// offspring own independent, resettable moment estimates of exactly their parameters
// (PGA-ME resets them for each offspring).
template <class T>
class Adam {
 public:
  Adam() = default;
  Adam(std::size_t n, double lr, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8)
      : m_(VectorX<T>::Zero(static_cast<Eigen::Index>(n))),
        v_(VectorX<T>::Zero(static_cast<Eigen::Index>(n))),
        lr_(lr), beta1_(beta1), beta2_(beta2), eps_(eps) {}

  void reset() {
    m_.setZero();
    v_.setZero();
    t_ = 0;
  }
  [[nodiscard]] std::size_t size() const noexcept { return static_cast<std::size_t>(m_.size()); }
  [[nodiscard]] std::uint64_t steps() const noexcept { return t_; }
  [[nodiscard]] double learning_rate() const noexcept { return lr_; }

  // params -= lr * mhat / (sqrt(vhat) + eps), for a gradient of the loss to minimise.
  void step(std::span<T> params, std::span<const T> grad) {
    miqd::detail::check_size("Adam::step: parameters", params.size(), size());
    miqd::detail::check_size("Adam::step: gradient", grad.size(), size());
    ++t_;
    const double c1 = 1.0 - std::pow(beta1_, static_cast<double>(t_));
    const double c2 = 1.0 - std::pow(beta2_, static_cast<double>(t_));
    const auto n = static_cast<Eigen::Index>(params.size());
    VectorMap<T> p(params.data(), n);
    ConstVectorMap<T> g(grad.data(), n);
    m_ = T(beta1_) * m_ + T(1.0 - beta1_) * g;
    v_ = T(beta2_) * v_ + T(1.0 - beta2_) * g.cwiseAbs2();
    const T step = static_cast<T>(lr_ / c1);
    const T eps = static_cast<T>(eps_ * std::sqrt(c2));
    // lr * (m / c1) / (sqrt(v / c2) + eps) == (lr / c1) * sqrt(c2) * m / (sqrt(v) + eps sqrt(c2))
    p.array() -= step * static_cast<T>(std::sqrt(c2)) * m_.array() / (v_.array().sqrt() + eps);
  }

 private:
  VectorX<T> m_, v_;
  double lr_ = 1e-3, beta1_ = 0.9, beta2_ = 0.999, eps_ = 1e-8;
  std::uint64_t t_ = 0;
};

}  // namespace miqd::rl::detail
