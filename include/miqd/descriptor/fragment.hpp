/**
 * @file
 * @brief Fragment descriptors (paper eqs. 6-7): a two-level centred moving average of the
 * per-step features, for every step of an episode.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/descriptor/episode.hpp>

namespace miqd::descriptor {

/**
 * @brief Parameters of the fragment descriptor.
 */
struct FragmentParams {
  /// Half window K: each average spans the 2K+1 steps [t-K, t+K]. The paper's fragments are
  /// 50 steps long (ablation study, section 5); the odd centred window closest to that is K = 25 (51 steps).
  std::size_t half_window = 25;
};

/**
 * @brief Computes the fragment descriptor fd_t of every step t of one episode.
 *
 * The paper (MIQD, section 4.1) defines, for an episode s_1..s_T and window half-width K,
 *
 *     d_t  = 1/(2K+1) sum_{u=t-K}^{t+K} phi(s_u)     (eq. 6)
 *     fd_t = 1/(2K+1) sum_{u=t-K}^{t+K} d_u          (eq. 7)
 *
 * which leaves the first and last K steps undefined (their windows reach outside the
 * episode). Here every window is **truncated at the episode's edges and averaged over the
 * steps it actually contains**: with W_t = [max(0, t-K), min(T-1, t+K)] (0-based),
 *
 *     m_t  = mean_{u in W_t} phi_u,      fd_t = mean_{u in W_t} m_u.
 *
 * In the interior (K <= t < T-K, and for fd_t 2K <= t < T-2K) this is exactly eqs. 6-7;
 * near the edges it is an average of real features rather than one diluted by missing
 * steps counted as zero, so fd_t stays in the features' range (e.g. [0,1] for contacts).
 * K = 0 gives fd_t = phi_t; K >= T-1 makes every m_t the episode descriptor (eq. 15).
 *
 * Cost O(T x F) whatever K: both levels are differences of double-precision prefix sums.
 *
 * @code{.cpp}
 * std::vector<float> fd(F * T);
 * miqd::descriptor::fragment_descriptors(phi, F, 25, fd);   // fd_t at fd[t*F .. t*F+F)
 * @endcode
 *
 * @param phi the per-step features, feature_size x T, one step's features contiguous.
 * @param feature_size features per step (F).
 * @param half_window K.
 * @param out receives F x T values in the same layout as phi.
 * @param workspace scratch reused across calls (resized as needed; its contents are not
 *        meaningful to the caller).
 * @throws miqd::DimensionError when F is 0, phi is not a whole number of steps, the
 *         episode is empty, or out.size() != phi.size().
 */
inline void fragment_descriptors(std::span<const float> phi, std::size_t feature_size,
                                 std::size_t half_window, std::span<float> out,
                                 std::vector<double>& workspace) {
  const std::size_t steps = detail::steps_of("fragment_descriptors", phi, feature_size);
  miqd::detail::check_size("fragment_descriptors: out", out.size(), phi.size());
  const std::size_t f = feature_size;
  // workspace = [prefix (T+1) x F | m T x F]; the prefix of m reuses the first block.
  workspace.resize((2 * steps + 1) * f);
  double* prefix = workspace.data();
  double* m = workspace.data() + (steps + 1) * f;
  const auto window = [&](std::size_t t, std::size_t& lo, std::size_t& hi) {
    lo = t >= half_window ? t - half_window : 0;
    hi = std::min(steps - 1, t + std::min(half_window, steps));
  };
  for (std::size_t k = 0; k < f; ++k) prefix[k] = 0.0;
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t k = 0; k < f; ++k) prefix[(t + 1) * f + k] = prefix[t * f + k] + phi[t * f + k];
  }
  for (std::size_t t = 0; t < steps; ++t) {
    std::size_t lo, hi;
    window(t, lo, hi);
    const double inv = 1.0 / static_cast<double>(hi - lo + 1);
    for (std::size_t k = 0; k < f; ++k) {
      m[t * f + k] = (prefix[(hi + 1) * f + k] - prefix[lo * f + k]) * inv;
    }
  }
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t k = 0; k < f; ++k) prefix[(t + 1) * f + k] = prefix[t * f + k] + m[t * f + k];
  }
  for (std::size_t t = 0; t < steps; ++t) {
    std::size_t lo, hi;
    window(t, lo, hi);
    const double inv = 1.0 / static_cast<double>(hi - lo + 1);
    for (std::size_t k = 0; k < f; ++k) {
      out[t * f + k] = static_cast<float>((prefix[(hi + 1) * f + k] - prefix[lo * f + k]) * inv);
    }
  }
}

/**
 * @brief As above, with a temporary workspace, returning the F x T fragment descriptors.
 * @param phi the per-step features, feature_size x T, step-major.
 * @param feature_size features per step.
 * @param half_window K.
 * @return fd_t for every step, step-major.
 */
[[nodiscard]] inline std::vector<float> fragment_descriptors(std::span<const float> phi,
                                                             std::size_t feature_size,
                                                             std::size_t half_window) {
  std::vector<float> out(phi.size());
  std::vector<double> workspace;
  fragment_descriptors(phi, feature_size, half_window, out, workspace);
  return out;
}

/**
 * @brief The fragment descriptor (paper eqs. 6-7) as a reusable component: holds K and a
 * workspace, so computing the descriptors of many episodes allocates nothing after the first.
 *
 * @code{.cpp}
 * miqd::descriptor::FragmentDescriptor fragments({.half_window = 25});
 * fragments.compute(phi, F, fd);   // see fragment_descriptors() for the definition
 * @endcode
 *
 * Not thread-safe (the workspace is shared between calls): give each worker its own copy.
 * Models descriptor::StepDescriptor.
 */
class FragmentDescriptor {
 public:
  /// @param params the half window K.
  explicit FragmentDescriptor(FragmentParams params = {}) : params_(params) {}

  /// The parameters.
  [[nodiscard]] const FragmentParams& params() const noexcept { return params_; }

  /**
   * @brief fd_t for every step; see fragment_descriptors().
   * @param phi the per-step features, feature_size x T, step-major.
   * @param feature_size features per step.
   * @param out receives F x T values.
   */
  void compute(std::span<const float> phi, std::size_t feature_size, std::span<float> out) {
    fragment_descriptors(phi, feature_size, params_.half_window, out, workspace_);
  }

  /**
   * @brief As compute(), modelling descriptor::StepDescriptor (the critic conditioning of
   * MIQD's gradient emitter).
   * @param phi the per-step features, F x T, step-major.
   * @param feature_size F.
   * @param episode the episode descriptor (unused: fragments come from phi alone; its size
   *        must still be F).
   * @param out receives F x T values.
   * @throws miqd::DimensionError on a size mismatch.
   */
  void per_step(std::span<const float> phi, std::size_t feature_size,
                std::span<const float> episode, std::span<float> out) {
    // Not read, but held to the concept's sizes like every other StepDescriptor.
    miqd::detail::check_size("FragmentDescriptor::per_step: episode", episode.size(), feature_size);
    compute(phi, feature_size, out);
  }

 private:
  FragmentParams params_;
  std::vector<double> workspace_;
};

}  // namespace miqd::descriptor
