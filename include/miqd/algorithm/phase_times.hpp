// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief algorithm::PhaseTimes: where an iteration's wall-clock time went (evaluation,
 * critic steps, target values, MINE, policy-gradient offspring, CEM, archive, ...), and
 * algorithm::PhaseTimer, the scope that adds to it.
 */
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <string_view>

namespace miqd::algorithm {

/**
 * @brief The phases of one QD iteration whose times QdLoop reports
 * (IterationStats::phases, and miqd-run's `time_*` columns of metrics.csv).
 *
 * Each is wall-clock time measured on the loop's thread around the work of that phase,
 * which may itself run on the loop's pool. The one exception is `intrinsic`: a
 * trainable intrinsic reward (MINE) takes its step beside the critic's heads, as one more
 * task of the critic's parallel loop, and its time is measured inside that task; on a
 * pool of two or more threads it therefore overlaps `critic`, and the phases of an
 * iteration may sum to more than its wall time.
 */
enum class Phase : std::size_t {
  evaluation,       ///< the batch's episodes (QdLoop::step(); 0 for ask/tell users)
  sampling,         ///< drawing training batches from the replay buffers
  targets,          ///< the critic's conditioning, the candidates and the TD targets (V(s'))
  critic,           ///< the twin critic's Adam steps (with MINE beside them, see above)
  intrinsic,        ///< the intrinsic reward: its training steps and its r' forwards
  actor,            ///< the greedy actors' steps (TD3 actor; DCG-ME's conditioned actor)
  policy_gradient,  ///< policy-gradient offspring and injected actors (emit)
  genetic,          ///< genetic offspring (Iso+LineDD or Gaussian mutation)
  cem,              ///< the team CEM: sampling offspring and refitting the distribution
  replay,           ///< storing the batch's transitions (and descriptors) in the buffers
  archive,          ///< inserting the batch into the archive and computing its metrics
};

/// Number of Phase values.
inline constexpr std::size_t num_phases = 11;

/// The phases' names, in Phase order (miqd-run's metrics.csv columns are `time_<name>`).
inline constexpr std::array<std::string_view, num_phases> phase_names = {
    "evaluation", "sampling", "targets", "critic",  "intrinsic", "actor",
    "policy_gradient", "genetic", "cem", "replay", "archive"};

/// @brief Seconds spent in each Phase of one iteration.
struct PhaseTimes {
  std::array<double, num_phases> seconds{};  ///< indexed by Phase

  /// Seconds of phase `p`. @param p the phase.
  [[nodiscard]] double& operator[](Phase p) noexcept { return seconds[static_cast<std::size_t>(p)]; }
  /// Seconds of phase `p`. @param p the phase.
  [[nodiscard]] double operator[](Phase p) const noexcept { return seconds[static_cast<std::size_t>(p)]; }
  /// Adds another set of times phase by phase. @param o the times to add.
  PhaseTimes& operator+=(const PhaseTimes& o) noexcept {
    for (std::size_t i = 0; i < num_phases; ++i) seconds[i] += o.seconds[i];
    return *this;
  }
};

/**
 * @brief Adds the wall-clock time of its scope to one phase of a PhaseTimes (nothing when
 * the PhaseTimes is null, e.g. an emitter driven outside a QdLoop).
 *
 * @code{.cpp}
 * { miqd::algorithm::PhaseTimer t(ctx.phases, miqd::algorithm::Phase::critic); critic.update(...); }
 * @endcode
 */
class PhaseTimer {
 public:
  using clock = std::chrono::steady_clock;  ///< monotonic, so times never run backwards

  /// @param times where to add (may be null). @param phase the phase timed.
  PhaseTimer(PhaseTimes* times, Phase phase) noexcept
      : target_(times != nullptr ? &(*times)[phase] : nullptr), start_(clock::now()) {}
  /// @param seconds where to add. Used for a time measured on another thread and added
  /// to a PhaseTimes afterwards, so that no two threads write one PhaseTimes.
  explicit PhaseTimer(double& seconds) noexcept : target_(&seconds), start_(clock::now()) {}
  ~PhaseTimer() { stop(); }
  /// Adds the time so far and stops (the destructor then adds nothing).
  void stop() noexcept {
    if (target_ != nullptr) *target_ += std::chrono::duration<double>(clock::now() - start_).count();
    target_ = nullptr;
  }
  PhaseTimer(const PhaseTimer&) = delete;
  PhaseTimer& operator=(const PhaseTimer&) = delete;

 private:
  double* target_;
  clock::time_point start_;
};

}  // namespace miqd::algorithm
