// custom-part: a component of your own in MIQD, by changing one template argument.
//
// MIQD conditions its critic on a per-step descriptor (a descriptor::StepDescriptor); the
// paper's is the fragment descriptor. Here the critic is conditioned instead on an
// exponential moving average of the features, a part written below in a dozen lines, and
// the rest of MIQD (MINE reward, N_K nearest target teams, team CEM) is unchanged.
//
//   build/release/examples/custom-part
#include <cmath>
#include <cstdio>
#include <span>

#include <miqd/algorithm/miqd.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/env/coop_point.hpp>

/// d_t = (1 - rate) d_{t-1} + rate phi_t, starting from phi_1: a causal, one-sided summary
/// of the recent behaviour (fragments are centred and two-sided).
struct MovingAverageDescriptor {
  double rate = 0.1;

  void per_step(std::span<const float> phi, std::size_t features, std::span<const float> episode,
                std::span<float> out) const {
    (void)episode;
    for (std::size_t t = 0; t * features < phi.size(); ++t) {
      for (std::size_t k = 0; k < features; ++k) {
        const std::size_t i = t * features + k;
        out[i] = t == 0 ? phi[i] : static_cast<float>((1 - rate) * out[i - features] + rate * phi[i]);
      }
    }
  }
};
static_assert(miqd::descriptor::StepDescriptor<MovingAverageDescriptor>);

// MIQD with the new part: MiqdParts' third argument is the step descriptor.
using Env = miqd::env::CoopPoint;
using Parts = miqd::algorithm::MiqdParts<Env, miqd::archive::Grid, MovingAverageDescriptor>;
using Algo = miqd::algorithm::QdLoop<Parts>;

int main() {
  miqd::algorithm::LoopParams params = miqd::algorithm::LoopParams::small();
  params.seed = 7;
  // A small critic and short training (MiqdEmitterParams::small()): a demonstration that
  // runs in seconds. CoopPoint's lowest return, the QD-score's offset, comes from the task.
  const miqd::algorithm::MiqdEmitterParams mi = miqd::algorithm::MiqdEmitterParams::small();

  Algo algo(params, Env{}, miqd::archive::Grid({.cells_per_dim = {10, 10}}),
            miqd::algorithm::miqd_emitters(
                miqd::algorithm::MiqdEmitter<MovingAverageDescriptor>(mi, MovingAverageDescriptor{0.2})));
  const auto first = algo.initialise();
  for (int i = 0; i < 20; ++i) algo.step();
  const auto m = algo.metrics();
  std::printf("MIQD with a moving-average step descriptor on CoopPoint: QD-score %.2f -> %.2f, "
              "coverage %.2f -> %.2f, max fitness %.3f after %zu evaluations\n",
              first.metrics.qd_score, m.qd_score, first.metrics.coverage, m.coverage, m.max_fitness,
              algo.evaluations());
  // The critic trained and MINE estimated a finite mutual information with the new part.
  const auto& emitter = std::get<1>(algo.emitters());
  if (!std::isfinite(emitter.last_stats().critic_loss) || !(m.qd_score > first.metrics.qd_score)) {
    std::fprintf(stderr, "custom-part: the run did not improve the archive\n");
    return 1;
  }
  return 0;
}
