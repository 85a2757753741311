/**
 * @file
 * @brief algorithm::DcgEmitter: DCG-MAP-Elites' descriptor-conditioned policy-gradient
 * offspring and injected descriptor-conditioned actors, for teams with a MATD3 critic.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::DcgEmitter; defaults follow QDax's DCRL-ME where
/// they do not depend on the batch, and PGA-ME's training budget per iteration otherwise.
struct DcgEmitterParams {
  double share = 0.5;             ///< fraction of each batch (PG offspring + injected actors; QDax: 64 + 64 of 256)
  double injection_share = 0.5;   ///< fraction of this emitter's offspring that are the injected conditioned actor (QDax: 64 of 128)
  std::size_t critic_steps = 300; ///< critic steps per iteration (PGA-ME's budget; QDax's 3000 go with 256 episodes per iteration)
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< transitions kept (1e6)
  /// l of the relabelled reward exp(-||d - d'|| / l) r on descriptors normalised to
  /// [-1, 1] (QDax DCRL-ME: 0.1).
  double lengthscale = 0.1;
  /// Added to every stored reward before the clip at 0, so that the relabelled reward
  /// (a similarity times r) keeps its meaning: the task's lowest per-step reward, negated
  /// (QDax wraps the environment in OffsetRewardWrapper then ClipRewardWrapper(0)).
  double reward_offset = 0.0;
  std::vector<double> descriptor_lower{};  ///< lower corner of the descriptor box, mapped to -1; empty: 0 in every dimension
  std::vector<double> descriptor_upper{};  ///< upper corner, mapped to +1; empty: 1 in every dimension
  rl::Matd3Params matd3{};        ///< conditioned twin critic, conditioned actor, smoothing, batch 256, delay 2
  variation::PolicyGradientParams policy_gradient{.steps = 150};  ///< 150 Adam steps per offspring (QDax DCRL-ME), lr 1e-3, batch 256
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
 * The GECCO version also rolls the conditioned actor out on archive descriptors plus
 * noise ("negative samples") outside the batch; here every rollout is one of the batch's,
 * so the loop's evaluation budget is that of the other algorithms.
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
    if (p.matd3.batch_size == 0) throw ConfigError("DcgEmitter: matd3.batch_size must be positive");
    if (!std::isfinite(p.reward_offset)) throw ConfigError("DcgEmitter: reward_offset must be finite");
    return {.share = p.share, .critic_steps = p.critic_steps, .batch_size = p.matd3.batch_size,
            .buffer_capacity = p.buffer_capacity, .critic = p.matd3.critic,
            .policy_gradient = p.policy_gradient, .reward_offset = p.reward_offset};
  }
  static ActorTargetsParams actor(const DcgEmitterParams& p) {
    if (!(p.injection_share >= 0.0 && p.injection_share <= 1.0)) {
      throw ConfigError("DcgEmitter: injection_share must be in [0, 1], got " + std::to_string(p.injection_share));
    }
    return {.actor = p.matd3.actor, .smoothing = p.matd3.smoothing, .policy_delay = p.matd3.policy_delay,
            .critic_target_every_step = p.matd3.critic_target_every_step,
            .injection = Injection::share, .injection_share = p.injection_share};
  }

  DcgEmitterParams p_;
};

}  // namespace miqd::algorithm
