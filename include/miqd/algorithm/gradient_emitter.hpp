/**
 * @file
 * @brief algorithm::GradientEmitter: the one policy-gradient emitter of the library, over
 * three parts (Conditioning, Intrinsic reward, Target values). PGA-ME's, both of QD-PG's,
 * DCG-ME's and MIQD's gradient emitters are this class with different parts.
 */
#pragma once

#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/algorithm/gradient/conditioning.hpp>
#include <miqd/algorithm/gradient/target_values.hpp>
#include <miqd/algorithm/phase_times.hpp>
#include <miqd/algorithm/replay_buffers.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/task_facts.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/io/record.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/td_step.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief How an intrinsic reward I enters the reward r a gradient emitter's critic learns.
enum class RewardUse {
  none,     ///< r (no intrinsic reward, intrinsic::None only: PGA-ME, QD-PG's quality critic)
  add,      ///< r + lambda I (MIQD's eq. 8 with MINE; with intrinsic::None, r: MIQD without MI)
  replace,  ///< I alone (QD-PG's novelty critic)
  scale,    ///< I max(r + offset, 0) (DCG-ME's relabelled reward with BD-distance similarity)
};

namespace detail {
// intrinsic::None of any scalar: the reward that adds nothing.
template <class I>
inline constexpr bool is_no_reward = false;
template <class T>
inline constexpr bool is_no_reward<intrinsic::None<T>> = true;

// Whether an intrinsic reward compares each transition with the step's target descriptors
// (its optional `static constexpr bool reads_targets`; a reward that does not say, does not).
template <class I>
constexpr bool reads_targets() {
  if constexpr (requires { { I::reads_targets } -> std::convertible_to<bool>; }) {
    return I::reads_targets;
  } else {
    return false;
  }
}

// Where a Conditioning part's targets live (its optional `target_space`; one that does not
// say gives descriptors in the archive's space).
template <class C>
constexpr TargetSpace target_space() {
  if constexpr (requires { { C::target_space } -> std::convertible_to<TargetSpace>; }) {
    return C::target_space;
  } else {
    return TargetSpace::descriptor;
  }
}

// Whether a Target values part looks teams up by the step's target descriptors (its
// optional `needs_descriptor_targets`).
template <class V>
constexpr bool needs_descriptor_targets() {
  if constexpr (requires { { V::needs_descriptor_targets } -> std::convertible_to<bool>; }) {
    return V::needs_descriptor_targets;
  } else {
    return false;
  }
}
}  // namespace detail

/**
 * @brief Whether four parts compose into a GradientEmitter: the rules its static_asserts
 * enforce, as constants a program can test (e.g. to tabulate what composes).
 *
 * @tparam Cond a Conditioning. @tparam Intrinsic an intrinsic reward.
 * @tparam Targets a Target values part. @tparam Use how the reward enters r.
 */
template <class Cond, class Intrinsic, class Targets, RewardUse Use>
struct GradientComposition {
  /// RewardUse::none only with intrinsic::None; replace and scale never with it.
  static constexpr bool use_fits_reward =
      (Use != RewardUse::none || detail::is_no_reward<Intrinsic>) &&
      (!(Use == RewardUse::replace || Use == RewardUse::scale) || !detail::is_no_reward<Intrinsic>);
  /// A reward that reads target descriptors gets them from the Conditioning part.
  static constexpr bool targets_given =
      !detail::reads_targets<Intrinsic>() || detail::target_space<Cond>() != TargetSpace::none;
  /// Teams looked up by descriptor are looked up by descriptors of the archive's space.
  static constexpr bool targets_fit =
      !detail::needs_descriptor_targets<Targets>() || detail::target_space<Cond>() == TargetSpace::descriptor;
  /// All three.
  static constexpr bool valid = use_fits_reward && targets_given && targets_fit;
};

/// @brief Parameters of an intrinsic reward type: its `params_type`, or an empty struct.
template <class I>
struct intrinsic_params {
  struct type {};  ///< none
};
/// @brief The intrinsic reward's own `params_type`.
template <class I>
  requires requires { typename I::params_type; }
struct intrinsic_params<I> {
  using type = typename I::params_type;  ///< e.g. intrinsic::MineParams
};
/// @brief Shorthand for intrinsic_params<I>::type.
template <class I>
using intrinsic_params_t = typename intrinsic_params<I>::type;

/**
 * @brief How an added intrinsic reward is scaled before its weight (RewardUse::add).
 *
 * A mutual-information estimate is in nats per step whatever the task's reward is per step,
 * so a fixed weight means something else on every task. `reward_std` rescales the batch's
 * intrinsic rewards to the standard deviation of its extrinsic rewards, I' = I sd(r) / sd(I)
 * (both over the critic batch; I' = 0 when sd(I) is 0), so that weight 1 gives the two
 * terms the same spread on any task.
 */
enum class IntrinsicScale {
  none,        ///< I as the intrinsic reward gives it (the paper's eq. 8)
  reward_std,  ///< I sd(r) / sd(I) over each critic batch: scale-free
};

/// @brief The parameters every gradient emitter shares; each part has its own.
struct GradientEmitterParams {
  double share = 0.5;              ///< fraction of each batch (PG offspring and injected actors)
  std::size_t critic_steps = 300;  ///< critic steps per iteration (PGA-ME's budget)
  std::size_t batch_size = 256;    ///< transitions per critic step
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< replay buffer size (1e6)
  rl::TwinCriticParams critic{};   ///< the twin critic (256-256, lr 3e-4, gamma 0.99, tau 0.005); its conditioning size is the Conditioning part's
  variation::PolicyGradientParams policy_gradient{};  ///< the PG operator (eq. 9): 100 Adam steps, lr 1e-3, batch 256
  double intrinsic_weight = 1.0;   ///< lambda of r + lambda I (RewardUse::add; the paper's eq. 8: 1)
  IntrinsicScale intrinsic_scale = IntrinsicScale::none;  ///< I as given, or rescaled to r's spread (RewardUse::add)
  /// Offset of I max(r + offset, 0) (RewardUse::scale). Unset: the task's lowest per-step
  /// reward negated, -Context::fitness_offset / episode length, taken at setup (the rule
  /// QDax applies with its per-task offsets); 0 where the loop's fitness offset is 0.
  std::optional<double> reward_offset{};

  /**
   * @brief Budgets and networks for a small task (tens of steps per episode, a few
   * dimensions, as env::CoopPoint), where the paper-sized defaults above would train for
   * minutes per iteration: 40 critic steps on batches of 64 from a buffer of 10^5, a
   * 64-64 critic at lr 1e-3, 20 PG steps per offspring at lr 3e-3 on batches of 64.
   */
  static GradientEmitterParams small() {
    GradientEmitterParams p;
    p.critic_steps = 40;
    p.batch_size = 64;
    p.buffer_capacity = 100'000;
    p.critic.hidden_sizes = {64, 64};
    p.critic.learning_rate = 1e-3;
    p.policy_gradient.steps = 20;
    p.policy_gradient.batch_size = 64;
    p.policy_gradient.learning_rate = 3e-3;
    return p;
  }
};

/// @brief What one GradientEmitter::prepare() did.
struct GradientStats {
  std::size_t critic_steps = 0;  ///< critic updates made
  std::size_t actor_steps = 0;   ///< actor updates made (ActorTargets)
  double critic_loss = 0.0;      ///< mean TD loss over the critic steps (sum of both heads)
  double actor_q = 0.0;          ///< mean batch-mean Q_1 over the actor steps
  double intrinsic = 0.0;        ///< mean training estimate of a trained intrinsic reward (MINE: I in nats), else 0
};

namespace detail {
// The archive's descriptor box (its tessellation's bounds), or the task's for an archive
// that does not say.
template <class Archive, class Env>
env::DescriptorBox archive_box(const Archive& archive, const Env& environment) {
  if constexpr (requires {
                  archive.tessellation().params().lower;
                  archive.tessellation().params().upper;
                }) {
    return {archive.tessellation().params().lower, archive.tessellation().params().upper};
  } else {
    return env::descriptor_box(environment);
  }
}

// The population standard deviation of a 1 x n row (0 for n < 2), in double.
inline float row_std(const MatrixX<float>& row) {
  const auto n = row.size();
  if (n < 2) return 0.0f;
  double mean = 0;
  for (Eigen::Index i = 0; i < n; ++i) mean += row(i);
  mean /= static_cast<double>(n);
  double ss = 0;
  for (Eigen::Index i = 0; i < n; ++i) ss += (row(i) - mean) * (row(i) - mean);
  return static_cast<float>(std::sqrt(ss / static_cast<double>(n)));
}

// An intrinsic reward whose training step splits into its random draws and the rest
// (intrinsic::Mine::draw_marginals and train(batch, perm)).
template <class I>
concept SplitTrainableReward =
    requires(I& r, const I& cr, const rl::Batch<float>& b, std::vector<std::size_t>& perm, Rng& rng) {
      cr.draw_marginals(std::size_t{}, rng, perm);
      r.train(b, std::span<const std::size_t>(perm));
    };
}  // namespace detail

/**
 * @brief Policy-gradient offspring from a replay buffer and a twin critic, over three parts:
 * the one gradient emitter behind PGA-ME, QD-PG, DCG-ME and MIQD.
 *
 * @tparam Cond an algorithm::Conditioning: what each transition stores, what the critic is
 *         conditioned on, what each offspring aims at (Unconditioned, BatchTarget,
 *         TransitionTarget).
 * @tparam Intrinsic an intrinsic::IntrinsicReward (None, Novelty, BdDistance, Mine or your
 *         own), entering the critic's reward as `Use` says. A type constructible as
 *         `Intrinsic(x_size, F, rng, params)` (MINE), `Intrinsic(F, params)` (novelty) or
 *         `Intrinsic(params)` is built so at setup, any other default-constructed. One with
 *         `add(descriptors)` is fed every valid episode's stored per-step descriptors (or
 *         its features when none are stored). One that trains takes one step per critic
 *         step on the critic's batches; one that does not exist is not trained.
 * @tparam Targets an algorithm::TargetValues: whose actions give V(s') (ActorTargets: a
 *         greedy actor, trained and injected; ArchiveTargets: archive teams, eqs. 12-13).
 * @tparam Use how the intrinsic reward enters the critic's reward, a required choice:
 *         RewardUse::none (r; only with intrinsic::None), add (r + lambda I: MIQD),
 *         replace (I: QD-PG's novelty critic) or scale (I max(r + offset, 0): DCG-ME).
 *
 * **Compositions refused at compile time**, each with a static_assert that names the fix:
 * RewardUse::none with a reward other than intrinsic::None (it would be computed for
 * nothing); replace or scale with intrinsic::None (the critic would learn 0); a reward that
 * reads target descriptors (BdDistance, Mine) under a Conditioning that gives none
 * (Unconditioned); ArchiveTargets under a Conditioning whose targets are not descriptors
 * of the archive's space (Unconditioned gives none, TransitionTarget's are normalised).
 * **Refused at construction** (QdLoop's, which calls setup()), with a miqd::ConfigError: a
 * reward whose params read a stored descriptor (`source`: episode or fragment) that the
 * Conditioning part does not store.
 *
 * Each iteration, as the loop calls it:
 * - **prepare**: `critic_steps` steps, each on a batch drawn uniformly from the buffer:
 *   1. the Conditioning part gives the step's conditioning d and target descriptors;
 *   2. the Target values part chooses its teams (archive targets: N_K(fd*));
 *   3. the reward r' = r, r + lambda I, I, or I max(r + offset, 0) (RewardUse);
 *   4. y = r' + gamma (1 - done) V(s') (rl::td_targets);
 *   5. one Adam step of both critic heads on (Q_j(s, u, d) - y)^2, and the target critic's
 *      Polyak step when the Target values part says;
 *   6. the Target values part's actor step, every `policy_delay` steps (ActorTargets).
 *   A trained intrinsic reward takes its step on each batch as the batch is drawn.
 * - **emit**: parents drawn uniformly from the archive climb dQ_1(s, u, d*)/du
 *   (variation::PolicyGradient, eq. 9), each with the d* the Conditioning part gives it,
 *   concurrently on the loop's thread pool, or over the ranks of an MPI job where the loop's
 *   evaluator offers a `policy_gradient` member (parallel::MpiEvaluator); the Target values
 *   part's actor fills the last columns it claims (injected()).
 * - **observe**: every valid episode of the batch (genetic offspring included) enters the
 *   buffer, as the Conditioning part records it.
 *
 * **Parallel and deterministic.** The steps form one chain, and everything drawn from the
 * stream (batches, a trained intrinsic reward's shuffles, fd*, random candidates, smoothing
 * noise) is drawn on the caller in one fixed order: step k's conditioning, candidates and
 * smoothing noise, then batch k + 1 and its intrinsic draws. On the loop's pool the two
 * target heads score V(s') as two tasks, the two online heads take their Adam and Polyak
 * steps as two tasks, and an intrinsic reward whose step splits into its draws and its
 * computation (MINE) takes its step k + 1 as a third task beside critic step k: it reads
 * only batch k + 1 and writes only itself, while critic step k reads targets y_k formed
 * before. Results are combined on the caller in a fixed order, so every network and
 * statistic is bit for bit the same for any thread count.
 *
 * Until the buffer holds one training batch, prepare() does nothing and emit() copies the
 * parents unchanged (injected actors are still injected); archive targets also wait for
 * the archive's first elite before the critic trains.
 *
 * Each part's time goes to the loop's PhaseTimes (Context::phases): the batches' draws to
 * `sampling`, conditioning, candidates and V(s') to `targets`, the heads' steps to
 * `critic`, the intrinsic reward's steps and r' to `intrinsic`, the greedy actor to
 * `actor`, emit() to `policy_gradient` and observe() to `replay`.
 *
 * Models algorithm::Emitter; buffer, critic, a learned actor and a learned intrinsic
 * reward are checkpointed with save()/load().
 */
template <Conditioning Cond, intrinsic::IntrinsicReward Intrinsic, TargetValues Targets, RewardUse Use>
class GradientEmitter {
  using composition = GradientComposition<Cond, Intrinsic, Targets, Use>;
  static_assert(Use != RewardUse::none || detail::is_no_reward<Intrinsic>,
                "GradientEmitter: RewardUse::none trains the critic on r alone, so this intrinsic reward would "
                "be computed for nothing: pass intrinsic::None<float>, or say how the reward enters r "
                "(RewardUse::add: r + lambda I; RewardUse::replace: I; RewardUse::scale: I max(r + offset, 0))");
  static_assert(!(Use == RewardUse::replace || Use == RewardUse::scale) || !detail::is_no_reward<Intrinsic>,
                "GradientEmitter: with intrinsic::None, RewardUse::replace and RewardUse::scale train the critic "
                "on a reward of 0: use RewardUse::none (r alone)");
  static_assert(composition::targets_given,
                "GradientEmitter: this intrinsic reward (intrinsic::BdDistance, intrinsic::Mine) compares each "
                "transition with a target descriptor, and the Conditioning part gives none (Unconditioned): "
                "condition the critic with BatchTarget<Descriptor> (MIQD) or TransitionTarget (DCG-ME)");
  static_assert(composition::targets_fit,
                "GradientEmitter: ArchiveTargets picks the archive's teams for each target descriptor, in the "
                "archive's descriptor space; Unconditioned gives no target and TransitionTarget's are normalised "
                "to [-1, 1]: use BatchTarget<Descriptor> (MIQD's conditioning), or ActorTargets (a trained actor)");

 public:
  using conditioning_type = Cond;   ///< what the critic and the offspring are conditioned on
  using intrinsic_type = Intrinsic; ///< the intrinsic reward
  using targets_type = Targets;     ///< whose actions bootstrap the target
  using intrinsic_params_type = intrinsic_params_t<Intrinsic>;  ///< the intrinsic reward's parameters
  static constexpr RewardUse reward_use = Use;  ///< how the intrinsic reward enters r
  /// Whether the critic's reward is r itself (RewardUse::none, or adding intrinsic::None).
  static constexpr bool adds_nothing =
      Use == RewardUse::none || (Use == RewardUse::add && detail::is_no_reward<Intrinsic>);
  /// Whether the intrinsic reward trains (one step per critic step; last_stats().intrinsic).
  static constexpr bool intrinsic_trains =
      detail::SplitTrainableReward<Intrinsic> || intrinsic::TrainableIntrinsicReward<Intrinsic>;

  /**
   * @param params share, budgets, critic and PG operator.
   * @param conditioning the Conditioning part. @param targets the Target values part.
   * @param intrinsic the intrinsic reward's parameters (used when it is built at setup).
   * @throws ConfigError on an invalid parameter.
   */
  explicit GradientEmitter(GradientEmitterParams params = {}, Cond conditioning = Cond(),
                           Targets targets = Targets(), intrinsic_params_type intrinsic = {})
      : gp_(std::move(params)),
        conditioning_(std::move(conditioning)),
        targets_(std::move(targets)),
        intrinsic_params_(std::move(intrinsic)) {
    if (!(gp_.share >= 0.0 && gp_.share <= 1.0)) {
      throw ConfigError("GradientEmitter: share must be in [0, 1], got " + std::to_string(gp_.share));
    }
    if (gp_.batch_size == 0) throw ConfigError("GradientEmitter: batch_size must be positive");
    if (!(gp_.intrinsic_weight >= 0.0) || !std::isfinite(gp_.intrinsic_weight)) {
      throw ConfigError("GradientEmitter: intrinsic_weight (lambda) must be finite and >= 0");
    }
    if (gp_.reward_offset && !std::isfinite(*gp_.reward_offset))
      throw ConfigError("GradientEmitter: reward_offset must be finite");
  }

  /// The shared parameters.
  [[nodiscard]] const GradientEmitterParams& gradient_params() const noexcept { return gp_; }
  /// This emitter's share of each batch (the loop apportions the batch, see apportion()).
  [[nodiscard]] double share() const noexcept { return gp_.share; }
  /// The replay buffer needs every offspring's transitions.
  [[nodiscard]] bool needs_transitions() const noexcept { return true; }

  /**
   * @brief Builds buffer, critic, the Target values part, the intrinsic reward and the PG
   * operator for the loop's teams (weights drawn in that order).
   * @param ctx the loop context (environment sizes and team layout). @param rng initial weights.
   */
  template <class Ctx>
  void setup(Ctx& ctx, Rng& rng) {
    const auto& env = ctx.environment;
    reward_offset_ = gp_.reward_offset.value_or(0.0);
    if constexpr (requires { ctx.fitness_offset; }) {
      // The episode length the loop evaluates with (0 there: the task's own).
      const double steps = static_cast<double>(ctx.rollout.episode_length != 0 ? ctx.rollout.episode_length
                                                                               : env.max_episode_steps());
      if (!gp_.reward_offset && ctx.fitness_offset < 0.0 && steps > 0) reward_offset_ = -ctx.fitness_offset / steps;
    }
    const std::size_t f = env.feature_size();
    rl::ReplayBufferLayout layout = detail::buffer_layout(env, 0);
    if constexpr (requires(const env::DescriptorBox& box) { conditioning_.use_box(box); }) {
      conditioning_.use_box(detail::archive_box(ctx.archive, env));
    }
    conditioning_.setup(f, layout);
    // One buffer per layout in a loop: QD-PG's two emitters store the same transitions.
    if constexpr (requires { ctx.replay_buffers; }) {
      if (ctx.replay_buffers != nullptr) {
        buffer_ = ctx.replay_buffers->acquire(layout, gp_.buffer_capacity);
      }
    }
    if (!buffer_) buffer_ = ReplayBufferShare(layout, gp_.buffer_capacity);
    rl::TwinCriticParams critic = gp_.critic;
    critic.conditioning_size = conditioning_.conditioning_size(f);
    critic_ = std::make_unique<rl::TwinCritic<float>>(layout.state_size, layout.action_size, critic, rng);
    targets_.setup(ctx.layout, critic.conditioning_size, rng);
    const std::size_t x_size = layout.state_size + layout.action_size;
    using P = intrinsic_params_type;
    if constexpr (std::is_constructible_v<Intrinsic, std::size_t, std::size_t, Rng&, const P&>) {
      intrinsic_ = std::make_unique<Intrinsic>(x_size, f, rng, intrinsic_params_);
    } else if constexpr (std::is_constructible_v<Intrinsic, std::size_t, const P&>) {
      intrinsic_ = std::make_unique<Intrinsic>(layout.feature_size, intrinsic_params_);
    } else if constexpr (std::is_constructible_v<Intrinsic, const P&>) {
      intrinsic_ = std::make_unique<Intrinsic>(intrinsic_params_);
    } else {
      intrinsic_ = std::make_unique<Intrinsic>();
    }
    if constexpr (requires { { intrinsic_->params().source } -> std::convertible_to<intrinsic::DescriptorSource>; }) {
      check_source(intrinsic_->params().source, layout);
    }
    pg_ = std::make_unique<variation::PolicyGradient<float>>(ctx.layout, gp_.policy_gradient);
  }

  /**
   * @brief `critic_steps` critic steps (and the parts' steps beside them; see the class).
   * @param ctx the loop context (archive, thread pool).
   * @param rng batches, conditioning, candidates, intrinsic draws and smoothing noise.
   */
  template <class Ctx>
  void prepare(Ctx& ctx, Rng& rng) {
    require_setup();
    targets_.begin_prepare();
    if (!trainable() || !targets_.ready(ctx.archive)) return;
    parallel::ThreadPool* pool = &ctx.pool;
    PhaseTimes* times = ctx.phases;
    GradientStats s;
    double intrinsic = 0;
    const std::size_t steps = gp_.critic_steps;
    std::size_t cur = 0;
    if (steps > 0) intrinsic += draw_batch(batches_[cur], rng, true, times);
    for (std::size_t k = 0; k < steps; ++k) {
      const rl::Batch<float>& batch = batches_[cur];
      td_targets_impl(ctx.archive, batch, rng, y_, pool, true, times);
      const bool more = k + 1 < steps;
      rl::Batch<float>& next = batches_[1 - cur];
      double next_intrinsic = 0;
      if (more) next_intrinsic = draw_batch(next, rng, false, times);
      double beside_seconds = 0;  // measured on the task's thread, added below
      {
        PhaseTimer t(times, Phase::critic);
        s.critic_loss += critic_->update(batch.states, batch.actions, d_, y_, pool, targets_.critic_update(), [&] {
          if constexpr (detail::SplitTrainableReward<Intrinsic>) {
            PhaseTimer beside(beside_seconds);
            if (more) next_intrinsic = intrinsic_->train(next, std::span<const std::size_t>(perm_));
          }
        });
      }
      if (times != nullptr) (*times)[Phase::intrinsic] += beside_seconds;
      if (more) intrinsic += next_intrinsic;
      ++s.critic_steps;
      double q = 0;
      PhaseTimer t(times, Phase::actor);
      if (targets_.after_critic_step(*critic_, batch, d_, q, pool) > 0) {
        s.actor_q += q;
        ++s.actor_steps;
      }
      cur = 1 - cur;
    }
    if (s.critic_steps > 0) {
      s.critic_loss /= static_cast<double>(s.critic_steps);
      if constexpr (intrinsic_trains) s.intrinsic = intrinsic / static_cast<double>(s.critic_steps);
    }
    if (s.actor_steps > 0) s.actor_q /= static_cast<double>(s.actor_steps);
    last_stats_ = s;
  }

  /**
   * @brief The TD targets of one critic step for `batch` with the step's conditioning given:
   * y = r' + gamma (1 - done) V(s') (steps 2-4 of prepare()), so that the target's parts
   * can be checked on a fixed batch.
   * @param archive the elites (archive targets choose among them).
   * @param batch transitions sampled from buffer().
   * @param d the critic's conditioning (conditioning_size x n, empty for a plain critic).
   * @param targets the step's target descriptors (MIQD: fd*, F x 1).
   * @param rng candidates' and smoothing noise's stream.
   * @param y output, 1 x batch.size().
   * @param pool runs the target heads, or nullptr.
   */
  template <class Archive>
  void td_targets(const Archive& archive, const rl::Batch<float>& batch, const MatrixX<float>& d,
                  const MatrixX<float>& targets, Rng& rng, MatrixX<float>& y,
                  parallel::ThreadPool* pool = nullptr) {
    require_setup();
    d_ = d;
    targets_matrix_ = targets;
    td_targets_impl(archive, batch, rng, y, pool, false);
  }

  /**
   * @brief The reward the critic learns from, r' (RewardUse), for `batch` and the step's
   * target descriptors.
   * @param batch a batch of buffer(). @param targets target descriptors (see Conditioning).
   * @param out 1 x batch.size().
   */
  void critic_rewards(const rl::Batch<float>& batch, const MatrixX<float>& targets, MatrixX<float>& out) const {
    require_setup();
    const auto n = static_cast<Eigen::Index>(batch.size());
    if constexpr (adds_nothing) {
      out = batch.rewards;
    } else if constexpr (Use == RewardUse::add) {
      out = batch.rewards;
      if (gp_.intrinsic_weight > 0) {
        bonus_.resize(1, n);
        intrinsic_->rewards(batch, targets, bonus_);
        float scale = 1.0f;
        if (gp_.intrinsic_scale == IntrinsicScale::reward_std) {
          const float sd_i = detail::row_std(bonus_);
          scale = sd_i > 0.0f ? detail::row_std(batch.rewards) / sd_i : 0.0f;
        }
        out += static_cast<float>(gp_.intrinsic_weight) * scale * bonus_;
      }
    } else if constexpr (Use == RewardUse::replace) {
      out = batch.rewards;
      intrinsic_->rewards(batch, targets, out);
    } else {
      out.resize(1, n);
      intrinsic_->rewards(batch, targets, out);
      out.array() *= (batch.rewards.array() + static_cast<float>(reward_offset_)).cwiseMax(0.0f);
    }
  }

  /**
   * @brief PG children, then the injected actors, into columns [first, first + count).
   * @param ctx the loop context (archive, thread pool).
   * @param rng parents, their targets, injected descriptors and PG batches.
   * @param out the batch, one team per column. @param first first column.
   * @param count number of offspring.
   */
  template <class Ctx>
  void emit(Ctx& ctx, Rng& rng, MatrixX<float>& out, std::size_t first, std::size_t count) {
    require_setup();
    if constexpr (requires { conditioning_.clear(); }) conditioning_.clear();
    if (count == 0) return;
    PhaseTimer time(ctx.phases, Phase::policy_gradient);
    const auto& archive = ctx.archive;
    const std::size_t n_injected = targets_.injected(count);
    const std::size_t n_pg = count - n_injected;
    const auto size = static_cast<Eigen::Index>(archive.solution_size());
    if (n_pg > 0) {
      MatrixX<float> parents(size, static_cast<Eigen::Index>(n_pg));
      const auto cells = archive.sample(rng, n_pg);
      for (std::size_t c = 0; c < n_pg; ++c) {
        parents.col(static_cast<Eigen::Index>(c)) = ConstVectorMap<float>(archive.solution(cells[c]).data(), size);
      }
      conditioning_.offspring_targets(archive, std::span<const std::size_t>(cells), rng, offspring_targets_, first);
      auto children = out.middleCols(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(n_pg));
      if (trainable()) {
        const Rng pg_rng = rng.split(0);
        // An evaluator that can run offspring (MpiEvaluator: over the ranks of an MPI job)
        // gets them; the children are the same bits either way.
        bool offloaded = false;
        if constexpr (requires {
                        ctx.evaluator->policy_gradient(*pg_, pg_rng, parents, children, *critic_, buffer_.buffer(),
                                                       ctx.pool, offspring_targets_);
                      }) {
          if (ctx.evaluator != nullptr) {
            ctx.evaluator->policy_gradient(*pg_, pg_rng, parents, children, *critic_, buffer_.buffer(), ctx.pool,
                                           offspring_targets_);
            offloaded = true;
          }
        }
        if (!offloaded) {
          pg_->apply_batch(pg_rng, parents, children, *critic_, buffer_.buffer(), ctx.pool, offspring_targets_);
        }
      } else {
        children = parents;
      }
    }
    for (std::size_t c = 0; c < n_injected; ++c) {
      const std::size_t column = first + n_pg + c;
      targets_.inject(conditioning_, archive, rng, column,
                      std::span<float>(out.col(static_cast<Eigen::Index>(column)).data(),
                                       static_cast<std::size_t>(size)));
    }
  }

  /**
   * @brief Adds every valid episode of the batch to the buffer (and to an intrinsic reward
   * that keeps descriptors).
   * @param ctx the loop context (its phase times). @param batch the teams (unused).
   * @param results their results, with transitions, one per column.
   */
  template <class Ctx, class Batch, class Results>
  void observe(Ctx& ctx, const Batch& batch, const Results& results) {
    (void)batch;
    require_setup();
    PhaseTimer time(ctx.phases, Phase::replay);
    for (std::size_t j = 0; j < results.size(); ++j) {
      const auto& r = results[j];
      if (!r.valid || r.transitions.steps == 0) continue;
      // A reader of a shared buffer records nothing of its own (its conditioning stores no
      // descriptors, see ReplayBuffers); the writer adds the episode once.
      const MatrixX<float>* step = buffer_.writes() ? conditioning_.record(j, r, buffer_.buffer()) : nullptr;
      if constexpr (requires { intrinsic_->add(*step); }) {
        if (step != nullptr) {
          intrinsic_->add(*step);
        } else {
          const auto& tr = r.transitions;
          intrinsic_->add(ConstMatrixMap<float>(tr.features.data(), static_cast<Eigen::Index>(tr.feature_size),
                                                static_cast<Eigen::Index>(tr.steps)));
        }
      }
    }
    if constexpr (requires { conditioning_.clear(); }) conditioning_.clear();
  }

  /// The replay buffer (after setup()); shared with the loop's other emitters that store
  /// the same transitions.
  [[nodiscard]] const rl::ReplayBuffer<float>& buffer() const { require_setup(); return buffer_.buffer(); }
  /// Whether this emitter adds the episodes to its buffer and checkpoints it (false: it
  /// reads a buffer another emitter of the loop writes).
  [[nodiscard]] bool writes_buffer() const { require_setup(); return buffer_.writes(); }
  /// The twin critic (after setup()).
  [[nodiscard]] const rl::TwinCritic<float>& critic() const { require_setup(); return *critic_; }
  /// The offset of RewardUse::scale's max(r + offset, 0) in use (after setup()): the one
  /// given, or the task's lowest per-step reward negated.
  [[nodiscard]] double reward_offset() const { require_setup(); return reward_offset_; }
  /// The intrinsic reward (after setup()).
  [[nodiscard]] const Intrinsic& intrinsic() const { require_setup(); return *intrinsic_; }
  /// The Conditioning part.
  [[nodiscard]] const Cond& conditioning() const noexcept { return conditioning_; }
  /// The Target values part.
  [[nodiscard]] const Targets& targets() const noexcept { return targets_; }
  /// The Target values part (e.g. to query its candidates on an archive).
  [[nodiscard]] Targets& targets() noexcept { return targets_; }
  /// What the last prepare() that trained did.
  [[nodiscard]] const GradientStats& last_stats() const noexcept { return last_stats_; }

  /// Writes buffer, critic, the Target values part's actor and the intrinsic reward's state.
  void save(std::ostream& os) const {
    require_setup();
    if (buffer_.writes()) {
      buffer_.buffer().save(os);
    } else {
      io::RecordWriter("algorithm.shared_replay_buffer", 1).write(os);  // saved by its writer
    }
    critic_->save(os);
    if constexpr (requires { targets_.save(os); }) targets_.save(os);
    if constexpr (requires { intrinsic_->save(os); }) intrinsic_->save(os);
  }

  /// Restores what save() wrote. @throws miqd::FormatError on a truncated or foreign stream.
  void load(std::istream& is) {
    require_setup();
    std::optional<rl::ReplayBuffer<float>> buffer;
    if (buffer_.writes()) {
      buffer = rl::ReplayBuffer<float>::load(is);
      if (!(buffer->layout() == buffer_.buffer().layout())) {
        throw FormatError("GradientEmitter::load: the saved replay buffer has another layout");
      }
    } else {
      skip_shared_buffer(is);
    }
    critic_->load(is);
    if constexpr (requires { targets_.load(is); }) targets_.load(is);
    if constexpr (requires { intrinsic_->load(is); }) intrinsic_->load(is);
    if (buffer) buffer_.buffer() = std::move(*buffer);
  }

 private:
  // Samples a batch and takes the intrinsic reward's random draws for it; a reward whose
  // step does not split trains here, and so does a split one when `train_now` (the first
  // batch, with no critic step beside). Returns the training estimate of a step taken here.
  double draw_batch(rl::Batch<float>& batch, Rng& rng, bool train_now, PhaseTimes* times = nullptr) {
    {
      PhaseTimer t(times, Phase::sampling);
      buffer_.buffer().sample(batch, gp_.batch_size, rng);
    }
    if constexpr (detail::SplitTrainableReward<Intrinsic>) {
      PhaseTimer t(times, Phase::intrinsic);
      intrinsic_->draw_marginals(batch.size(), rng, perm_);
      if (train_now) return intrinsic_->train(batch, std::span<const std::size_t>(perm_));
    } else if constexpr (intrinsic::TrainableIntrinsicReward<Intrinsic>) {
      PhaseTimer t(times, Phase::intrinsic);
      return intrinsic_->train(batch, rng);
    }
    return 0.0;
  }

  // A reward that reads a stored descriptor the Conditioning part does not store would fail
  // on the first batch with a shape error; say which and how to fix it before any work.
  static void check_source(intrinsic::DescriptorSource source, const rl::ReplayBufferLayout& layout) {
    using S = intrinsic::DescriptorSource;
    if (source == S::episode && layout.episode_descriptor_size == 0) {
      throw ConfigError(
          std::string("GradientEmitter: the intrinsic reward reads each transition's episode descriptor (its "
                      "params' source = DescriptorSource::episode), which this emitter's Conditioning part does not "
                      "store (TransitionTarget, DCG-ME's, does): ") +
          (layout.fragment_descriptor_size > 0
               ? "set source = DescriptorSource::fragment for the per-step descriptors it stores (MIQD's fd_t), "
                 "or DescriptorSource::feature"
               : "set source = DescriptorSource::feature, or store per-step descriptors "
                 "(Unconditioned<descriptor::FragmentDescriptor>) and read them with DescriptorSource::fragment"));
    }
    if (source == S::fragment && layout.fragment_descriptor_size == 0) {
      throw ConfigError(
          "GradientEmitter: the intrinsic reward reads each transition's per-step descriptor (its params' source = "
          "DescriptorSource::fragment), which this emitter's Conditioning part does not store (Unconditioned<> "
          "stores none): use Unconditioned<descriptor::FragmentDescriptor>, or source = DescriptorSource::feature");
    }
  }

  // Steps 1-4 of a critic step: conditioning (when `condition`), candidates, reward, TD targets.
  template <class Archive>
  void td_targets_impl(const Archive& archive, const rl::Batch<float>& batch, Rng& rng, MatrixX<float>& y,
                       parallel::ThreadPool* pool, bool condition, PhaseTimes* times = nullptr) {
    {
      PhaseTimer t(times, Phase::targets);
      if (condition) conditioning_.condition(batch, rng, d_, targets_matrix_);
      targets_.choose(archive, targets_matrix_, rng);
    }
    {
      // r' is the intrinsic reward's forwards, where there is one.
      PhaseTimer t(times, adds_nothing ? Phase::targets : Phase::intrinsic);
      critic_rewards(batch, targets_matrix_, rewards_);
    }
    PhaseTimer t(times, Phase::targets);
    rl::td_targets(*critic_, batch, d_, rewards_, targets_, rng, next_, y, pool);
  }

  // A reader's section holds the marker its save() writes, or, in a checkpoint written
  // before buffers were shared, a copy of the buffer, which its writer restores: skipped.
  static void skip_shared_buffer(std::istream& is) {
    const auto start = is.tellg();
    try {
      (void)io::read_record(is, "algorithm.shared_replay_buffer", 1);
    } catch (const FormatError&) {
      is.clear();
      is.seekg(start);
      (void)rl::ReplayBuffer<float>::load(is);
    }
  }

  bool trainable() const {
    return buffer_.buffer().size() >= gp_.batch_size && buffer_.buffer().size() >= gp_.policy_gradient.batch_size;
  }
  void require_setup() const {
    if (!buffer_) throw Error("GradientEmitter: used before setup() (it is called by QdLoop's constructor)");
  }

  GradientEmitterParams gp_;
  double reward_offset_ = 0.0;  // gp_.reward_offset, or the task's (setup())
  Cond conditioning_;
  Targets targets_;
  intrinsic_params_type intrinsic_params_;
  ReplayBufferShare buffer_;
  std::unique_ptr<rl::TwinCritic<float>> critic_;
  std::unique_ptr<Intrinsic> intrinsic_;
  std::unique_ptr<variation::PolicyGradient<float>> pg_;
  std::array<rl::Batch<float>, 2> batches_;  // step k's batch and step k + 1's
  std::vector<std::size_t> perm_;            // a split intrinsic reward's draws for the next batch
  MatrixX<float> d_, targets_matrix_, rewards_, next_, y_, offspring_targets_;
  mutable MatrixX<float> bonus_;  // scratch of critic_rewards()
  GradientStats last_stats_{};
};

}  // namespace miqd::algorithm
