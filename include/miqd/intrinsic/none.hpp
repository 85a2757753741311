// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief intrinsic::None: the zero intrinsic reward of methods that train on the extrinsic
 * reward alone (MAP-Elites, PGA-MAP-Elites).
 */
#pragma once

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/intrinsic/detail/common.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace miqd::intrinsic {

/**
 * @brief The intrinsic reward that is identically zero.
 *
 * The slot filler for algorithms whose critic sees only the environment's reward:
 * PGA-MAP-Elites (Nilsson & Cully, 2021, "Policy gradient assisted MAP-Elites", GECCO) and
 * MAP-Elites, which has no critic at all (Mouret & Clune, 2015, "Illuminating search
 * spaces by mapping elites", arXiv:1504.04909). Also the "no MI reward" ablation of MIQD.
 *
 * @tparam T scalar type of batches and rewards.
 *
 * @code{.cpp}
 * miqd::intrinsic::None<float> none;
 * Eigen::MatrixXf bonus(1, batch.size());
 * none.rewards(batch, targets, bonus);   // all zeros
 * @endcode
 */
template <class T = Scalar>
class None {
 public:
  /// Scalar type of batches and rewards.
  using scalar_type = T;
  /// The mini-batch type rewards() reads.
  using batch_type = rl::Batch<T>;
  /// Matrix type of targets and rewards.
  using matrix_type = MatrixX<T>;

  /**
   * @brief Writes zero for every transition.
   * @param batch the mini-batch (only its size is read).
   * @param targets ignored.
   * @param out 1 x batch.size(), set to zero.
   * @throws DimensionError when `out` has the wrong shape.
   */
  void rewards(const batch_type& batch, const Eigen::Ref<const matrix_type>& targets,
               Eigen::Ref<matrix_type> out) const {
    (void)targets;
    detail::check_out("intrinsic::None::rewards", static_cast<std::size_t>(out.rows()),
                      static_cast<std::size_t>(out.cols()), batch.size());
    out.setZero();
  }
};

}  // namespace miqd::intrinsic
