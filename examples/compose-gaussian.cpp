// compose-gaussian: MAP-Elites with Gaussian mutation instead of Iso+LineDD.
//
// The genetic emitter is BasicGaEmitter<Mutation>; GaEmitter is BasicGaEmitter<variation::IsoLine>.
// A bundle of parts names the emitter types; a mutation without IsoLine's parameters has
// no default emitter, so the emitters are passed to the loop's constructor (the loop says so
// at compile time when they are not).
//
//   build/release/examples/compose-gaussian
#include <cstdio>
#include <tuple>

#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/variation/gaussian.hpp>

namespace alg = miqd::algorithm;

/// MAP-Elites' loop with a Gaussian mutation after the team crossover.
struct GaussianMapElites {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<alg::BasicGaEmitter<miqd::variation::Gaussian>>;
};

int main() {
  const alg::LoopParams params = alg::LoopParams::small();
  const auto grid = [] { return miqd::archive::Grid({.cells_per_dim = {10, 10}}); };
  alg::QdLoop<GaussianMapElites> gaussian(
      params, miqd::env::CoopPoint{}, grid(),
      {alg::BasicGaEmitter<miqd::variation::Gaussian>({}, miqd::variation::Gaussian({.sigma = 0.02}))});
  alg::MapElitesMA<miqd::env::CoopPoint> iso_line(params, miqd::env::CoopPoint{}, grid());
  gaussian.initialise();
  iso_line.initialise();
  for (int i = 0; i < 30; ++i) {
    gaussian.step();
    iso_line.step();
  }
  const auto g = gaussian.metrics(), l = iso_line.metrics();
  std::printf("after %zu evaluations each:\n", gaussian.evaluations());
  std::printf("  Gaussian (sigma 0.02): QD-score %8.3f, coverage %.2f, max fitness %7.3f\n", g.qd_score, g.coverage,
              g.max_fitness);
  std::printf("  Iso+LineDD:            QD-score %8.3f, coverage %.2f, max fitness %7.3f\n", l.qd_score, l.coverage,
              l.max_fitness);
  return gaussian.evaluations() == iso_line.evaluations() ? 0 : 1;
}
