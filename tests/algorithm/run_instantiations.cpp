// Every (algorithm, archive, task kind) that miqd-run offers, built by miqd-run's own
// factory and run for two iterations: each instantiation compiles here, and runs under
// the sanitizers too. Emitters are scaled down; the types are miqd-run's.
#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#ifdef MIQD_HAS_MUJOCO
#include <miqd/env/mujoco/mamujoco.hpp>
#endif

#include <cmath>
#include <string>
#include <vector>

#include "../../examples/run/algorithms.hpp"

namespace {

// Small critics, a few training steps, short fragments: enough to run every code path.
run::EmitterSettings small_emitters() {
  run::EmitterSettings s;
  s.pg.critic_steps = 4;
  s.pg.buffer_capacity = 5000;
  s.pg.batch_size = 32;
  s.pg.critic.hidden_sizes = {16, 16};
  s.pg.policy_gradient.steps = 3;
  s.pg.policy_gradient.batch_size = 32;
  s.dcg.critic_steps = 4;
  s.dcg.buffer_capacity = 5000;
  s.dcg.batch_size = s.pg.batch_size;
  s.dcg.critic = s.pg.critic;
  s.dcg.policy_gradient = s.pg.policy_gradient;
  s.dcrl.critic_steps = 4;  // DCRL-ME: the same small budget, its injection kept
  s.dcrl.buffer_capacity = 5000;
  s.dcrl.batch_size = s.pg.batch_size;
  s.dcrl.critic = s.pg.critic;
  s.dcrl.policy_gradient = s.pg.policy_gradient;
  s.miqd.critic_steps = 4;
  s.miqd.batch_size = 32;
  s.miqd.buffer_capacity = 5000;
  s.fragments.half_window = 2;
  s.miqd.critic.hidden_sizes = {16, 16};
  s.miqd.mine.hidden = {16};
  s.miqd.policy_gradient.steps = 3;
  s.miqd.policy_gradient.batch_size = 32;
  return s;
}

const std::vector<run::ArchiveShape> kShapes = {{.cvt = false, .cells = {6, 6}},
                                                {.cvt = true, .cells = {20}}};

// Initialise + 2 iterations of every algorithm on every archive kind for `env`.
template <class Env>
void run_all(const Env& env, std::size_t episode_length) {
  miqd::algorithm::LoopParams params;
  params.batch_size = 8;
  params.init_teams = 8;
  params.seed = 71;
  params.actor_hidden = {8};
  params.rollout.episode_length = episode_length;
  for (const auto& name : run::algorithm_names()) {
    for (const auto& shape : kShapes) {
      CAPTURE(name);
      CAPTURE(shape.cvt);
      run::with_archive(shape, env.feature_size(), 71, [&](auto archive, const std::vector<int>&) {
        return run::with_algorithm(name, params, env, std::move(archive), small_emitters(),
                                   [&](auto& algo) {
                                     algo.initialise();
                                     for (int i = 0; i < 2; ++i) {
                                       const auto s = algo.step();
                                       CHECK(s.added + s.improved + s.rejected + s.invalid == 8);
                                     }
                                     CHECK(algo.iteration() == 2);
                                     CHECK(algo.evaluations() == 8 + 2 * 8);
                                     CHECK(algo.archive().size() >= 1);
                                     CHECK(std::isfinite(algo.metrics().max_fitness));
                                     return 0;
                                   });
      });
    }
  }
}

}  // namespace

TEST_CASE("miqd-run's algorithms x archives run on CoopPoint") {
  run_all(miqd::env::CoopPoint{}, 50);
}

#ifdef MIQD_HAS_MUJOCO
TEST_CASE("miqd-run's algorithms x archives run on a MaMuJoCo task") {
  miqd::env::mujoco::TaskOptions options;
  options.episode_length = 20;
  run_all(miqd::env::mujoco::make_task("halfcheetah-2x3", options), 20);
}
#endif
