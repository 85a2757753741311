// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief intrinsic::BdDistance: DCG-MAP-Elites' descriptor-similarity reward
 * exp(-||d - d*|| / lengthscale).
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <string>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/intrinsic/detail/common.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace miqd::intrinsic {

/// @brief Which stored descriptor BdDistance compares with the target.
enum class DescriptorSource {
  episode,   ///< the episode descriptor repeated on every step (DCG-ME's d)
  fragment,  ///< the per-step fragment descriptor fd_t (paper eqs. 6-7)
  feature,   ///< the per-step feature phi(s_t)
};

/**
 * @brief Hyper-parameters of BdDistance.
 *
 * The default lengthscale 0.1 is QDax's DCRL-ME default (`dcrl_emitter.py`), meant for
 * descriptors normalised to [-1, 1]. The GECCO code of DCG-ME (`configs/dcg_me.yaml`)
 * instead sets it to 0.008 (max_bd - min_bd) on descriptors scaled by 1 / max_bd; for
 * feet-contact descriptors in [0, 1] that is 0.008.
 */
struct BdDistanceParams {
  double lengthscale = 0.1;                           ///< l in exp(-||d - d*|| / l), > 0
  DescriptorSource source = DescriptorSource::episode;  ///< which stored descriptor is d
  /// false: write the similarity s = exp(-||d - d*|| / l) (an additive bonus);
  /// true: write s * r, DCG-ME's relabelled reward, which *replaces* r (and needs r >= 0,
  /// hence DCG-ME's reward offset and clip at 0).
  bool multiply_extrinsic = false;
};

/**
 * @brief Reward from the distance between a transition's observed descriptor and a target.
 *
 * Faldor, Chalumeau, Flageat & Cully, 2023, "MAP-Elites with Descriptor-Conditioned
 * Gradients and Archive Distillation into a Single Policy", GECCO. A descriptor-conditioned
 * critic Q(s, u | d*) is trained on rewards relabelled with the target d*: a transition
 * whose episode showed descriptor d earns
 * @code{.unparsed}
 *   s(d, d*) = exp(-||d - d*||_2 / lengthscale)        (in (0, 1], 1 when d = d*)
 * @endcode
 * times its extrinsic reward (QDax: r' = exp(-||d - d'|| / l) r). The similarity is
 * exposed on its own as an additive bonus (the MIQD "BD distance instead of MI" variant)
 * and, with `multiply_extrinsic`, as DCG-ME's product.
 *
 * @tparam T scalar type of batches and rewards.
 *
 * @code{.cpp}
 * miqd::intrinsic::BdDistance<float> bd({.lengthscale = 0.1});
 * Eigen::MatrixXf r(1, batch.size());
 * bd.rewards(batch, target_descriptors, r);   // target_descriptors: D x n or D x 1
 * @endcode
 */
template <class T = Scalar>
class BdDistance {
 public:
  /// Scalar type of batches and rewards.
  using scalar_type = T;
  /// The mini-batch type rewards() reads.
  using batch_type = rl::Batch<T>;
  /// Matrix type of targets and rewards.
  using matrix_type = MatrixX<T>;
  /// Hyper-parameter type.
  using params_type = BdDistanceParams;
  /// rewards() compares each transition with the target descriptors (a gradient emitter
  /// refuses a Conditioning part that gives none).
  static constexpr bool reads_targets = true;

  /// @brief A reward with the default hyper-parameters (lengthscale 0.1, episode descriptors).
  BdDistance() : BdDistance(params_type{}) {}

  /**
   * @brief A reward with the given hyper-parameters.
   * @param params hyper-parameters.
   * @throws ConfigError when the lengthscale is not positive and finite.
   */
  explicit BdDistance(params_type params) : params_(params) {
    if (!(params_.lengthscale > 0) || !std::isfinite(params_.lengthscale)) {
      throw ConfigError("intrinsic::BdDistance: lengthscale must be positive and finite, got " +
                        std::to_string(params_.lengthscale));
    }
  }

  /// @brief The hyper-parameters.
  [[nodiscard]] const params_type& params() const noexcept { return params_; }

  /**
   * @brief exp(-||d_i - d*_i|| / l) for every column i (a target column is reused when
   * there is only one).
   * @param observed descriptors d, D x n.
   * @param targets target descriptors d*, D x n or D x 1.
   * @param out 1 x n similarities.
   * @throws DimensionError on a shape mismatch.
   */
  void similarity(const Eigen::Ref<const matrix_type>& observed,
                  const Eigen::Ref<const matrix_type>& targets, Eigen::Ref<matrix_type> out) const {
    const auto n = static_cast<std::size_t>(observed.cols());
    detail::check_targets("intrinsic::BdDistance", static_cast<std::size_t>(targets.rows()),
                          static_cast<std::size_t>(targets.cols()),
                          static_cast<std::size_t>(observed.rows()), n);
    detail::check_out("intrinsic::BdDistance", static_cast<std::size_t>(out.rows()),
                      static_cast<std::size_t>(out.cols()), n);
    const bool broadcast = targets.cols() == 1;
    // Accumulated in double: the exponent divides by a small lengthscale, so float
    // rounding of the distance would be amplified.
    const double inv_l = 1.0 / params_.lengthscale;
    for (Eigen::Index i = 0; i < observed.cols(); ++i) {
      const Eigen::Index j = broadcast ? 0 : i;
      double sq = 0.0;
      for (Eigen::Index k = 0; k < observed.rows(); ++k) {
        const double diff = static_cast<double>(observed(k, i)) - static_cast<double>(targets(k, j));
        sq += diff * diff;
      }
      out(0, i) = static_cast<T>(std::exp(-std::sqrt(sq) * inv_l));
    }
  }

  /**
   * @brief The reward of every transition of `batch` for the given targets.
   * @param batch the mini-batch; its descriptor named by `params().source` is d.
   * @param targets target descriptors d*, D x n or D x 1.
   * @param out 1 x batch.size(): the similarity, or similarity times `batch.rewards`
   *        when `params().multiply_extrinsic`.
   * @throws DimensionError on a shape mismatch.
   */
  void rewards(const batch_type& batch, const Eigen::Ref<const matrix_type>& targets,
               Eigen::Ref<matrix_type> out) const {
    const matrix_type& d = params_.source == DescriptorSource::episode ? batch.episode_descriptors
                           : params_.source == DescriptorSource::fragment
                               ? batch.fragment_descriptors
                               : batch.features;
    if (static_cast<std::size_t>(d.cols()) != batch.size()) {
      throw DimensionError("intrinsic::BdDistance::rewards: the batch's descriptors have " +
                           std::to_string(d.cols()) + " columns for " +
                           std::to_string(batch.size()) + " transitions");
    }
    similarity(d, targets, out);
    if (params_.multiply_extrinsic) {
      detail::check_out("intrinsic::BdDistance::rewards: batch.rewards",
                        static_cast<std::size_t>(batch.rewards.rows()),
                        static_cast<std::size_t>(batch.rewards.cols()), batch.size());
      out.array() *= batch.rewards.array();
    }
  }

 private:
  params_type params_;
};

}  // namespace miqd::intrinsic
