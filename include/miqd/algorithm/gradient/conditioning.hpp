/**
 * @file
 * @brief The Conditioning part of algorithm::GradientEmitter: what each stored transition
 * carries, what the critic is conditioned on, and what each offspring aims at. Models:
 * algorithm::Unconditioned (PGA-ME, QD-PG), algorithm::BatchTarget (MIQD: one fd* per
 * critic batch) and algorithm::TransitionTarget (DCG-ME: d' per transition).
 */
#pragma once

#include <algorithm>
#include <concepts>
#include <cstddef>
#include <span>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/env/task_facts.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace miqd::algorithm {

/**
 * @brief How a gradient emitter conditions its critic and its offspring.
 *
 * For `C& c`, `const C& cc`, `std::size_t f` (the environment's feature size, which is the
 * descriptor size), `rl::ReplayBufferLayout& layout`, `const rl::Batch<float>& batch`,
 * `Rng& rng` and `MatrixX<float>& d, targets`:
 *
 * @code{.cpp}
 * c.setup(f, layout);              // sizes the stored descriptors; checks the part's own settings
 * cc.conditioning_size(f)          // -> std::size_t: rows of d (0: a plain critic Q(s, u))
 * c.condition(batch, rng, d, targets);  // per critic step: the critic's d (rows x n or empty)
 *                                       // and the target descriptors the intrinsic reward and
 *                                       // the target values see (F x 1, F x n or empty)
 * @endcode
 *
 * and, with an archive `a` (archive::Archive), offspring columns and a result `r` of the
 * loop's evaluation (`r.valid`, `r.descriptor`, `r.transitions`):
 *
 * @code{.cpp}
 * c.offspring_targets(a, cells, rng, targets, first)  // d* of each PG child (F x n or 0 x n)
 * c.injection_target(a, rng, column, d)                // d' folded into an injected actor
 * c.record(column, r, buffer)                          // adds r's episode to the buffer;
 *                                                      // -> the per-step descriptors stored
 *                                                      //    (F x T), or nullptr
 * @endcode
 *
 * Semantics: randomness only from the `rng` given; `record` stores every step of a valid
 * episode.
 *
 * A part may say where the targets of condition() live, `static constexpr TargetSpace
 * target_space` (one that does not say gives descriptors of the archive's space): a
 * GradientEmitter refuses at compile time the parts that cannot use them (a reward that
 * reads targets under TargetSpace::none, archive teams looked up by normalised targets).
 */
template <class C>
concept Conditioning =
    requires(C& c, const C& cc, std::size_t f, rl::ReplayBufferLayout& layout,
             const rl::Batch<float>& batch, Rng& rng, MatrixX<float>& m) {
      c.setup(f, layout);
      { cc.conditioning_size(f) } -> std::convertible_to<std::size_t>;
      c.condition(batch, rng, m, m);
    };

/// @brief Where the target descriptors a Conditioning part gives live.
enum class TargetSpace {
  none,        ///< it gives none (a plain critic Q(s, u))
  descriptor,  ///< descriptors of the archive's space (MIQD's fd*)
  normalised,  ///< descriptors mapped to [-1, 1] over the descriptor box (DCG-ME's d')
};

/// @brief A StepDescriptor slot left empty: transitions store no per-step descriptor.
struct NoStepDescriptor {};

namespace detail {
// Adds `r`'s episode to `buffer` with `step` (F x T or 0 x T) and `episode` (F or empty).
template <class Result>
void add_to_buffer(const Result& r, const Eigen::Ref<const MatrixX<float>>& step,
                   const VectorX<float>& episode, rl::ReplayBuffer<float>& buffer) {
  buffer.add_episode(r.transitions, step, episode);
}

// Computes the per-step descriptors of `r`'s episode with `d` into `out` (F x T).
template <class D, class Result>
void per_step_descriptors(D& d, const Result& r, MatrixX<float>& out) {
  const auto& tr = r.transitions;
  out.resize(static_cast<Eigen::Index>(tr.feature_size), static_cast<Eigen::Index>(tr.steps));
  d.per_step(tr.features, tr.feature_size, r.descriptor,
             std::span<float>(out.data(), static_cast<std::size_t>(out.size())));
}
}  // namespace detail

/**
 * @brief A plain critic Q(s, u) and offspring that climb it (PGA-ME, both QD-PG critics).
 *
 * @tparam StepDescriptor what each transition stores besides (s, o, u, r, s', o', phi):
 *         NoStepDescriptor (PGA-ME, QD-PG's quality critic) or a descriptor::StepDescriptor
 *         such as descriptor::FragmentDescriptor, the continuous per-step descriptor fd_t
 *         QD-PG's novelty reward is scored on.
 */
template <class StepDescriptor = NoStepDescriptor>
class Unconditioned {
 public:
  /// No target descriptors.
  static constexpr TargetSpace target_space = TargetSpace::none;
  /// @param descriptor the per-step descriptor stored with each transition.
  explicit Unconditioned(StepDescriptor descriptor = StepDescriptor()) : descriptor_(std::move(descriptor)) {}

  /// Stores the per-step descriptor when there is one.
  void setup(std::size_t f, rl::ReplayBufferLayout& layout) {
    layout.fragment_descriptor_size = stores() ? f : 0;
  }
  /// 0: the critic takes no descriptor.
  [[nodiscard]] std::size_t conditioning_size(std::size_t) const noexcept { return 0; }
  /// No conditioning and no targets.
  void condition(const rl::Batch<float>&, Rng&, MatrixX<float>& d, MatrixX<float>& targets) const {
    d.resize(0, 0);
    targets.resize(0, 0);
  }
  /// No target descriptors: the children climb Q(s, u).
  template <class Archive>
  void offspring_targets(const Archive&, std::span<const std::size_t>, Rng&, MatrixX<float>& targets,
                         std::size_t) const {
    targets.resize(0, 0);
  }
  /// Nothing to fold: an injected actor is a plain team.
  template <class Archive>
  void injection_target(const Archive&, Rng&, std::size_t, VectorX<float>& d) const { d.resize(0); }
  /// Adds the episode, with its per-step descriptors when stored; returns those, or nullptr.
  template <class Result>
  const MatrixX<float>* record(std::size_t, const Result& r, rl::ReplayBuffer<float>& buffer) {
    if constexpr (stores()) {
      detail::per_step_descriptors(descriptor_, r, step_);
    } else {
      step_.resize(0, static_cast<Eigen::Index>(r.transitions.steps));
    }
    detail::add_to_buffer(r, step_, no_episode_, buffer);
    return stores() ? &step_ : nullptr;
  }
  /// The stored per-step descriptor.
  [[nodiscard]] const StepDescriptor& descriptor() const noexcept { return descriptor_; }

 private:
  static constexpr bool stores() { return !std::is_same_v<StepDescriptor, NoStepDescriptor>; }
  StepDescriptor descriptor_;
  MatrixX<float> step_;
  VectorX<float> no_episode_;
};

/// @brief How BatchTarget draws each PG offspring's target descriptor fd* (the paper:
/// "randomly").
enum class TargetDescriptor {
  archive_elite,  ///< the descriptor of an elite drawn uniformly from the archive
  uniform_box,    ///< uniform in the descriptor box (the archive's; [0, 1]^F for the shipped tasks)
};

/**
 * @brief MIQD's conditioning (paper section 4): each transition stores a per-step
 * descriptor d_t; each critic step conditions the whole batch on one target descriptor
 * fd*, the d_t of a uniformly chosen transition of the batch (so that targets follow the
 * behaviours that occur); each PG offspring climbs towards its own fd* (`TargetDescriptor`).
 *
 * The paper does not say whether fd* is drawn per critic batch or per transition. With
 * `groups` G > 1 the batch is split into G runs of consecutive transitions (sizes
 * differing by at most one), each conditioned on its own fd*, the d_t of a transition drawn
 * uniformly among the run's own; `targets` is then the per-transition F x n matrix (equal
 * columns within a run), and ArchiveTargets takes each run's N_K(fd*) for that run. G = 1
 * (the default) is one fd* per batch; G = batch size conditions every transition on its
 * own d_t.
 *
 * @tparam StepDescriptor a descriptor::StepDescriptor: descriptor::FragmentDescriptor (the
 *         paper, eqs. 6-7) or descriptor::EpisodeDescriptor (the full-episode ablation).
 */
template <descriptor::StepDescriptor StepDescriptor>
class BatchTarget {
 public:
  /// fd* is a descriptor of the archive's space.
  static constexpr TargetSpace target_space = TargetSpace::descriptor;
  /**
   * @param descriptor the per-step descriptor. @param target how an offspring's fd* is drawn.
   * @param groups G, the number of fd* per critic batch (1: one per batch).
   * @throws ConfigError when groups is 0.
   */
  explicit BatchTarget(StepDescriptor descriptor = StepDescriptor(),
                       TargetDescriptor target = TargetDescriptor::archive_elite, std::size_t groups = 1)
      : descriptor_(std::move(descriptor)), target_(target), groups_(groups) {
    if (groups_ == 0) throw ConfigError("BatchTarget: groups (MiqdEmitterParams::target_groups, fd* per critic batch) must be at least 1");
  }

  /// The descriptor box TargetDescriptor::uniform_box draws in (the emitter gives the
  /// archive's before setup(); unset: [0, 1]^F). @param box the box.
  void use_box(const env::DescriptorBox& box) { box_ = box; }
  /// Stores d_t (F per step).
  void setup(std::size_t f, rl::ReplayBufferLayout& layout) { layout.fragment_descriptor_size = f; }
  /// F: Q(s, u, fd*).
  [[nodiscard]] std::size_t conditioning_size(std::size_t f) const noexcept { return f; }
  /// Draws fd* from the batch's d_t: `targets` = fd* (F x 1) and `d` = fd* on every
  /// column; with G > 1 groups, one fd* per run and `targets` = `d` (F x n).
  void condition(const rl::Batch<float>& batch, Rng& rng, MatrixX<float>& d, MatrixX<float>& targets) const {
    const auto n = static_cast<Eigen::Index>(batch.size());
    if (groups_ == 1) {
      const auto pick = static_cast<Eigen::Index>(rng.uniform_int(static_cast<std::uint64_t>(batch.size())));
      targets = batch.fragment_descriptors.col(pick);
      d = targets.col(0).replicate(1, n);
      return;
    }
    const auto g = static_cast<Eigen::Index>(std::min<std::size_t>(groups_, batch.size()));
    d.resize(batch.fragment_descriptors.rows(), n);
    for (Eigen::Index k = 0; k < g; ++k) {
      const Eigen::Index lo = n * k / g, hi = n * (k + 1) / g;
      const auto pick = lo + static_cast<Eigen::Index>(rng.uniform_int(static_cast<std::uint64_t>(hi - lo)));
      d.middleCols(lo, hi - lo) = batch.fragment_descriptors.col(pick).replicate(1, hi - lo);
    }
    targets = d;
  }
  /// One fd* per child: an archive elite's descriptor, or uniform in the box.
  template <class Archive>
  void offspring_targets(const Archive& archive, std::span<const std::size_t> cells, Rng& rng,
                         MatrixX<float>& targets, std::size_t) const {
    const auto F = static_cast<Eigen::Index>(archive.descriptor_size());
    targets.resize(F, static_cast<Eigen::Index>(cells.size()));
    for (Eigen::Index c = 0; c < targets.cols(); ++c) {
      if (target_ == TargetDescriptor::archive_elite) {
        const auto other = archive.sample(rng, 1)[0];
        targets.col(c) = ConstVectorMap<float>(archive.descriptor(other).data(), F);
      } else {
        for (Eigen::Index f = 0; f < F; ++f) targets(f, c) = uniform_in_box(f, rng);
      }
    }
  }
  /// d of an injected conditioned actor (ActorTargets over this part): drawn as an
  /// offspring's fd* is (an elite's descriptor, or uniform in the box).
  template <class Archive>
  void injection_target(const Archive& archive, Rng& rng, std::size_t, VectorX<float>& d) const {
    const auto F = static_cast<Eigen::Index>(archive.descriptor_size());
    if (target_ == TargetDescriptor::archive_elite) {
      d = ConstVectorMap<float>(archive.descriptor(archive.sample(rng, 1)[0]).data(), F);
    } else {
      d.resize(F);
      for (Eigen::Index f = 0; f < F; ++f) d(f) = uniform_in_box(f, rng);
    }
  }
  /// Adds the episode with its per-step descriptors; returns them.
  template <class Result>
  const MatrixX<float>* record(std::size_t, const Result& r, rl::ReplayBuffer<float>& buffer) {
    detail::per_step_descriptors(descriptor_, r, step_);
    detail::add_to_buffer(r, step_, no_episode_, buffer);
    return &step_;
  }
  /// The per-step descriptor.
  [[nodiscard]] const StepDescriptor& descriptor() const noexcept { return descriptor_; }
  /// How an offspring's fd* is drawn.
  [[nodiscard]] TargetDescriptor target() const noexcept { return target_; }
  /// G, the number of fd* per critic batch.
  [[nodiscard]] std::size_t groups() const noexcept { return groups_; }

 private:
  // A uniform draw of dimension f of the box ([0, 1] where none was given).
  float uniform_in_box(Eigen::Index f, Rng& rng) const {
    const auto k = static_cast<std::size_t>(f);
    if (k >= box_.lower.size()) return static_cast<float>(rng.uniform());
    return static_cast<float>(box_.lower[k] + (box_.upper[k] - box_.lower[k]) * rng.uniform());
  }

  StepDescriptor descriptor_;
  TargetDescriptor target_;
  env::DescriptorBox box_{};
  std::size_t groups_ = 1;
  MatrixX<float> step_;
  VectorX<float> no_episode_;
};

/**
 * @brief DCG-ME's conditioning (Faldor et al., 2023): every transition stores its episode's
 * observed descriptor d and a target d' (the parent's descriptor for a PG offspring, the
 * descriptor folded into an injected actor, the episode's own d for any other offspring),
 * both normalised to [-1, 1] over the descriptor box; the critic is conditioned on each
 * transition's d', Q(s, u | d'), and a PG child climbs towards its parent's descriptor.
 */
class TransitionTarget {
 public:
  /// d' is normalised to [-1, 1] over the descriptor box.
  static constexpr TargetSpace target_space = TargetSpace::normalised;
  /**
   * @param lower lower corner of the descriptor box, mapped to -1 (empty: the archive's box,
   *        which the emitter gives with use_box(); 0 everywhere without one).
   * @param upper upper corner, mapped to +1 (empty: the archive's, or 1 everywhere).
   */
  explicit TransitionTarget(std::vector<double> lower = {}, std::vector<double> upper = {})
      : lower_(std::move(lower)), upper_(std::move(upper)) {}

  /// The box to normalise over where none was given (the emitter passes the archive's
  /// before setup()). @param box the box.
  void use_box(const env::DescriptorBox& box) {
    if (lower_.empty() && upper_.empty()) {
      lower_ = box.lower;
      upper_ = box.upper;
    }
  }

  /// Stores d' per step and d per episode (F each); checks the box.
  void setup(std::size_t f, rl::ReplayBufferLayout& layout) {
    if (lower_.empty()) lower_.assign(f, 0.0);
    if (upper_.empty()) upper_.assign(f, 1.0);
    if (lower_.size() != f || upper_.size() != f) {
      throw ConfigError("TransitionTarget: descriptor_lower and descriptor_upper need " +
                        std::to_string(f) + " values each");
    }
    for (std::size_t k = 0; k < f; ++k) {
      if (!(upper_[k] > lower_[k])) {
        throw ConfigError("TransitionTarget: descriptor box dimension " + std::to_string(k) + " is empty");
      }
    }
    layout.fragment_descriptor_size = f;
    layout.episode_descriptor_size = f;
  }
  /// F: Q(s, u | d').
  [[nodiscard]] std::size_t conditioning_size(std::size_t f) const noexcept { return f; }
  /// `d` = `targets` = the batch's d' (F x n); no randomness.
  void condition(const rl::Batch<float>& batch, Rng&, MatrixX<float>& d, MatrixX<float>& targets) const {
    d = batch.fragment_descriptors;
    targets = batch.fragment_descriptors;
  }
  /// Each child's d* is its parent's normalised descriptor, remembered for its column.
  template <class Archive>
  void offspring_targets(const Archive& archive, std::span<const std::size_t> cells, Rng&,
                         MatrixX<float>& targets, std::size_t first) {
    targets.resize(static_cast<Eigen::Index>(archive.descriptor_size()),
                   static_cast<Eigen::Index>(cells.size()));
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const auto col = static_cast<Eigen::Index>(c);
      normalise(archive.descriptor(cells[c]), targets.col(col));
      by_column_[first + c] = targets.col(col);
    }
  }
  /// d' of an injected actor: an elite's normalised descriptor, drawn uniformly.
  template <class Archive>
  void injection_target(const Archive& archive, Rng& rng, std::size_t column, VectorX<float>& d) {
    d.resize(static_cast<Eigen::Index>(archive.descriptor_size()));
    normalise(archive.descriptor(archive.sample(rng, 1)[0]), d);
    by_column_[column] = d;
  }
  /// Adds the episode with its normalised d and its column's target d' (d for an offspring
  /// this part did not target). Returns nullptr: no per-step descriptor is stored.
  template <class Result>
  const MatrixX<float>* record(std::size_t column, const Result& r, rl::ReplayBuffer<float>& buffer) {
    const auto& tr = r.transitions;
    VectorX<float> d(static_cast<Eigen::Index>(tr.feature_size));
    normalise(r.descriptor, d);
    const auto it = by_column_.find(column);
    const VectorX<float>& target = it != by_column_.end() ? it->second : d;
    buffer.add_episode(tr, target.replicate(1, static_cast<Eigen::Index>(tr.steps)), d);
    return nullptr;
  }
  /// Forgets the targets of the last batch's columns (called before each emit and after
  /// each observe).
  void clear() { by_column_.clear(); }

  /// Maps a descriptor of the box to [-1, 1] (after setup()).
  template <class Out>
  void normalise(std::span<const float> d, Out&& out) const {
    for (std::size_t k = 0; k < d.size(); ++k) {
      out(static_cast<Eigen::Index>(k)) =
          static_cast<float>(2.0 * (d[k] - lower_[k]) / (upper_[k] - lower_[k]) - 1.0);
    }
  }

 private:
  std::vector<double> lower_, upper_;
  std::unordered_map<std::size_t, VectorX<float>> by_column_;
};

}  // namespace miqd::algorithm
