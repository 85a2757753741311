// The rest of row BatchTarget: the rewards that read no target, a trained conditioned actor
// instead of archive teams, and MiqdEmitter over each reward.
#include "compose.hpp"

namespace consumer {

void batch_row_more() {
  using miqd::intrinsic::DescriptorSource;
  const auto gp = alg::GradientEmitterParams::small();
  std::printf("BatchTarget x {None, Novelty} x ArchiveTargets; BatchTarget x ActorTargets; MiqdEmitter\n");
  run("GradientEmitter<BatchTarget<Fragments>, None, ArchiveTargets<Nearest>, add> (MIQD without MI)",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::None<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Fragments>(fragments())),
      31);
  run("GradientEmitter<BatchTarget<Fragments>, Novelty(fragment), ArchiveTargets<Nearest>, add>",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::Novelty<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::NearestArchiveTeams>(),
          {.threshold = 0.02, .source = DescriptorSource::fragment}),
      32);
  run("GradientEmitter<BatchTarget<Fragments>, Mine, ActorTargets, add> (a conditioned actor pi(o | fd*))",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::Mine<float>, alg::ActorTargets,
                           alg::RewardUse::add>(gp, alg::BatchTarget<Fragments>(fragments()), alg::ActorTargets(),
                                                small_mine()),
      33);
  auto mi = alg::MiqdEmitterParams::small();
  run("MiqdEmitter<Fragments, Mine> (MiqdEmitterParams::small())", alg::MiqdEmitter<>(mi, fragments()), 34);
  run("MiqdEmitter<Fragments, BdDistance> (its reward reads the stored fragments)",
      alg::MiqdEmitter<Fragments, miqd::intrinsic::BdDistance<float>>(mi, fragments()), 35);
  run("MiqdEmitter<Fragments, Novelty>",
      alg::MiqdEmitter<Fragments, miqd::intrinsic::Novelty<float>>(
          mi, fragments(), alg::NearestArchiveTeams(), miqd::intrinsic::NoveltyParams{
                                                           .threshold = 0.02, .source = DescriptorSource::fragment}),
      36);
  run("MiqdEmitter<Fragments, None, RandomArchiveTeams>",
      alg::MiqdEmitter<Fragments, miqd::intrinsic::None<float>, alg::RandomArchiveTeams>(mi, fragments()), 37);
}

}  // namespace consumer
