// A downstream program: uses only what an installed miqd exports, through the umbrella
// header, and runs two iterations of MAP-Elites (MA).
#include <miqd/miqd.hpp>

#include <cstdio>

int main() {
  using Algo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint>;
  miqd::algorithm::LoopParams params;
  params.batch_size = 4;
  params.init_teams = 8;
  params.seed = 7;
  params.threads = 1;
  Algo algo(params, miqd::env::CoopPoint{}, miqd::archive::Grid({.cells_per_dim = {4, 4}}, 1));
  algo.initialise();
  algo.step();
  algo.step();
  if (algo.evaluations() != 16 || algo.metrics().coverage <= 0.0) return 1;
  std::printf("miqd %s consumer ok\n", MIQD_VERSION_STRING);
  return 0;
}
