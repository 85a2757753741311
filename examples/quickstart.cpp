// The README's taste of the API, compiled and run as an example so that it stays true.
//
// MAP-Elites (MA) on the analytic cooperative task, then a look at the networks.
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

#include <cstdio>

int main() {
  // An algorithm is an alias over the generic loop: here MAP-Elites for teams of agents.
  using Algo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint>;
  miqd::algorithm::LoopParams params;
  params.batch_size = 16;   // offspring per iteration
  params.seed = 42;         // same seed, same archive, whatever params.threads is
  Algo algo(params, miqd::env::CoopPoint{},
            miqd::archive::Grid({.cells_per_dim = {16, 16}}));  // sized to the team by the loop
  algo.initialise();
  for (int i = 0; i < 100; ++i) algo.step();
  const auto m = algo.metrics();
  std::printf("QD-score %.2f, coverage %.3f, max fitness %.3f\n", m.qd_score, m.coverage,
              m.max_fitness);

  // Networks: an actor 17 -> 64 -> 64 -> 6 with a tanh output, weights in one flat buffer.
  miqd::Rng rng(7);
  miqd::nn::Mlp<float> actor({17, 64, 64, 6}, {miqd::nn::Activation::relu,
                                               miqd::nn::Activation::relu,
                                               miqd::nn::Activation::tanh});
  miqd::nn::init_uniform_fan_in(actor, rng);
  Eigen::VectorXf obs = Eigen::VectorXf::Ones(17), action(6);
  actor.forward(obs, action);           // no heap allocation per call
  actor.parameters() *= 0.5f;           // zero-copy view of the flat parameter vector
  std::printf("actor: %zu parameters, first action %.4f\n", actor.num_parameters(), action[0]);
  return 0;
}
