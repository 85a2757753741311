// Row TransitionTarget (DCG-ME's conditioning, d' per transition, normalised): each reward
// with a trained conditioned actor.
#include "compose.hpp"

namespace consumer {

void transition_row() {
  using miqd::intrinsic::DescriptorSource;
  const auto gp = alg::GradientEmitterParams::small();
  const auto injecting = [] { return alg::ActorTargets({.injection = alg::Injection::share, .injection_share = 0.5}); };
  std::printf("TransitionTarget x {BdDistance, Mine, None, Novelty} x ActorTargets\n");
  auto dcg = gp;
  dcg.reward_offset = 0.12;  // CoopPoint's lowest per-step reward, negated
  run("GradientEmitter<TransitionTarget, BdDistance(episode), ActorTargets, scale> (DCG-ME, DCRL-ME's injection)",
      alg::GradientEmitter<alg::TransitionTarget, miqd::intrinsic::BdDistance<float>, alg::ActorTargets,
                           alg::RewardUse::scale>(dcg, alg::TransitionTarget(), injecting(), {}),
      41);
  run("GradientEmitter<TransitionTarget, BdDistance(episode), ActorTargets, add>",
      alg::GradientEmitter<alg::TransitionTarget, miqd::intrinsic::BdDistance<float>, alg::ActorTargets,
                           alg::RewardUse::add>(gp, alg::TransitionTarget(), injecting(), {}),
      42);
  run("GradientEmitter<TransitionTarget, Mine, ActorTargets, add>",
      alg::GradientEmitter<alg::TransitionTarget, miqd::intrinsic::Mine<float>, alg::ActorTargets,
                           alg::RewardUse::add>(gp, alg::TransitionTarget(), injecting(), small_mine()),
      43);
  run("GradientEmitter<TransitionTarget, None, ActorTargets, none>",
      alg::GradientEmitter<alg::TransitionTarget, miqd::intrinsic::None<float>, alg::ActorTargets,
                           alg::RewardUse::none>(gp, alg::TransitionTarget(), injecting()),
      44);
  run("GradientEmitter<TransitionTarget, Novelty(feature), ActorTargets, replace>",
      alg::GradientEmitter<alg::TransitionTarget, miqd::intrinsic::Novelty<float>, alg::ActorTargets,
                           alg::RewardUse::replace>(gp, alg::TransitionTarget(), injecting(),
                                                    {.threshold = 0.02, .source = DescriptorSource::feature}),
      45);
  run("DcgEmitter (DcgEmitterParams::small())", alg::DcgEmitter(alg::DcgEmitterParams::small()), 46);
}

}  // namespace consumer
