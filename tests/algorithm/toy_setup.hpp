// The algorithm tests' shared set-up on env::CoopPoint: the loop's parameters and the
// gradient emitters scaled down to the toy task (small critic, short training).
#pragma once

#include <miqd/algorithm/dcg_emitter.hpp>
#include <miqd/algorithm/miqd_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>

#include <cstddef>
#include <cstdint>
#include <sstream>

#include <doctest/doctest.h>

#include "support/archives.hpp"
#include "support/resume.hpp"

namespace miqd::test {

// Batch 8 as in the paper, 32 initial teams, 16-unit actors. Per step CoopPoint's reward is
// >= -(s + c) per coordinate (s = 0.05, c = 0.01, 2 coordinates, 50 steps): every return is
// >= -6, so with this offset every elite adds to the QD-score.
inline algorithm::LoopParams toy_loop(std::uint64_t seed, std::size_t threads = 1) {
  algorithm::LoopParams p;
  p.batch_size = 8;
  p.init_teams = 32;
  p.threads = threads;
  p.seed = seed;
  p.actor_hidden = {16};
  p.fitness_offset = -6.0;
  return p;
}

// PGA-ME's emitter scaled to the toy task.
inline algorithm::PgEmitterParams toy_pg() {
  algorithm::PgEmitterParams pg;
  pg.critic_steps = 40;
  pg.buffer_capacity = 100000;
  pg.batch_size = 64;
  pg.critic.hidden_sizes = {64, 64};
  pg.critic.learning_rate = 1e-3;
  pg.actor.learning_rate = 1e-3;
  pg.policy_gradient.steps = 20;
  pg.policy_gradient.batch_size = 64;
  pg.policy_gradient.learning_rate = 3e-3;
  return pg;
}

// QD-PG on the toy task: PGA-ME's scaled emitter with the given share, novelty on
// fragments of 11 steps with a threshold for CoopPoint's small positions.
inline algorithm::PgEmitterParams toy_qd_pg(double share) {
  algorithm::PgEmitterParams pg = toy_pg();
  pg.share = share;
  pg.novelty.threshold = 0.02;
  pg.fragments.half_window = 5;
  return pg;
}

// MIQD's gradient emitter scaled to the toy task: small critic and MINE, short training
// (with toy_fragments(): fragments of 11 steps in 50-step episodes).
inline algorithm::MiqdEmitterParams toy_miqd() {
  algorithm::MiqdEmitterParams mi;
  mi.critic_steps = 40;
  mi.batch_size = 64;
  mi.buffer_capacity = 100000;
  mi.critic.hidden_sizes = {64, 64};
  mi.critic.learning_rate = 1e-3;
  mi.mine.hidden = {32, 32};
  mi.mine.lr = 1e-3;
  // CoopPoint's reward is at most 0.12 in magnitude per step, an MI of ~0.5 nats would
  // swamp it at the paper's lambda = 1 (MaMuJoCo's rewards are of order 1 to 10 per step).
  mi.intrinsic_weight = 0.1;
  mi.policy_gradient.steps = 20;
  mi.policy_gradient.batch_size = 64;
  mi.policy_gradient.learning_rate = 3e-3;
  return mi;
}

// DCG-ME's or DCRL-ME's gradient emitter (`dcg`: the preset, whose split and injection
// are kept) scaled as toy_pg(); CoopPoint's reward is at least -(s + c) per coordinate and
// step (0.12 for 2), so that offset keeps relabelled rewards >= 0.
inline algorithm::DcgEmitterParams toy_dcg(algorithm::DcgEmitterParams dcg = algorithm::DcgEmitterParams::dcg_me()) {
  dcg.critic_steps = 40;
  dcg.buffer_capacity = 100000;
  dcg.reward_offset = 0.12;
  const auto pg = toy_pg();
  dcg.batch_size = pg.batch_size;
  dcg.critic = pg.critic;
  dcg.actor = pg.actor;
  dcg.policy_gradient = toy_pg().policy_gradient;
  return dcg;
}

// Fragment descriptors over 2 x 5 + 1 steps, a fifth of a CoopPoint episode.
inline descriptor::FragmentDescriptor toy_fragments() {
  return descriptor::FragmentDescriptor({.half_window = 5});
}

// A 10 x 10 grid over the unit square (resized to the team by the loop).
inline archive::Grid toy_grid() { return archive::Grid({.cells_per_dim = {10, 10}}, 1); }

// The two reproducibility properties every algorithm must have, checked the same way for
// each: 3 iterations on 1 and on 2 threads give the same archive, and a loop loaded from a
// state saved after them continues for 2 iterations exactly like the original.
// `make(threads)` builds the algorithm with a fixed seed.
template <class Make>
void check_threads_and_resume(Make make) {
  auto a = make(1), b = make(2);
  a.initialise();
  b.initialise();
  for (int i = 0; i < 3; ++i) {
    a.step();
    b.step();
  }
  CHECK(same_archive(a.archive(), b.archive()));
  std::stringstream state;
  a.save(state);
  auto c = make(1);
  c.load(state);
  for (int i = 0; i < 2; ++i) {
    a.step();
    c.step();
  }
  CHECK(same_archive(a.archive(), c.archive()));
}

}  // namespace miqd::test
