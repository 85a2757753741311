// compose-miqd-bd: MIQD with the BD-distance reward in place of MINE, one template argument.
//
// MiqdParts' fourth argument is the intrinsic reward MIQD adds to r (eq. 8's I). With
// intrinsic::BdDistance the critic learns y = r + lambda exp(-||fd_t - fd*|| / l) + ..., a
// bonus for transitions whose fragment descriptor is near the target fd*, where MINE gives
// the pointwise mutual information of (s, u) and fd*. Everything else (the fragments, the
// critic Q(s, u, fd*), the N_K nearest target teams, the team CEM) is MIQD's.
//
//   build/release/examples/compose-miqd-bd
#include <cstdio>
#include <utility>

#include <miqd/algorithm/miqd.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/intrinsic/bd_distance.hpp>

int main() {
  namespace alg = miqd::algorithm;
  using Env = miqd::env::CoopPoint;
  using Parts = alg::MiqdParts<Env, miqd::archive::Grid, miqd::descriptor::FragmentDescriptor,
                               miqd::intrinsic::BdDistance<float>>;

  alg::MiqdEmitterParams mi = alg::MiqdEmitterParams::small();  // networks and budgets for a small task
  mi.intrinsic_weight = 0.1;  // lambda: CoopPoint's rewards are about 0.1 per step, the similarity up to 1
  // The reward's own parameters: a lengthscale in descriptor units, read on the stored
  // fragments (left out, the emitter gives BdDistance exactly this source).
  const miqd::intrinsic::BdDistanceParams bd{.lengthscale = 0.2, .source = miqd::intrinsic::DescriptorSource::fragment};
  Parts::gradient_emitter_type emitter(mi, miqd::descriptor::FragmentDescriptor({.half_window = 5}),
                                       alg::NearestArchiveTeams(3), bd);

  alg::QdLoop<Parts> algo(alg::LoopParams::small(), Env{}, miqd::archive::Grid({.cells_per_dim = {10, 10}}),
                          alg::miqd_emitters(std::move(emitter)));
  algo.initialise();
  for (int i = 1; i <= 10; ++i) {
    const auto s = algo.step();
    std::printf("iteration %2d: QD-score %8.3f, coverage %.2f, max fitness %7.3f\n", i, s.metrics.qd_score,
                s.metrics.coverage, s.metrics.max_fitness);
  }
  const auto& gradient = std::get<1>(algo.emitters());
  std::printf("critic loss %.4g over %zu steps; the reward: BD distance, lengthscale %.2f\n",
              gradient.last_stats().critic_loss, gradient.last_stats().critic_steps,
              gradient.intrinsic().params().lengthscale);
  return gradient.last_stats().critic_steps > 0 ? 0 : 1;
}
