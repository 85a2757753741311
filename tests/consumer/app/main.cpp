// A downstream program: uses only what an installed miqd exports, through the umbrella
// header. It runs MAP-Elites (MA), then the composition matrix of compose.hpp: every
// combination of the shipped parts that composes runs a few iterations, and the table of
// those that GradientEmitter refuses at compile time is checked.
#include "compose.hpp"

#include <cstdio>
#include <exception>

int main() {
  try {
    using Algo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint>;
    miqd::algorithm::LoopParams params;
    params.batch_size = 4;
    params.init_teams = 8;
    params.seed = 7;
    params.threads = 1;
    Algo algo(params, miqd::env::CoopPoint{}, miqd::archive::Grid({.cells_per_dim = {4, 4}}));
    algo.initialise();
    algo.step();
    algo.step();
    if (algo.evaluations() != 16 || algo.metrics().coverage <= 0.0) return 1;
    consumer::matrix_table();
    consumer::plain_row();
    consumer::batch_row();
    consumer::batch_row_more();
    consumer::transition_row();
    consumer::mujoco_row();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  std::printf("miqd %s consumer ok\n", MIQD_VERSION_STRING);
  return 0;
}
