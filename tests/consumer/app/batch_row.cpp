// Row BatchTarget (MIQD's conditioning, one fd* per critic batch): MINE with each candidate
// rule and each per-step descriptor, and the BD-distance reward in both of its uses.
#include "compose.hpp"

namespace consumer {

void batch_row() {
  using miqd::intrinsic::DescriptorSource;
  const auto gp = alg::GradientEmitterParams::small();
  const miqd::intrinsic::BdDistanceParams bd{.lengthscale = 0.2, .source = DescriptorSource::fragment};
  std::printf("BatchTarget x {Mine, BdDistance} x ArchiveTargets\n");
  run("GradientEmitter<BatchTarget<Fragments>, Mine, ArchiveTargets<Nearest>, add> (MIQD)",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::Mine<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::NearestArchiveTeams>(), small_mine()),
      21);
  run("GradientEmitter<BatchTarget<Fragments>, Mine, ArchiveTargets<Random>, add> (eq. 12)",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::Mine<float>,
                           alg::ArchiveTargets<alg::RandomArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::RandomArchiveTeams>(), small_mine()),
      22);
  run("GradientEmitter<BatchTarget<Episodes>, Mine, ArchiveTargets<Nearest>, add> (eq. 15)",
      alg::GradientEmitter<alg::BatchTarget<Episodes>, miqd::intrinsic::Mine<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Episodes>(), alg::ArchiveTargets<alg::NearestArchiveTeams>(), small_mine()),
      23);
  run("GradientEmitter<BatchTarget<Fragments>, BdDistance(fragment), ArchiveTargets<Nearest>, add>",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::BdDistance<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
          gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::NearestArchiveTeams>(), bd),
      24);
  run("GradientEmitter<BatchTarget<Fragments>, BdDistance(fragment), ArchiveTargets<Nearest>, scale>",
      alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::BdDistance<float>,
                           alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::scale>(
          gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::NearestArchiveTeams>(), bd),
      25);
  refused("GradientEmitter<BatchTarget<Fragments>, BdDistance(source episode), ArchiveTargets<Nearest>, add>",
          alg::GradientEmitter<alg::BatchTarget<Fragments>, miqd::intrinsic::BdDistance<float>,
                               alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>(
              gp, alg::BatchTarget<Fragments>(fragments()), alg::ArchiveTargets<alg::NearestArchiveTeams>(), {}),
          "set source = DescriptorSource::fragment");
}

}  // namespace consumer
