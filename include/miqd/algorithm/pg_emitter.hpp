/**
 * @file
 * @brief algorithm::PgEmitter: PGA-MAP-Elites' policy-gradient offspring and greedy team
 * actor, on a MATD3 critic trained from every evaluated transition.
 */
#pragma once

#include <cstddef>
#include <type_traits>

#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/core/error.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::PgEmitter; defaults follow PGA-ME as QDax ships it.
struct PgEmitterParams {
  double share = 0.5;                ///< fraction of each batch filled, greedy actor included (PGA-ME: 50 of 100)
  bool inject_greedy_actor = true;   ///< offer the greedy team actor as one offspring per iteration
  std::size_t critic_steps = 300;    ///< MATD3 critic steps per iteration (PGA-ME: 300, one actor step every policy_delay)
  std::size_t batch_size = 256;      ///< transitions per critic (and actor) step
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< replay buffer size in transitions (1e6)
  rl::TwinCriticParams critic{};     ///< the twin critic (256-256, lr 3e-4, gamma 0.99, tau 0.005)
  rl::GreedyActorParams actor{};     ///< the greedy team actor (lr 3e-4, tau 0.005)
  rl::TargetSmoothingParams smoothing{};  ///< MATD3 target policy smoothing (0.2, clipped to 0.5)
  std::size_t policy_delay = 2;      ///< one actor step every `policy_delay` critic steps
  /// Soft-update the target critic after every critic step (QDax PGA-ME) rather than only
  /// with the delayed actor step (the TD3 paper).
  bool critic_target_every_step = true;
  variation::PolicyGradientParams policy_gradient{};  ///< PG steps (100), lr 1e-3, batch 256
  /// The novelty reward when the emitter's Reward is intrinsic::Novelty: k = 5 nearest, a
  /// FIFO of 10000 state descriptors, threshold 0.1 (QDax QD-PG); scored on the fragment
  /// descriptors fd_t, a continuous per-step descriptor (on binary feet contacts the
  /// archive would saturate at 2^F entries and the reward become a constant).
  intrinsic::NoveltyParams novelty{.source = intrinsic::DescriptorSource::fragment};
  descriptor::FragmentParams fragments{};  ///< K of the fd_t stored when the Reward reads them
  double intrinsic_weight = 1.0;     ///< lambda of r + lambda I (RewardUse::add only)

  /// Budgets and networks for a small task (GradientEmitterParams::small(), with the actor
  /// at lr 1e-3): 40 critic steps on batches of 64, a 64-64 critic, 20 PG steps.
  static PgEmitterParams small() {
    const GradientEmitterParams g = GradientEmitterParams::small();
    PgEmitterParams p;
    p.critic_steps = g.critic_steps;
    p.batch_size = g.batch_size;
    p.buffer_capacity = g.buffer_capacity;
    p.critic = g.critic;
    p.actor.learning_rate = 1e-3;
    p.policy_gradient = g.policy_gradient;
    return p;
  }
};

namespace detail {
// PgEmitter's parts: a Reward other than None enters as Use says and is scored on stored fd_t.
template <class Reward>
inline constexpr bool pg_plain = is_no_reward<Reward>;
template <class Reward, RewardUse Use>
using pg_base = GradientEmitter<
    Unconditioned<std::conditional_t<pg_plain<Reward>, NoStepDescriptor, descriptor::FragmentDescriptor>>,
    Reward, ActorTargets, Use>;
}  // namespace detail

/**
 * @brief The gradient half of PGA-MAP-Elites for teams (Nilsson & Cully, 2021, "Policy
 * gradient assisted MAP-Elites", GECCO), with MATD3 critics (Ackermann et al., 2019,
 * "Reducing overestimation bias in multi-agent domains using double centralized critics"):
 * algorithm::GradientEmitter over Unconditioned, `Reward` and ActorTargets, with
 * PgEmitterParams mapped onto those parts.
 *
 * Each iteration:
 * - prepare: `critic_steps` MATD3 steps (twin centralised critic, target policy smoothing,
 *   clipped double-Q, delayed greedy-actor updates) on batches of the replay buffer;
 * - emit: parents drawn uniformly from the archive climb dQ_1/du (variation::PolicyGradient,
 *   MIQD paper eq. 9 without a descriptor), concurrently on the loop's thread pool; the last
 *   slot holds a copy of the greedy team actor when `inject_greedy_actor`;
 * - observe: the transitions of every valid offspring of the batch (genetic ones included,
 *   as PGA-ME does) enter the replay buffer.
 *
 * @tparam Reward what the critic learns from besides r: intrinsic::None (the environment's
 *         reward r alone: PGA-ME, QD-PG's quality critic) or an IntrinsicReward, such as
 *         intrinsic::Novelty, QD-PG's diversity reward (Pierrot et al., 2022, "Diversity
 *         policy gradient for sample efficient quality-diversity optimization", GECCO): the
 *         novelty of each transition's state descriptor against a FIFO archive of those seen
 *         so far (mean squared distance to the k nearest), so its offspring climb towards
 *         unvisited behaviours. With a Reward other than None each transition also stores
 *         its fragment descriptor fd_t (K from `fragments`), the continuous per-step
 *         descriptor the novelty is scored on.
 * @tparam Use how Reward enters the critic's reward, named with it: RewardUse::none for
 *         intrinsic::None (the default), RewardUse::replace for QD-PG's diversity critic
 *         (`PgEmitter<intrinsic::Novelty<float>, RewardUse::replace>`: the novelty instead of
 *         r), RewardUse::add for r + intrinsic_weight I. A Reward other than None with
 *         RewardUse::none is refused at compile time.
 *
 * @code{.cpp}
 * miqd::algorithm::PgEmitter pg({.share = 0.5, .critic_steps = 300});
 * @endcode
 */

template <intrinsic::IntrinsicReward Reward = intrinsic::None<float>, RewardUse Use = RewardUse::none>
class PgEmitter : public detail::pg_base<Reward, Use> {
  static_assert(Use != RewardUse::none || detail::pg_plain<Reward>,
                "PgEmitter<Reward, Use>: say how Reward enters the critic's reward: "
                "PgEmitter<intrinsic::Novelty<float>, RewardUse::replace> is QD-PG's diversity critic (the novelty "
                "instead of r); RewardUse::add gives r + intrinsic_weight I");

 public:
  using base_type = detail::pg_base<Reward, Use>;  ///< the GradientEmitter it is
  using reward_type = Reward;  ///< what the critic learns from (None: the environment's r)

  /// @param params share, training budget and MATD3 / PG hyper-parameters.
  explicit PgEmitter(PgEmitterParams params = {})
      : base_type(common(params), typename base_type::conditioning_type(fragments(params)),
                  ActorTargets(actor(params)), intrinsic_params(params)),
        p_(std::move(params)) {}

  /// The parameters.
  [[nodiscard]] const PgEmitterParams& params() const noexcept { return p_; }

 private:
  static GradientEmitterParams common(const PgEmitterParams& p) {
    if (p.batch_size == 0) throw ConfigError("PgEmitter: batch_size must be positive");
    return {.share = p.share, .critic_steps = p.critic_steps, .batch_size = p.batch_size,
            .buffer_capacity = p.buffer_capacity, .critic = p.critic,
            .policy_gradient = p.policy_gradient, .intrinsic_weight = p.intrinsic_weight};
  }
  static ActorTargetsParams actor(const PgEmitterParams& p) {
    return {.actor = p.actor, .smoothing = p.smoothing, .policy_delay = p.policy_delay,
            .critic_target_every_step = p.critic_target_every_step,
            .injection = p.inject_greedy_actor ? Injection::one_per_batch : Injection::none};
  }
  static auto fragments(const PgEmitterParams& p) {
    if constexpr (detail::pg_plain<Reward>) {
      return NoStepDescriptor{};
    } else {
      return descriptor::FragmentDescriptor(p.fragments);
    }
  }
  static typename base_type::intrinsic_params_type intrinsic_params(const PgEmitterParams& p) {
    if constexpr (std::is_same_v<typename base_type::intrinsic_params_type, intrinsic::NoveltyParams>) {
      return p.novelty;
    } else {
      return {};
    }
  }

  PgEmitterParams p_;
};

}  // namespace miqd::algorithm
