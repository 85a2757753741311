/**
 * @file
 * @brief miqd::nn::Adam, the bias-corrected Adam optimiser over a flat parameter vector.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <type_traits>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>

namespace miqd::nn {

/**
 * @brief Hyper-parameters of Adam; the defaults are the paper's (and PyTorch's) except
 * `lr`, which is the common actor/critic learning rate of TD3-style code.
 */
struct AdamParams {
  double lr = 3e-4;       ///< learning rate (step size), > 0
  double beta1 = 0.9;     ///< decay of the first-moment estimate, in [0, 1)
  double beta2 = 0.999;   ///< decay of the second-moment estimate, in [0, 1)
  double eps = 1e-8;      ///< added to sqrt(v_hat) in the denominator, > 0
};

/**
 * @brief Adam with bias correction, over a flat parameter span.
 *
 * Kingma & Ba, 2015, "Adam: A Method for Stochastic Optimization", ICLR (Algorithm 1):
 * @code{.unparsed}
 * t += 1;  m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2
 * theta -= lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
 * @endcode
 * (eps outside the square root, as in PyTorch's `torch.optim.Adam`.)
 *
 * @tparam T scalar type of parameters, gradients and moments.
 *
 * @code{.cpp}
 * miqd::nn::Adam<float> opt(critic.num_parameters(), {.lr = 3e-4});
 * critic.backward(dq, grad, dx);
 * opt.step(critic.parameter_span(), grad);
 * @endcode
 */
template <class T = float>
class Adam {
 public:
  /**
   * @brief Zero moments for `size` parameters.
   * @param size number of parameters this optimiser steps.
   * @param params hyper-parameters.
   * @throws ConfigError when a hyper-parameter is out of range.
   */
  explicit Adam(std::size_t size, AdamParams params = {})
      : params_(validated(params)),
        m_(VectorX<T>::Zero(static_cast<Eigen::Index>(size))),
        v_(VectorX<T>::Zero(static_cast<Eigen::Index>(size))),
        root_(std::min(kBlock, static_cast<Eigen::Index>(size))) {}

  /**
   * @brief One Adam update of `theta` along `grad`; allocates nothing.
   * @param theta parameters, `size()` entries, updated in place.
   * @param grad gradient of the loss to minimise, `size()` entries.
   * @throws DimensionError on a size mismatch.
   */
  void step(std::span<T> theta, std::span<const T> grad) {
    miqd::detail::check_size("Adam::step: parameters", theta.size(), size());
    miqd::detail::check_size("Adam::step: gradient", grad.size(), size());
    ++t_;
    const auto n = static_cast<Eigen::Index>(size());
    const auto b1 = static_cast<T>(params_.beta1), b2 = static_cast<T>(params_.beta2);
    // Bias corrections in double: 1 - beta^t loses precision in float for small t.
    const double c1 = 1.0 - std::pow(params_.beta1, static_cast<double>(t_));
    const double c2 = 1.0 - std::pow(params_.beta2, static_cast<double>(t_));
    const auto step_size = static_cast<T>(params_.lr / c1);
    const auto inv_sqrt_c2 = static_cast<T>(1.0 / std::sqrt(c2));
    const auto eps = static_cast<T>(params_.eps);
    if constexpr (std::is_same_v<T, float>) {
      // Block by block, so that the four passes over a block (m, v, sqrt v, theta) find it
      // in the L1 cache: one pass over memory instead of four. Every element sees the same
      // operations in the same order as in one pass over the whole vector.
      for (Eigen::Index first = 0; first < n; first += kBlock) {
        const Eigen::Index len = std::min(kBlock, n - first);
        auto m = m_.segment(first, len);
        auto v = v_.segment(first, len);
        const ConstVectorMap<T> g(grad.data() + first, len);
        m = b1 * m + (T(1) - b1) * g;
        v = b2 * v + (T(1) - b2) * g.cwiseAbs2();
        exact_sqrt(v.data(), root_.data(), len);
        VectorMap<T>(theta.data() + first, len).array() -=
            step_size * m.array() / (root_.head(len).array() * inv_sqrt_c2 + eps);
      }
    } else {
      // Eigen's vectorised double sqrt is the exact instruction.
      VectorMap<T> p(theta.data(), n);
      const ConstVectorMap<T> g(grad.data(), n);
      m_ = b1 * m_ + (T(1) - b1) * g;
      v_ = b2 * v_ + (T(1) - b2) * g.cwiseAbs2();
      p.array() -= step_size * m_.array() / (v_.array().sqrt() * inv_sqrt_c2 + eps);
    }
  }

  /// @brief As step(span, span) with an Eigen gradient (e.g. the buffer backward() filled).
  /// @param theta parameters, updated in place. @param grad gradient.
  void step(std::span<T> theta, const Eigen::Ref<const VectorX<T>>& grad) {
    step(theta, std::span<const T>(grad.data(), static_cast<std::size_t>(grad.size())));
  }

  /// @brief As step(span, span) with Eigen vectors.
  /// @param theta parameters, updated in place. @param grad gradient.
  void step(Eigen::Ref<VectorX<T>> theta, const Eigen::Ref<const VectorX<T>>& grad) {
    step(std::span<T>(theta.data(), static_cast<std::size_t>(theta.size())),
         std::span<const T>(grad.data(), static_cast<std::size_t>(grad.size())));
  }

  /// @brief Number of parameters stepped.
  [[nodiscard]] std::size_t size() const noexcept { return static_cast<std::size_t>(m_.size()); }
  /// @brief Number of steps taken (t in the paper).
  [[nodiscard]] std::uint64_t steps() const noexcept { return t_; }
  /// @brief The hyper-parameters.
  [[nodiscard]] const AdamParams& params() const noexcept { return params_; }
  /// @brief First-moment estimate m.
  [[nodiscard]] const VectorX<T>& first_moment() const noexcept { return m_; }
  /// @brief Second-moment estimate v.
  [[nodiscard]] const VectorX<T>& second_moment() const noexcept { return v_; }

  /// @brief Changes the learning rate (for schedules); the moments are kept.
  /// @param lr the new learning rate, > 0.
  /// @throws ConfigError when `lr` is not positive and finite.
  void set_lr(double lr) {
    AdamParams p = params_;
    p.lr = lr;
    params_ = validated(p);
  }

  /**
   * @brief Restores a saved state (used by deserialisation).
   * @param t step count. @param m first moment. @param v second moment.
   * @throws DimensionError when `m` or `v` has the wrong size.
   */
  void set_state(std::uint64_t t, const Eigen::Ref<const VectorX<T>>& m,
                 const Eigen::Ref<const VectorX<T>>& v) {
    miqd::detail::check_size("Adam::set_state: first moment", static_cast<std::size_t>(m.size()),
                             size());
    miqd::detail::check_size("Adam::set_state: second moment",
                             static_cast<std::size_t>(v.size()), size());
    t_ = t;
    m_ = m;
    v_ = v;
  }

  /// @brief Forgets the moments and the step count.
  void reset() noexcept {
    m_.setZero();
    v_.setZero();
    t_ = 0;
  }

 private:
  static constexpr Eigen::Index kBlock = 1024;  // 4 KB of floats per vector: 20 KB in all

  // out[i] = sqrt(in[i]) for floats, correctly rounded. IEEE 754 requires the square root
  // to be correctly rounded, so the processors' sqrt instructions agree to the last bit;
  // Eigen's vectorised float sqrt (under EIGEN_FAST_MATH, its default) is instead the
  // rsqrt estimate refined once, whose last bits differ between processors, and training
  // (and every archive after it) would differ from one machine to the next. (Taking it in
  // double and rounding back gives the same bits, but Eigen 3.4 does not vectorise the
  // casts: Adam then ran at a quarter of this speed.)
  static void exact_sqrt(const float* in, float* out, Eigen::Index n) {
    Eigen::Index i = 0;
#if defined(__AVX512F__)
    for (; i + 16 <= n; i += 16) _mm512_storeu_ps(out + i, _mm512_sqrt_ps(_mm512_loadu_ps(in + i)));
#elif defined(__AVX__)
    for (; i + 8 <= n; i += 8) _mm256_storeu_ps(out + i, _mm256_sqrt_ps(_mm256_loadu_ps(in + i)));
#elif defined(__SSE2__)
    for (; i + 4 <= n; i += 4) _mm_storeu_ps(out + i, _mm_sqrt_ps(_mm_loadu_ps(in + i)));
#endif
    for (; i < n; ++i) out[i] = std::sqrt(in[i]);
  }

  static AdamParams validated(AdamParams p) {
    auto bad = [](const std::string& what) { throw ConfigError("Adam: " + what); };
    if (!(p.lr > 0) || !std::isfinite(p.lr)) bad("lr must be positive, got " + std::to_string(p.lr));
    if (!(p.beta1 >= 0 && p.beta1 < 1)) bad("beta1 must be in [0, 1), got " + std::to_string(p.beta1));
    if (!(p.beta2 >= 0 && p.beta2 < 1)) bad("beta2 must be in [0, 1), got " + std::to_string(p.beta2));
    if (!(p.eps > 0) || !std::isfinite(p.eps)) bad("eps must be positive, got " + std::to_string(p.eps));
    return p;
  }

  AdamParams params_;
  VectorX<T> m_, v_;
  VectorX<T> root_;  // sqrt(v) of one block (float): scratch, not state
  std::uint64_t t_ = 0;
};

}  // namespace miqd::nn
