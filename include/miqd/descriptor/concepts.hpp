/**
 * @file
 * @brief The StepDescriptor concept: what conditions a critic at every step of an episode.
 *
 * Cheap to include: no Eigen, only the standard library.
 */
#pragma once

#include <cstddef>
#include <span>

namespace miqd::descriptor {

/**
 * @brief Maps an episode's per-step features to one conditioning descriptor per step.
 *
 * A descriptor-conditioned critic Q(s, u, d) is trained on transitions that each carry a
 * descriptor d_t; this part says which. For `D& d`, `std::span<const float> phi` (the
 * episode's features phi(s_1) .. phi(s_T), one step's F features contiguous),
 * `std::size_t F`, `std::span<const float> episode` (the episode descriptor, eq. 15: the
 * mean of phi) and `std::span<float> out` (F x T, laid out as phi):
 *
 * @code{.cpp}
 * d.per_step(phi, F, episode, out)   // writes d_t for every step t
 * @endcode
 *
 * Semantics: `out` depends only on phi and episode (d may keep scratch memory); a size
 * mismatch is a miqd::DimensionError. Models: descriptor::FragmentDescriptor (MIQD, eqs.
 * 6-7) and descriptor::EpisodeDescriptor (every step gets the episode descriptor: MIQD's
 * full-episode ablation, and what DCG-ME conditions on).
 */
template <class D>
concept StepDescriptor = requires(D& d, std::span<const float> phi, std::size_t f,
                                  std::span<const float> episode, std::span<float> out) {
  d.per_step(phi, f, episode, out);
};

}  // namespace miqd::descriptor
