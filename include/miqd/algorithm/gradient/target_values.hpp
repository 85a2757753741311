/**
 * @file
 * @brief The Target values part of algorithm::GradientEmitter: whose actions give V(s') in
 * the critic's TD target, and what actor (if any) is trained and injected beside the PG
 * offspring. Models: algorithm::ActorTargets (a greedy team actor, plain for PGA-ME and
 * QD-PG, descriptor-conditioned for DCG-ME) and algorithm::ArchiveTargets (archive teams:
 * MIQD's N_K nearest fd*, eq. 13, or N-hat random ones, eq. 12).
 */
#pragma once

#include <algorithm>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <miqd/algorithm/apportion.hpp>
#include <miqd/algorithm/candidate_teams.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/conditioned_actor.hpp>
#include <miqd/rl/greedy_actor.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::algorithm {

/**
 * @brief Whose actions bootstrap a gradient emitter's TD target.
 *
 * For `V& v`, `const V& cv`, a team layout `l`, `std::size_t c` (the critic's conditioning
 * size), `Rng& rng`, `rl::TwinCritic<float>& critic`, `const rl::Batch<float>& b`,
 * conditioning `d`, the step's target descriptors `t` (see algorithm::Conditioning), an
 * output `MatrixX<float>& y` and `parallel::ThreadPool& pool`:
 *
 * @code{.cpp}
 * v.setup(l, c, rng);                    // its networks (after the critic's weights)
 * v.begin_prepare();                     // before a round of critic steps
 * v.choose(archive, t, rng);             // per step, before next_values (archive teams)
 * v.next_values(critic, b, d, rng, y, pool)   // V(s'), as rl::TargetValueProvider
 * cv.critic_update()                     // -> rl::AfterUpdate of the critic's targets this step
 * v.after_critic_step(critic, b, d)      // -> 1 when an actor step was taken, else 0
 * cv.injected(count)                     // -> how many of `count` offspring it injects
 * v.inject(conditioning, archive, rng, column, out)  // writes one injected team
 * @endcode
 *
 * `ready(archive)` says whether targets can be formed (archive teams need elites); `save`
 * and `load` checkpoint a learned actor. Randomness only from the `rng` given.
 */
template <class V>
concept TargetValues =
    requires(V& v, const V& cv, const nn::TeamLayout& l, std::size_t c, Rng& rng) {
      v.setup(l, c, rng);
      v.begin_prepare();
      { cv.critic_update() } -> std::convertible_to<rl::AfterUpdate>;
      { cv.injected(c) } -> std::convertible_to<std::size_t>;
    };

/// @brief How many of its offspring an emitter with an actor replaces by that actor.
enum class Injection {
  none,            ///< none
  one_per_batch,   ///< one, the last column (PGA-ME's greedy actor)
  share,           ///< a fraction of the emitter's offspring, apportioned (DCG-ME)
};

/// @brief Hyper-parameters of algorithm::ActorTargets (defaults: TD3 / PGA-ME as QDax ships it).
struct ActorTargetsParams {
  rl::GreedyActorParams actor{};            ///< the actor (lr 3e-4, tau 0.005)
  rl::TargetSmoothingParams smoothing{};    ///< target policy smoothing (0.2, clipped to 0.5)
  std::size_t policy_delay = 2;             ///< one actor step every `policy_delay` critic steps
  /// Soft-update the target critic after every critic step (QDax PGA-ME) rather than only
  /// with the delayed actor step (the TD3 paper).
  bool critic_target_every_step = true;
  Injection injection = Injection::one_per_batch;  ///< how many offspring are the actor
  double injection_share = 0.5;             ///< the fraction, for Injection::share (DCG-ME: 64 of 128)
};

/**
 * @brief TD3's target values from a greedy team actor trained beside the critic (MATD3),
 * and that actor injected as offspring.
 *
 * V(s') = min_j Q'_j(s', clip(pi'(o') + clip(eps, +-c), -1, 1)) with the target actor pi'
 * (rl::TargetActorValues); every `policy_delay` critic steps each agent's actor climbs
 * Q_1(s, pi(o)) (rl::GreedyTeamActor) and the target actors follow by Polyak averaging.
 * With a conditioned critic (conditioning size c > 0) the actor is descriptor-conditioned,
 * pi_a(o_a | d') (DCG-ME): it reads [o_a; d'] with d' the step's conditioning, and an
 * injected offspring is the actor with a d' from the Conditioning part folded into its
 * first layer (rl::fold_descriptor), a team of the archive's shape.
 */
class ActorTargets {
 public:
  /// @param params actor, smoothing, delay and injection.
  explicit ActorTargets(ActorTargetsParams params = {}) : p_(std::move(params)) {
    if (p_.policy_delay == 0) throw ConfigError("ActorTargets: policy_delay must be positive");
    if (!(p_.injection_share >= 0.0 && p_.injection_share <= 1.0)) {
      throw ConfigError("ActorTargets: injection_share must be in [0, 1], got " +
                        std::to_string(p_.injection_share));
    }
  }

  /// The parameters.
  [[nodiscard]] const ActorTargetsParams& params() const noexcept { return p_; }

  /// Builds the actor (conditioned on c values when c > 0) from `rng`.
  void setup(const nn::TeamLayout& layout, std::size_t c, Rng& rng) {
    plain_ = std::make_unique<nn::TeamLayout>(layout);
    conditioned_ = std::make_unique<nn::TeamLayout>(c > 0 ? rl::conditioned_layout(layout, c) : layout);
    c_ = c;
    actor_ = std::make_unique<rl::GreedyTeamActor<float>>(*conditioned_, p_.actor, rng);
    values_ = std::make_unique<rl::TargetActorValues<float>>(*conditioned_, actor_->target_parameters(),
                                                             p_.smoothing);
  }
  /// Views the target actor's current storage (it may move on load()).
  void begin_prepare() { values_->rebind(actor_->target_parameters()); }
  /// Always ready.
  template <class Archive>
  [[nodiscard]] bool ready(const Archive&) const noexcept { return true; }
  /// Nothing to choose: the target actor gives the action.
  template <class Archive>
  void choose(const Archive&, const MatrixX<float>&, Rng&) {}

  /// V(s') at the smoothed target actor's action (conditioned inputs [o'; d'] when c > 0).
  void next_values(rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                   const Eigen::Ref<const MatrixX<float>>& d, Rng& rng, Eigen::Ref<MatrixX<float>> v) {
    values_->next_values(critic, actor_batch(batch, d), d, rng, v);
  }
  /// As next_values(critic, batch, d, rng, v), the target actors, the noise draws and the
  /// target heads as tasks on `pool`.
  void next_values(rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                   const Eigen::Ref<const MatrixX<float>>& d, Rng& rng, Eigen::Ref<MatrixX<float>> v,
                   parallel::ThreadPool& pool) {
    values_->next_values(critic, actor_batch(batch, d), d, rng, v, pool);
  }
  /// The target critic follows every step, or with the actor steps only.
  [[nodiscard]] rl::AfterUpdate critic_update() const noexcept {
    return p_.critic_target_every_step || actor_turn(steps_) ? rl::AfterUpdate::soft_update_targets
                                                             : rl::AfterUpdate::nothing;
  }
  /**
   * @brief The delayed actor step after critic step number `steps()` (then counted): every
   * agent's actor climbs Q_1 on the batch `next_values()` last saw; the target actors follow.
   * With a pool, Q_1's forward and action gradient run as two tasks on the two halves of
   * the batch (rl::GreedyTeamActor::update; the same result without one).
   * @return the batch mean of Q_1 before the step in `q`; 1 when a step was taken.
   */
  std::size_t after_critic_step(const rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                                const Eigen::Ref<const MatrixX<float>>& d, double& q,
                                parallel::ThreadPool* pool = nullptr) {
    const bool turn = actor_turn(steps_);
    ++steps_;
    if (!turn) return 0;
    if (c_ > 0) {
      q = actor_->update(critic, conditioned_batch_, d, pool);
    } else {
      q = actor_->update(critic, batch, MatrixX<float>(), pool);
    }
    actor_->soft_update_target();
    return 1;
  }
  /// How many of `count` offspring are the actor.
  [[nodiscard]] std::size_t injected(std::size_t count) const {
    switch (p_.injection) {
      case Injection::none: return 0;
      case Injection::one_per_batch: return count > 0 ? 1 : 0;
      case Injection::share: {
        const double parts[2] = {1.0 - p_.injection_share, p_.injection_share};
        return apportion(count, parts)[1];
      }
    }
    return 0;
  }
  /// Writes the actor into `out` (a team of the archive's shape), with the Conditioning
  /// part's injection target folded in when the actor is conditioned.
  template <class C, class Archive>
  void inject(C& conditioning, const Archive& archive, Rng& rng, std::size_t column, std::span<float> out) {
    if (c_ == 0) {
      const auto actor = actor_->parameters();
      std::copy(actor.begin(), actor.end(), out.begin());
      return;
    }
    VectorX<float> d;
    conditioning.injection_target(archive, rng, column, d);
    rl::fold_descriptor<float>(*plain_, *conditioned_, actor_->parameters(),
                               std::span<const float>(d.data(), static_cast<std::size_t>(d.size())), out);
  }

  /// The actor (after setup()).
  [[nodiscard]] const rl::GreedyTeamActor<float>& actor() const { return *actor_; }
  /// The actor's layout: the archive's, or conditioned on the descriptor.
  [[nodiscard]] const nn::TeamLayout& actor_layout() const { return *conditioned_; }
  /// Critic steps counted so far (the delay's clock).
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }

  /// Writes the actor and the step counter.
  void save(std::ostream& os) const {
    actor_->save(os);
    io::RecordWriter w("algorithm.actor_targets", 1);
    w.put<std::uint64_t>(steps_);
    w.write(os);
  }
  /// Restores what save() wrote. @throws miqd::FormatError on a truncated or foreign stream.
  void load(std::istream& is) {
    actor_->load(is);
    io::RecordReader r = io::read_record(is, "algorithm.actor_targets", 1);
    const auto steps = r.get<std::uint64_t>();
    r.expect_end();
    steps_ = steps;
  }

 private:
  [[nodiscard]] bool actor_turn(std::uint64_t step) const noexcept { return ((step + 1) % p_.policy_delay) == 0; }
  // The batch the actor reads: the batch itself, or with observations conditioned on d.
  const rl::Batch<float>& actor_batch(const rl::Batch<float>& batch, const Eigen::Ref<const MatrixX<float>>& d) {
    if (c_ == 0) return batch;
    conditioned_batch_.states = batch.states;
    conditioned_batch_.actions = batch.actions;
    conditioned_batch_.dones = batch.dones;
    conditioned_batch_.next_states = batch.next_states;
    conditioned_batch_.slots = batch.slots;
    rl::conditioned_inputs<float>(*plain_, batch.observations, d, conditioned_batch_.observations);
    rl::conditioned_inputs<float>(*plain_, batch.next_observations, d, conditioned_batch_.next_observations);
    return conditioned_batch_;
  }

  ActorTargetsParams p_;
  std::unique_ptr<nn::TeamLayout> plain_, conditioned_;
  std::size_t c_ = 0;
  std::unique_ptr<rl::GreedyTeamActor<float>> actor_;
  std::unique_ptr<rl::TargetActorValues<float>> values_;  // views actor_'s target parameters
  rl::Batch<float> conditioned_batch_;
  std::uint64_t steps_ = 0;
};

/**
 * @brief MIQD's population-based target values (paper eqs. 12-13): V(s') = max over the
 * teams `Candidates` picks for the step's fd* of min_j Q'_j(s', pi_i(o'), fd*), with MATD3
 * smoothing of their actions (rl::TeamSetMaxValues). No actor is trained or injected.
 *
 * @tparam Candidates an algorithm::CandidateTeams: NearestArchiveTeams (the N_K elites
 *         nearest fd*, eq. 13) or RandomArchiveTeams (N-hat uniform elites, eq. 12).
 */
template <class Candidates = NearestArchiveTeams>
class ArchiveTargets {
 public:
  /// Teams are looked up by the step's target descriptors (a GradientEmitter refuses a
  /// Conditioning part whose targets are not descriptors of the archive's space).
  static constexpr bool needs_descriptor_targets = true;
  /// @param candidates which teams. @param smoothing the smoothing of their actions.
  explicit ArchiveTargets(Candidates candidates = Candidates(), rl::TargetSmoothingParams smoothing = {})
      : candidates_(std::move(candidates)), smoothing_(smoothing) {}

  /// Builds the max over teams (no weights: nothing drawn from `rng`).
  void setup(const nn::TeamLayout& layout, std::size_t, Rng&) {
    values_ = std::make_unique<rl::TeamSetMaxValues<float>>(layout, smoothing_);
  }
  /// Nothing to do.
  void begin_prepare() noexcept {}
  /// Targets need at least one elite.
  template <class Archive>
  [[nodiscard]] bool ready(const Archive& archive) const { return !archive.empty(); }
  /**
   * @brief The step's candidate teams for the target descriptor: `targets` F x 1 (one fd*
   * for the batch), or F x n (one per transition), whose runs of equal consecutive columns
   * each get the candidates of their fd* (BatchTarget with groups).
   * @param archive the elites. @param targets fd*. @param rng a random choice's stream.
   */
  template <class Archive>
  void choose(const Archive& archive, const MatrixX<float>& targets, Rng& rng) {
    runs_.clear();
    if (targets.cols() == 1) {
      values_->set_teams(teams_of(archive, targets.col(0), rng));
      return;
    }
    for (Eigen::Index lo = 0; lo < targets.cols();) {
      Eigen::Index hi = lo + 1;
      while (hi < targets.cols() && targets.col(hi) == targets.col(lo)) ++hi;
      runs_.push_back({lo, hi, teams_of(archive, targets.col(lo), rng)});
      lo = hi;
    }
  }
  /// The cells whose teams bootstrap the target for `fd` (by default N_K(fd)).
  template <class Archive>
  [[nodiscard]] std::vector<std::size_t> cells(const Archive& archive, const Eigen::Ref<const VectorX<float>>& fd,
                                               Rng& rng) {
    static_assert(CandidateTeams<Candidates, Archive>,
                  "ArchiveTargets: Candidates must model miqd::algorithm::CandidateTeams "
                  "(include/miqd/algorithm/candidate_teams.hpp)");
    return candidates_.cells(archive, std::span<const float>(fd.data(), static_cast<std::size_t>(fd.size())), rng);
  }
  /// V(s'): the max over the chosen teams (each run's own, run after run, with per-run targets).
  void next_values(rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                   const Eigen::Ref<const MatrixX<float>>& d, Rng& rng, Eigen::Ref<MatrixX<float>> v) {
    next_values_impl(critic, batch, d, rng, v, nullptr);
  }
  /// As next_values(critic, batch, d, rng, v), the candidates' actors, the noise draws and
  /// the target heads as tasks on `pool`.
  void next_values(rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                   const Eigen::Ref<const MatrixX<float>>& d, Rng& rng, Eigen::Ref<MatrixX<float>> v,
                   parallel::ThreadPool& pool) {
    next_values_impl(critic, batch, d, rng, v, &pool);
  }
  /// The target critic follows every step.
  [[nodiscard]] rl::AfterUpdate critic_update() const noexcept {
    return rl::AfterUpdate::soft_update_targets;
  }
  /// No actor step.
  std::size_t after_critic_step(const rl::TwinCritic<float>&, const rl::Batch<float>&,
                                const Eigen::Ref<const MatrixX<float>>&, double&,
                                parallel::ThreadPool* = nullptr) noexcept {
    return 0;
  }
  /// Injects nothing.
  [[nodiscard]] std::size_t injected(std::size_t) const noexcept { return 0; }
  /// Never called (injected() is 0).
  template <class C, class Archive>
  void inject(C&, const Archive&, Rng&, std::size_t, std::span<float>) {}

  /// The candidate-teams part.
  [[nodiscard]] const Candidates& candidates() const noexcept { return candidates_; }
  /// The candidate teams of the last choose() (views into the archive; with runs, those
  /// of the last run once next_values() has run).
  [[nodiscard]] std::span<const std::span<const float>> candidate_teams() const { return values_->teams(); }

 private:
  // A run of consecutive transitions [lo, hi) sharing one fd*, and its candidate teams.
  struct Run {
    Eigen::Index lo = 0, hi = 0;
    std::vector<std::span<const float>> teams;
  };

  template <class Archive>
  std::vector<std::span<const float>> teams_of(const Archive& archive, const Eigen::Ref<const VectorX<float>>& fd,
                                               Rng& rng) {
    std::vector<std::span<const float>> teams;
    for (auto c : cells(archive, fd, rng)) teams.push_back(archive.solution(c));
    return teams;
  }

  void next_values_impl(rl::TwinCritic<float>& critic, const rl::Batch<float>& batch,
                        const Eigen::Ref<const MatrixX<float>>& d, Rng& rng, Eigen::Ref<MatrixX<float>> v,
                        parallel::ThreadPool* pool) {
    auto values = [&](const rl::Batch<float>& b, const Eigen::Ref<const MatrixX<float>>& c, Eigen::Ref<MatrixX<float>> out) {
      if (pool != nullptr) {
        values_->next_values(critic, b, c, rng, out, *pool);
      } else {
        values_->next_values(critic, b, c, rng, out);
      }
    };
    if (runs_.empty()) {
      values(batch, d, v);
      return;
    }
    // Run after run, on the run's transitions only (their next states and observations).
    for (auto& run : runs_) {
      const Eigen::Index len = run.hi - run.lo;
      run_batch_.next_states = batch.next_states.middleCols(run.lo, len);
      run_batch_.next_observations = batch.next_observations.middleCols(run.lo, len);
      run_d_ = d.middleCols(run.lo, len);
      run_v_.resize(1, len);
      values_->set_teams(run.teams);
      values(run_batch_, run_d_, run_v_);
      v.middleCols(run.lo, len) = run_v_;
    }
  }

  Candidates candidates_;
  rl::TargetSmoothingParams smoothing_;
  std::unique_ptr<rl::TeamSetMaxValues<float>> values_;
  std::vector<Run> runs_;  // empty: one fd* for the whole batch
  rl::Batch<float> run_batch_;
  MatrixX<float> run_d_, run_v_;
};

}  // namespace miqd::algorithm
