// Row Unconditioned: a plain critic Q(s, u) (PGA-ME, QD-PG), each reward that needs no
// target, with a trained greedy actor; then the genetic operators and the archives.
#include "compose.hpp"

namespace consumer {

void plain_row() {
  using miqd::intrinsic::DescriptorSource;
  const auto gp = alg::GradientEmitterParams::small();
  std::printf("Unconditioned x {None, Novelty} x ActorTargets\n");
  run("GradientEmitter<Unconditioned<>, None, ActorTargets, none> (PGA-ME)",
      alg::GradientEmitter<alg::Unconditioned<>, miqd::intrinsic::None<float>, alg::ActorTargets, alg::RewardUse::none>(gp),
      11);
  run("GradientEmitter<Unconditioned<Fragments>, Novelty, ActorTargets, replace> (QD-PG's diversity)",
      alg::GradientEmitter<alg::Unconditioned<Fragments>, miqd::intrinsic::Novelty<float>, alg::ActorTargets,
                           alg::RewardUse::replace>(gp, alg::Unconditioned<Fragments>(fragments()), alg::ActorTargets(),
                                                    {.threshold = 0.02, .source = DescriptorSource::fragment}),
      12);
  run("GradientEmitter<Unconditioned<Fragments>, Novelty, ActorTargets, add> (r + novelty)",
      alg::GradientEmitter<alg::Unconditioned<Fragments>, miqd::intrinsic::Novelty<float>, alg::ActorTargets,
                           alg::RewardUse::add>(gp, alg::Unconditioned<Fragments>(fragments()), alg::ActorTargets(),
                                                {.threshold = 0.02, .source = DescriptorSource::fragment}),
      13);
  run("GradientEmitter<Unconditioned<>, Novelty(source feature), ActorTargets, replace>",
      alg::GradientEmitter<alg::Unconditioned<>, miqd::intrinsic::Novelty<float>, alg::ActorTargets,
                           alg::RewardUse::replace>(gp, alg::Unconditioned<>(), alg::ActorTargets(),
                                                    {.threshold = 0.02, .source = DescriptorSource::feature}),
      14);
  refused("GradientEmitter<Unconditioned<>, Novelty(source fragment), ActorTargets, replace>",
          alg::GradientEmitter<alg::Unconditioned<>, miqd::intrinsic::Novelty<float>, alg::ActorTargets,
                               alg::RewardUse::replace>(gp, alg::Unconditioned<>(), alg::ActorTargets(),
                                                        {.source = DescriptorSource::fragment}),
          "Unconditioned<descriptor::FragmentDescriptor>");
  run("PgEmitter<> (PgEmitterParams::small())", alg::PgEmitter<>(alg::PgEmitterParams::small()), 15);
  run("PgEmitter<Novelty, replace> (PgEmitterParams::small())",
      alg::PgEmitter<miqd::intrinsic::Novelty<float>, alg::RewardUse::replace>(alg::PgEmitterParams::small()), 16);

  std::printf("Genetic mutations x archives (MAP-Elites' loop)\n");
  {
    using Gaussian = alg::BasicGaEmitter<miqd::variation::Gaussian>;
    alg::QdLoop<Parts<Gaussian>> algo(loop_params(17), miqd::env::CoopPoint{},
                                      miqd::archive::Grid({.cells_per_dim = {8, 8}}),
                                      {Gaussian({}, miqd::variation::Gaussian({.sigma = 0.05}))});
    algo.initialise();
    for (int i = 0; i < 3; ++i) algo.step();
    if (algo.evaluations() != 32 + 3 * 8) throw std::runtime_error("Gaussian mutation: wrong evaluation count");
    std::printf("  ok  %-96s elites %zu\n", "BasicGaEmitter<variation::Gaussian> on Grid", algo.archive().size());
  }
  {
    using Loop = alg::MapElitesMA<miqd::env::CoopPoint, miqd::archive::Cvt>;
    Loop algo(loop_params(18), miqd::env::CoopPoint{},
              miqd::archive::Cvt({.num_cells = 32, .dims = 2, .num_samples = 3200}));
    algo.initialise();
    for (int i = 0; i < 3; ++i) algo.step();
    std::printf("  ok  %-96s elites %zu\n", "GaEmitter (Iso+LineDD) on Cvt", algo.archive().size());
  }
  {
    using CvtParts = alg::PgaMapElitesParts<miqd::env::CoopPoint, miqd::archive::Cvt>;
    alg::QdLoop<CvtParts> algo(loop_params(19), miqd::env::CoopPoint{},
                               miqd::archive::Cvt({.num_cells = 32, .dims = 2, .num_samples = 3200}),
                               alg::pga_me_emitters(alg::PgEmitterParams::small()));
    algo.initialise();
    for (int i = 0; i < 3; ++i) algo.step();
    if (std::get<1>(algo.emitters()).last_stats().critic_steps == 0) throw std::runtime_error("PGA-ME on Cvt: no training");
    std::printf("  ok  %-96s elites %zu\n", "PGA-ME's emitters on Cvt", algo.archive().size());
  }
}

}  // namespace consumer
