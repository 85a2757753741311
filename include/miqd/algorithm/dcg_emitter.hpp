/**
 * @file
 * @brief algorithm::DcgEmitter: DCG-MAP-Elites' descriptor-conditioned policy-gradient
 * offspring (and DCRL-ME's injected descriptor-conditioned actors), for teams with a MATD3
 * critic.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/**
 * @brief Hyper-parameters of algorithm::DcgEmitter. The defaults are DCG-MAP-Elites' (GECCO
 * 2023) as its authors' code runs it (configuration `dcg_me_gecco`): the gradient half of
 * the batch all descriptor-conditioned PG offspring, no injected actor, 3000 critic steps
 * per iteration on batches of 100, 150 PG steps per offspring at learning rate 5e-3,
 * lengthscale 0.1. dcrl_me() gives DCRL-ME's (TELO 2024): the same with half of that half
 * the injected conditioned actor.
 */
struct DcgEmitterParams {
  double share = 0.5;             ///< fraction of each batch (PG offspring + injected actors; reference: 128 of 256)
  double injection_share = 0.0;   ///< fraction of this emitter's offspring that are the injected conditioned actor (DCG-ME: none; DCRL-ME: 64 of 128)
  std::size_t critic_steps = 3000; ///< critic steps per iteration (the reference's, on 256 episodes per iteration)
  std::size_t batch_size = 100;   ///< transitions per critic (and actor) step (the reference's)
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< transitions kept (1e6)
  rl::TwinCriticParams critic{};  ///< the conditioned twin critic Q(s, u | d') (256-256, lr 3e-4)
  rl::GreedyActorParams actor{};  ///< the conditioned team actor pi(o | d') (lr 3e-4, tau 0.005)
  rl::TargetSmoothingParams smoothing{};  ///< target policy smoothing (0.2, clipped to 0.5)
  std::size_t policy_delay = 2;   ///< one actor step every `policy_delay` critic steps
  bool critic_target_every_step = true;  ///< soft-update the target critic after every critic step
  /// l of the relabelled reward exp(-||d - d'|| / l) r on descriptors normalised to
  /// [-1, 1] (the reference: 0.1).
  double lengthscale = 0.1;
  /// Added to every stored reward before the clip at 0, so that the relabelled reward
  /// (a similarity times r) keeps its meaning. Unset: the task's lowest per-step reward
  /// negated, -QdLoop::fitness_offset() / episode length (QDax's per-task offsets, e.g.
  /// 9.231 for HalfCheetah, wrapped around the environment before ClipRewardWrapper(0)).
  std::optional<double> reward_offset{};
  std::vector<double> descriptor_lower{};  ///< lower corner of the descriptor box, mapped to -1; empty: the archive's (the task's, env::descriptor_box)
  std::vector<double> descriptor_upper{};  ///< upper corner, mapped to +1; empty: the archive's
  /// 150 Adam steps per offspring at lr 5e-3 on batches of 100 (the reference's).
  variation::PolicyGradientParams policy_gradient{.steps = 150, .learning_rate = 5e-3, .batch_size = 100};

  /// DCG-MAP-Elites (GECCO 2023): the defaults.
  static DcgEmitterParams dcg_me() { return {}; }
  /// DCRL-ME (TELO 2024): DCG-ME with half of this emitter's offspring the injected
  /// descriptor-conditioned actor (the reference: 64 PG offspring and 64 injected of 256).
  static DcgEmitterParams dcrl_me() {
    DcgEmitterParams p;
    p.injection_share = 0.5;
    return p;
  }
  /// DCG-ME's parameters with the budgets and networks of a small task
  /// (PgEmitterParams::small()); set injection_share for DCRL-ME's.
  static DcgEmitterParams small() {
    const PgEmitterParams pg = PgEmitterParams::small();
    DcgEmitterParams p;
    p.critic_steps = pg.critic_steps;
    p.batch_size = pg.batch_size;
    p.buffer_capacity = pg.buffer_capacity;
    p.critic = pg.critic;
    p.actor = pg.actor;
    p.policy_gradient = pg.policy_gradient;
    return p;
  }
};

/**
 * @brief The gradient half of DCG-MAP-Elites for teams (Faldor, Chalumeau, Flageat &
 * Cully, 2023, "MAP-Elites with Descriptor-Conditioned Gradients and Archive Distillation
 * into a Single Policy", GECCO), on a MATD3 critic conditioned on a target descriptor,
 * Q(s, u | d'): algorithm::GradientEmitter over TransitionTarget, intrinsic::BdDistance
 * (RewardUse::scale) and a conditioned ActorTargets, with DcgEmitterParams mapped onto
 * those parts.
 *
 * **Data.** Every valid episode of the batch enters the replay buffer with its observed
 * descriptor d (the episode descriptor) and a target d' on every step: the parent's
 * descriptor for a policy-gradient offspring, the descriptor the conditioned actor was
 * injected with, and the episode's own d for any other offspring (genetic ones). Both are
 * normalised to [-1, 1] over the descriptor box.
 *
 * **Training (prepare).** Each of `critic_steps` steps samples a batch and relabels its
 * rewards, r' = exp(-||d - d'||_2 / l) max(r + offset, 0): a transition earns its reward
 * as far as its episode realised the target (intrinsic::BdDistance). The critic regresses
 * y = r' + gamma (1 - done) min_j Q'_j(s', pi'(o' | d'), d') at the smoothed actions of the
 * conditioned target actor; every `policy_delay` steps the conditioned actor
 * pi_a(o_a | d') of each agent climbs Q_1(s, pi(o | d'), d'), and the targets follow by
 * Polyak averaging.
 *
 * **Offspring (emit).** Parents drawn uniformly from the archive climb
 * dQ_1(s, u | d_parent)/du (variation::PolicyGradient with d* = the parent's own
 * descriptor); the injected offspring are the conditioned actor with a descriptor d'
 * drawn from the archive folded into its first layer (rl::fold_descriptor), teams of the
 * archive's shape.
 *
 * DCG-ME's reference also rolls the conditioned actor out, 64 episodes per iteration of
 * 256, on archive descriptors, for the replay buffer only and outside its evaluation
 * count; here every rollout is one of the batch's, so the loop's evaluation budget is
 * that of the other algorithms.
 */
class DcgEmitter
    : public GradientEmitter<TransitionTarget, intrinsic::BdDistance<float>, ActorTargets, RewardUse::scale> {
 public:
  /// The GradientEmitter it is.
  using base_type = GradientEmitter<TransitionTarget, intrinsic::BdDistance<float>, ActorTargets, RewardUse::scale>;

  /// @param params shares, budgets and the relabelling.
  explicit DcgEmitter(DcgEmitterParams params = {})
      : base_type(common(params), TransitionTarget(params.descriptor_lower, params.descriptor_upper),
                  ActorTargets(actor(params)),
                  intrinsic::BdDistanceParams{.lengthscale = params.lengthscale,
                                              .source = intrinsic::DescriptorSource::episode,
                                              .multiply_extrinsic = false}),
        p_(std::move(params)) {}

  /// The parameters.
  [[nodiscard]] const DcgEmitterParams& params() const noexcept { return p_; }

  /**
   * @brief DCG-ME's relabelled rewards of a batch: exp(-||d - d'|| / l) max(r + offset, 0)
   * with d the batch's episode descriptors and d' its targets.
   * @param batch a batch of buffer(). @param out 1 x batch.size().
   */
  void relabelled_rewards(const rl::Batch<float>& batch, MatrixX<float>& out) const {
    this->critic_rewards(batch, batch.fragment_descriptors, out);
  }

 private:
  static GradientEmitterParams common(const DcgEmitterParams& p) {
    if (p.batch_size == 0) throw ConfigError("DcgEmitter: batch_size must be positive");
    if (p.reward_offset && !std::isfinite(*p.reward_offset)) throw ConfigError("DcgEmitter: reward_offset must be finite");
    return {.share = p.share, .critic_steps = p.critic_steps, .batch_size = p.batch_size,
            .buffer_capacity = p.buffer_capacity, .critic = p.critic,
            .policy_gradient = p.policy_gradient, .reward_offset = p.reward_offset};
  }
  static ActorTargetsParams actor(const DcgEmitterParams& p) {
    if (!(p.injection_share >= 0.0 && p.injection_share <= 1.0)) {
      throw ConfigError("DcgEmitter: injection_share must be in [0, 1], got " + std::to_string(p.injection_share));
    }
    return {.actor = p.actor, .smoothing = p.smoothing, .policy_delay = p.policy_delay,
            .critic_target_every_step = p.critic_target_every_step,
            .injection = Injection::share, .injection_share = p.injection_share};
  }

  DcgEmitterParams p_;
};

}  // namespace miqd::algorithm
