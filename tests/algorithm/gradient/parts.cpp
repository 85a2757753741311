// Conformance suites of the gradient emitter's parts (algorithm::Conditioning and
// algorithm::TargetValues), run on every shipped model with real CoopPoint episodes, and a
// GradientEmitter composed from parts no preset uses (MIQD's conditioning with a
// BD-distance bonus in place of MINE), checked by hand and in a loop.
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <set>
#include <string>
#include <initializer_list>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/algorithm/gradient/conditioning.hpp>
#include <miqd/algorithm/gradient/target_values.hpp>
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/algorithm/ga_emitter.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/rl/conditioned_actor.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>

#include "support/approx.hpp"
#include "algorithm/toy_algorithms.hpp"
#include "algorithm/toy_setup.hpp"
#include "env/test_policies.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;
namespace alg = miqd::algorithm;
constexpr std::size_t kF = 2;  // CoopPoint's descriptor size

// Valid 50-step CoopPoint episodes of random linear teams, transitions recorded.
std::vector<miqd::env::EpisodeResult> episodes(std::size_t n, std::uint64_t seed) {
  miqd::env::CoopPoint env;
  miqd::Rng rng(seed);
  std::vector<miqd::env::EpisodeResult> out;
  while (out.size() < n) {
    auto team = miqd::test::LinearPolicy::random({3, 3}, {1, 1}, rng, 0.5);
    auto r = miqd::env::evaluate(team, env, rng, {.episode_length = 50, .record_transitions = true});
    if (r.valid && r.transitions.steps > 0) out.push_back(std::move(r));
  }
  return out;
}

// An archive holding the episodes' descriptors (solutions: zeros of the toy team size).
miqd::archive::Grid archive_of(const std::vector<miqd::env::EpisodeResult>& eps, std::size_t solution_size) {
  miqd::archive::Grid a({.cells_per_dim = {10, 10}}, solution_size);
  for (const auto& r : eps) {
    const std::vector<float> sol(solution_size, 0.0f);
    const double f = r.fitness;
    a.add(sol, std::span<const double>(&f, 1), r.descriptor);
  }
  return a;
}

struct ConditioningCase {
  std::size_t fragment_size, episode_size, conditioning_size;
  bool stores_step_descriptors;
};

// The requirements every Conditioning model meets (see gradient/conditioning.hpp).
template <class C>
void check_conditioning(C c, const ConditioningCase& expected) {
  miqd::env::CoopPoint env;
  miqd::rl::ReplayBufferLayout layout = alg::detail::buffer_layout(env, 0);
  c.setup(kF, layout);
  CHECK(layout.fragment_descriptor_size == expected.fragment_size);
  CHECK(layout.episode_descriptor_size == expected.episode_size);
  CHECK(c.conditioning_size(kF) == expected.conditioning_size);

  // record: every step of every episode is stored, with the descriptors it returns.
  const auto eps = episodes(6, 5);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  std::size_t stored = 0;
  for (std::size_t j = 0; j < eps.size(); ++j) {
    const MatrixX<float>* step = c.record(j, eps[j], buffer);
    CHECK((step != nullptr) == expected.stores_step_descriptors);
    const auto steps = static_cast<Eigen::Index>(eps[j].transitions.steps);
    if (step != nullptr) {
      REQUIRE(step->rows() == static_cast<Eigen::Index>(kF));
      REQUIRE(step->cols() == steps);
      CHECK(buffer.fragment_descriptors().middleCols(static_cast<Eigen::Index>(stored), steps) == *step);
    }
    stored += eps[j].transitions.steps;
    CHECK(buffer.size() == stored);
  }

  // condition: shapes, and randomness from the stream only (equal streams, equal output).
  miqd::rl::Batch<float> batch;
  miqd::Rng sample(9);
  buffer.sample(batch, 64, sample);
  MatrixX<float> d1, t1, d2, t2;
  miqd::Rng r1(3), r2(3);
  c.condition(batch, r1, d1, t1);
  c.condition(batch, r2, d2, t2);
  CHECK(d1 == d2);
  CHECK(t1 == t2);
  CHECK(r1() == r2());
  if (expected.conditioning_size == 0) {
    CHECK(d1.size() == 0);
  } else {
    CHECK(d1.rows() == static_cast<Eigen::Index>(expected.conditioning_size));
    CHECK(d1.cols() == 64);
  }

  // offspring_targets: one column per child (none for a plain critic).
  const auto archive = archive_of(eps, 4);
  REQUIRE(archive.size() >= 2);
  std::vector<std::size_t> cells(5);
  miqd::Rng pick(11);
  archive.sample(pick, cells);
  MatrixX<float> targets;
  c.offspring_targets(archive, std::span<const std::size_t>(cells), pick, targets, 0);
  CHECK(targets.cols() == (expected.conditioning_size == 0 ? 0 : 5));
}

}  // namespace

TEST_CASE("Conditioning conformance: Unconditioned<>, Unconditioned<FragmentDescriptor>") {
  static_assert(alg::Conditioning<alg::Unconditioned<>>);
  static_assert(alg::Conditioning<alg::Unconditioned<miqd::descriptor::FragmentDescriptor>>);
  check_conditioning(alg::Unconditioned<>(), {0, 0, 0, false});
  check_conditioning(alg::Unconditioned<miqd::descriptor::FragmentDescriptor>(
                         miqd::descriptor::FragmentDescriptor({.half_window = 3})),
                     {kF, 0, 0, true});
}

TEST_CASE("Conditioning conformance: BatchTarget (fragments, episode), TransitionTarget") {
  static_assert(alg::Conditioning<alg::BatchTarget<miqd::descriptor::FragmentDescriptor>>);
  static_assert(alg::Conditioning<alg::TransitionTarget>);
  check_conditioning(alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(
                         miqd::descriptor::FragmentDescriptor({.half_window = 3})),
                     {kF, 0, kF, true});
  check_conditioning(alg::BatchTarget<miqd::descriptor::EpisodeDescriptor>(), {kF, 0, kF, true});
  check_conditioning(alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(
                         miqd::descriptor::FragmentDescriptor(), alg::TargetDescriptor::uniform_box),
                     {kF, 0, kF, true});
  check_conditioning(alg::TransitionTarget(), {kF, kF, kF, false});
  check_conditioning(alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(
                         miqd::descriptor::FragmentDescriptor({.half_window = 3}), alg::TargetDescriptor::archive_elite, 4),
                     {kF, 0, kF, true});
}

namespace {
// Sets `c` up on CoopPoint and records `n` episodes of `seed` into a new buffer.
template <class C>
miqd::rl::ReplayBuffer<float> recorded(C& c, std::size_t n, std::uint64_t seed) {
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  c.setup(kF, layout);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  const auto eps = episodes(n, seed);
  for (std::size_t j = 0; j < eps.size(); ++j) c.record(j, eps[j], buffer);
  return buffer;
}
}  // namespace

TEST_CASE("BatchTarget with G groups: each run of the batch has one fd*, one of its own d_t") {
  const miqd::descriptor::FragmentDescriptor fragments({.half_window = 3});
  alg::BatchTarget<miqd::descriptor::FragmentDescriptor> four(fragments, alg::TargetDescriptor::archive_elite, 4);
  const auto buffer = recorded(four, 6, 12);
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(8);
  buffer.sample(batch, 32, rng);
  MatrixX<float> d, t;
  four.condition(batch, rng, d, t);
  REQUIRE(d.cols() == 32);
  CHECK(t == d);
  for (Eigen::Index run = 0; run < 4; ++run) {
    const auto fd = d.col(8 * run);
    CHECK(d.middleCols(8 * run, 8) == fd.replicate(1, 8));
    bool own = false;
    for (Eigen::Index i = 8 * run; i < 8 * run + 8; ++i) own |= batch.fragment_descriptors.col(i) == fd;
    CHECK(own);
  }
  // G = batch size: every transition is conditioned on its own d_t.
  alg::BatchTarget<miqd::descriptor::FragmentDescriptor> each(fragments, alg::TargetDescriptor::archive_elite, 32);
  each.condition(batch, rng, d, t);
  CHECK(d == batch.fragment_descriptors);
  CHECK_THROWS_AS(alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(fragments, alg::TargetDescriptor::archive_elite, 0),
                  miqd::ConfigError);
}

TEST_CASE("ArchiveTargets over runs: each run's V(s') is that of its own fd* on its own transitions") {
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  const auto team_layout = miqd::nn::TeamLayout::actors({3, 3}, {1, 1}, {8});
  alg::BatchTarget<miqd::descriptor::FragmentDescriptor> c(miqd::descriptor::FragmentDescriptor({.half_window = 3}),
                                                           alg::TargetDescriptor::archive_elite, 3);
  c.setup(kF, layout);
  miqd::Rng init(30);
  miqd::rl::TwinCritic<float> critic(layout.state_size, layout.action_size, {.hidden_sizes = {16}, .conditioning_size = kF},
                                     init);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  const auto eps = episodes(6, 13);
  for (std::size_t j = 0; j < eps.size(); ++j) c.record(j, eps[j], buffer);
  miqd::archive::Grid archive({.cells_per_dim = {10, 10}}, team_layout.num_parameters());
  for (const auto& r : eps) {
    std::vector<float> team(team_layout.num_parameters());
    for (auto& x : team) x = static_cast<float>(init.uniform(-0.5, 0.5));
    const double f = r.fitness;
    archive.add(team, std::span<const double>(&f, 1), r.descriptor);
  }
  REQUIRE(archive.size() >= 3);
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(2);
  buffer.sample(batch, 30, rng);
  MatrixX<float> d, t;
  c.condition(batch, rng, d, t);

  alg::ArchiveTargets<alg::NearestArchiveTeams> grouped(alg::NearestArchiveTeams(2));
  grouped.setup(team_layout, kF, init);
  MatrixX<float> v(1, 30);
  miqd::Rng r1(4);
  grouped.choose(archive, t, r1);
  grouped.next_values(critic, batch, d, r1, v);

  // The same by hand: each run of 10 transitions on its own, with its own fd*.
  alg::ArchiveTargets<alg::NearestArchiveTeams> single(alg::NearestArchiveTeams(2));
  single.setup(team_layout, kF, init);
  miqd::Rng r2(4);
  for (Eigen::Index run = 0; run < 3; ++run) {
    miqd::rl::Batch<float> part;
    part.next_states = batch.next_states.middleCols(10 * run, 10);
    part.next_observations = batch.next_observations.middleCols(10 * run, 10);
    const MatrixX<float> fd = d.col(10 * run);
    MatrixX<float> expected(1, 10);
    single.choose(archive, fd, r2);
    single.next_values(critic, part, d.middleCols(10 * run, 10), r2, expected);
    CHECK(v.middleCols(10 * run, 10) == expected);
  }
  CHECK(r1() == r2());
}

TEST_CASE("MIQD with fd* per run of transitions (target_groups = 8) trains, and resumes exactly on any thread count") {
  auto mi = miqd::test::toy_miqd();
  mi.target_groups = 8;
  miqd::test::check_threads_and_resume(
      [&](std::size_t threads) { return miqd::test::toy_miqd_loop(97, threads, {}, mi); });
  auto algo = miqd::test::toy_miqd_loop(97, 1, {}, mi);
  algo.initialise();
  for (int i = 0; i < 2; ++i) algo.step();
  const auto& e = std::get<1>(algo.emitters());
  CHECK(e.last_stats().critic_steps == mi.critic_steps);
  CHECK(std::isfinite(e.last_stats().critic_loss));
  CHECK(std::isfinite(e.last_stats().intrinsic));
  CHECK(e.conditioning().groups() == 8);
}

TEST_CASE("BatchTarget: one fd* per batch, one of the batch's d_t; offspring aim at elites or the box") {
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  alg::BatchTarget<miqd::descriptor::FragmentDescriptor> c(miqd::descriptor::FragmentDescriptor({.half_window = 3}));
  c.setup(kF, layout);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  const auto eps = episodes(6, 6);
  for (std::size_t j = 0; j < eps.size(); ++j) c.record(j, eps[j], buffer);
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(4);
  buffer.sample(batch, 32, rng);
  std::set<Eigen::Index> picked;
  for (int trial = 0; trial < 200; ++trial) {
    MatrixX<float> d, t;
    c.condition(batch, rng, d, t);
    REQUIRE(t.rows() == 2);
    REQUIRE(t.cols() == 1);
    CHECK(d == t.col(0).replicate(1, 32));
    bool found = false;
    for (Eigen::Index i = 0; i < 32; ++i) {
      if (batch.fragment_descriptors.col(i) == t.col(0)) {
        found = true;
        picked.insert(i);
        break;
      }
    }
    CHECK(found);
  }
  CHECK(picked.size() > 16);  // the pick is spread over the batch, not one transition

  const auto archive = archive_of(eps, 4);
  std::vector<std::size_t> cells(6);
  archive.sample(rng, cells);
  MatrixX<float> targets;
  c.offspring_targets(archive, std::span<const std::size_t>(cells), rng, targets, 0);
  for (Eigen::Index k = 0; k < targets.cols(); ++k) {
    bool elite = false;
    for (auto cell : archive.occupied_cells()) {
      elite |= miqd::ConstVectorMap<float>(archive.descriptor(cell).data(), 2) == targets.col(k);
    }
    CHECK(elite);
  }
  alg::BatchTarget<miqd::descriptor::FragmentDescriptor> box(miqd::descriptor::FragmentDescriptor(),
                                                             alg::TargetDescriptor::uniform_box);
  box.offspring_targets(archive, std::span<const std::size_t>(cells), rng, targets, 0);
  CHECK(targets.minCoeff() >= 0.0f);
  CHECK(targets.maxCoeff() < 1.0f);
}

TEST_CASE("TransitionTarget: d' is the parent's normalised descriptor, recorded on its column") {
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  alg::TransitionTarget c({-1.0, 0.0}, {1.0, 2.0});
  c.setup(kF, layout);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  const auto eps = episodes(4, 7);
  const auto archive = archive_of(eps, 4);
  const std::vector<std::size_t> cells = {archive.occupied_cells()[0]};
  MatrixX<float> targets;
  miqd::Rng rng(1);
  c.offspring_targets(archive, std::span<const std::size_t>(cells), rng, targets, 3);
  const auto elite = archive.descriptor(cells[0]);
  CHECK(targets(0, 0) == doctest::Approx((elite[0] + 1.0) / 2.0 * 2.0 - 1.0).epsilon(1e-6));
  CHECK(targets(1, 0) == doctest::Approx(elite[1] / 2.0 * 2.0 - 1.0).epsilon(1e-6));
  c.record(2, eps[0], buffer);  // not a targeted column: d' = own d
  c.record(3, eps[1], buffer);  // the targeted column
  const auto t0 = static_cast<Eigen::Index>(eps[0].transitions.steps);
  CHECK(buffer.fragment_descriptors().col(0) == buffer.episode_descriptors().col(0));
  CHECK(buffer.fragment_descriptors().col(t0) == targets.col(0));
  CHECK_THROWS_AS(alg::TransitionTarget({0.0, 1.0}, {0.0, 2.0}).setup(kF, layout), miqd::ConfigError);
  CHECK_THROWS_AS(alg::TransitionTarget({0.0}, {1.0}).setup(kF, layout), miqd::ConfigError);
}

namespace {

// The requirements every TargetValues model meets, on a buffer recorded by `c`.
template <class V, class C>
void check_target_values(V v, C c, bool needs_elites) {
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  c.setup(kF, layout);
  const auto team_layout = miqd::nn::TeamLayout::actors({3, 3}, {1, 1}, {8});
  const std::size_t cs = c.conditioning_size(kF);
  miqd::Rng init(21);
  miqd::rl::TwinCritic<float> critic(layout.state_size, layout.action_size,
                                     {.hidden_sizes = {16}, .conditioning_size = cs}, init);
  v.setup(team_layout, cs, init);
  v.begin_prepare();
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  auto eps = episodes(6, 8);
  for (std::size_t j = 0; j < eps.size(); ++j) c.record(j, eps[j], buffer);
  // Archive teams are real toy teams (random parameters) at the episodes' descriptors.
  miqd::archive::Grid archive({.cells_per_dim = {10, 10}}, team_layout.num_parameters());
  CHECK(v.ready(archive) == !needs_elites);  // archive targets need an elite, an actor none
  for (const auto& r : eps) {
    std::vector<float> team(team_layout.num_parameters());
    for (auto& x : team) x = static_cast<float>(init.uniform(-0.5, 0.5));
    const double f = r.fitness;
    archive.add(team, std::span<const double>(&f, 1), r.descriptor);
  }
  CHECK(v.ready(archive));

  miqd::rl::Batch<float> batch;
  miqd::Rng sample(2);
  buffer.sample(batch, 48, sample);
  MatrixX<float> d, t;
  c.condition(batch, sample, d, t);
  const MatrixX<float> head0 = critic.head(0).parameters(), head1 = critic.head(1).parameters();
  MatrixX<float> v1(1, 48), v2(1, 48);
  miqd::Rng r1(5), r2(5);
  v.choose(archive, t, r1);
  v.next_values(critic, batch, d, r1, v1);
  miqd::parallel::ThreadPool pool(2);
  v.choose(archive, t, r2);
  v.next_values(critic, batch, d, r2, v2, pool);
  CHECK(v1 == v2);            // the pool form gives the same values
  CHECK(r1() == r2());        // and draws the same numbers
  CHECK(v1.allFinite());
  CHECK(critic.head(0).parameters() == head0);  // the online heads are not touched
  CHECK(critic.head(1).parameters() == head1);
  CHECK(v.injected(0) == 0);
  CHECK(v.injected(8) <= 8);
}

}  // namespace

TEST_CASE("TargetValues conformance: ActorTargets (plain, conditioned), ArchiveTargets (nearest, random)") {
  static_assert(alg::TargetValues<alg::ActorTargets>);
  static_assert(alg::TargetValues<alg::ArchiveTargets<alg::NearestArchiveTeams>>);
  static_assert(alg::TargetValues<alg::ArchiveTargets<alg::RandomArchiveTeams>>);
  check_target_values(alg::ActorTargets(), alg::Unconditioned<>(), false);
  check_target_values(alg::ActorTargets(), alg::TransitionTarget(), false);
  check_target_values(alg::ArchiveTargets<alg::NearestArchiveTeams>(alg::NearestArchiveTeams(3)),
                      alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(), true);
  check_target_values(alg::ArchiveTargets<alg::RandomArchiveTeams>(alg::RandomArchiveTeams(2)),
                      alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(), true);
}

TEST_CASE("ActorTargets: the delayed actor step, the target critic's schedule and the injection counts") {
  const auto team_layout = miqd::nn::TeamLayout::actors({3, 3}, {1, 1}, {8});
  miqd::Rng init(3);
  alg::ActorTargets every({.policy_delay = 3, .critic_target_every_step = true});
  alg::ActorTargets delayed({.policy_delay = 3, .critic_target_every_step = false});
  every.setup(team_layout, 0, init);
  delayed.setup(team_layout, 0, init);
  CHECK(alg::ActorTargets().ready(miqd::archive::Grid({.cells_per_dim = {2, 2}}, 1)));
  miqd::env::CoopPoint env;
  auto layout = alg::detail::buffer_layout(env, 0);
  miqd::rl::TwinCritic<float> critic(layout.state_size, layout.action_size, {.hidden_sizes = {16}}, init);
  miqd::rl::ReplayBuffer<float> buffer(layout, 10000);
  alg::Unconditioned<> plain;
  plain.setup(kF, layout);
  const auto eps = episodes(2, 9);
  for (std::size_t j = 0; j < eps.size(); ++j) plain.record(j, eps[j], buffer);
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(1);
  buffer.sample(batch, 16, rng);
  std::vector<int> actor_steps, soft;
  for (int k = 0; k < 9; ++k) {
    soft.push_back(delayed.critic_update() == miqd::rl::AfterUpdate::soft_update_targets);
    CHECK(every.critic_update() == miqd::rl::AfterUpdate::soft_update_targets);
    double q = 0;
    actor_steps.push_back(static_cast<int>(delayed.after_critic_step(critic, batch, MatrixX<float>(), q)));
    every.after_critic_step(critic, batch, MatrixX<float>(), q);
  }
  // Steps 3, 6 and 9 (counted from 1) are the actor's, and the delayed target critic's.
  CHECK(actor_steps == std::vector<int>{0, 0, 1, 0, 0, 1, 0, 0, 1});
  CHECK(soft == actor_steps);
  CHECK(delayed.steps() == 9);

  CHECK(alg::ActorTargets({.injection = alg::Injection::one_per_batch}).injected(5) == 1);
  CHECK(alg::ActorTargets({.injection = alg::Injection::none}).injected(5) == 0);
  CHECK(alg::ActorTargets({.injection = alg::Injection::share, .injection_share = 0.5}).injected(8) == 4);
  CHECK(alg::ActorTargets({.injection = alg::Injection::share, .injection_share = 0.25}).injected(7) == 2);
  CHECK_THROWS_AS(alg::ActorTargets({.policy_delay = 0}), miqd::ConfigError);
  CHECK_THROWS_AS(alg::ActorTargets({.injection_share = 1.5}), miqd::ConfigError);
}

namespace {

// MIQD's conditioning and neighbour targets with a BD-distance bonus instead of MINE,
// r' = r + lambda exp(-||fd_t - fd*|| / l), spelled as GradientEmitter parts.
using BdBonusEmitter = alg::GradientEmitter<alg::BatchTarget<miqd::descriptor::FragmentDescriptor>,
                                            miqd::intrinsic::BdDistance<float>,
                                            alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>;

struct BdBonusParts {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<alg::GaEmitter, BdBonusEmitter>;
};

}  // namespace

TEST_CASE("GradientEmitter over new parts: MIQD with a BD-distance bonus, r' by hand, in a loop") {
  const auto mi = miqd::test::toy_miqd();
  alg::GradientEmitterParams gp{.share = 0.5, .critic_steps = 20, .batch_size = 64, .buffer_capacity = 100000,
                                .critic = mi.critic, .policy_gradient = mi.policy_gradient,
                                .intrinsic_weight = 0.5};
  BdBonusEmitter bd(gp, alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(miqd::descriptor::FragmentDescriptor({.half_window = 5})),
                    alg::ArchiveTargets<alg::NearestArchiveTeams>(alg::NearestArchiveTeams(3)),
                    {.lengthscale = 0.2, .source = miqd::intrinsic::DescriptorSource::fragment});
  alg::QdLoop<BdBonusParts> algo(miqd::test::toy_loop(91), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                 {alg::GaEmitter({.share = 0.5}), std::move(bd)});
  algo.initialise();
  for (int i = 0; i < 3; ++i) algo.step();
  const auto& e = std::get<1>(algo.emitters());
  CHECK(e.last_stats().critic_steps == 20);
  CHECK(std::isfinite(e.last_stats().critic_loss));
  CHECK(e.last_stats().intrinsic == 0.0);  // BdDistance trains nothing

  // r' = r + 0.5 exp(-||fd_t - fd*|| / 0.2) on a batch, by hand.
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(3);
  e.buffer().sample(batch, 16, rng);
  MatrixX<float> target(2, 1);
  target << 0.4f, 0.6f;
  MatrixX<float> r;
  e.critic_rewards(batch, target, r);
  REQUIRE(r.cols() == 16);
  for (Eigen::Index i = 0; i < 16; ++i) {
    const double dist = (batch.fragment_descriptors.col(i).cast<double>() - target.col(0).cast<double>()).norm();
    CHECK(r(0, i) == doctest::Approx(batch.rewards(0, i) + 0.5 * std::exp(-dist / 0.2)).epsilon(1e-5).scale(0));
  }
}

TEST_CASE("GradientEmitter: IntrinsicScale::reward_std rescales the added reward to sd(r) over the batch, by hand") {
  const auto mi = miqd::test::toy_miqd();
  alg::GradientEmitterParams gp{.share = 0.5, .critic_steps = 20, .batch_size = 64, .buffer_capacity = 100000,
                                .critic = mi.critic, .policy_gradient = mi.policy_gradient,
                                .intrinsic_weight = 0.5, .intrinsic_scale = alg::IntrinsicScale::reward_std};
  BdBonusEmitter bd(gp, alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(miqd::descriptor::FragmentDescriptor({.half_window = 5})),
                    alg::ArchiveTargets<alg::NearestArchiveTeams>(alg::NearestArchiveTeams(3)),
                    {.lengthscale = 0.2, .source = miqd::intrinsic::DescriptorSource::fragment});
  alg::QdLoop<BdBonusParts> algo(miqd::test::toy_loop(92), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                 {alg::GaEmitter({.share = 0.5}), std::move(bd)});
  algo.initialise();
  const auto& e = std::get<1>(algo.emitters());
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(4);
  e.buffer().sample(batch, 32, rng);
  MatrixX<float> target(2, 1);
  target << 0.4f, 0.6f;
  MatrixX<float> r;
  e.critic_rewards(batch, target, r);
  REQUIRE(r.cols() == 32);
  // b_i = exp(-||fd_i - fd*|| / 0.2); r'_i = r_i + 0.5 b_i sd(r) / sd(b), population sds.
  std::vector<double> b(32), rr(32);
  for (Eigen::Index i = 0; i < 32; ++i) {
    const double dist = (batch.fragment_descriptors.col(i).cast<double>() - target.col(0).cast<double>()).norm();
    b[static_cast<std::size_t>(i)] = std::exp(-dist / 0.2);
    rr[static_cast<std::size_t>(i)] = batch.rewards(0, i);
  }
  auto sd = [](const std::vector<double>& x) {
    double m = 0, ss = 0;
    for (double v : x) m += v;
    m /= static_cast<double>(x.size());
    for (double v : x) ss += (v - m) * (v - m);
    return std::sqrt(ss / static_cast<double>(x.size()));
  };
  const double scale = sd(rr) / sd(b);
  REQUIRE(sd(b) > 1e-3);  // the fragments differ from fd*, so the bonus varies
  // The bonus term now has the spread of r: sd(r' - r) = 0.5 sd(r).
  std::vector<double> bonus(32);
  for (Eigen::Index i = 0; i < 32; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double expected = rr[k] + 0.5 * b[k] * scale;
    // float arithmetic on values of the rewards' size: within 1e-4 of that size
    CHECK(std::abs(r(0, i) - expected) <= 1e-4 * (std::abs(expected) + sd(rr)));
    bonus[k] = r(0, i) - rr[k];
  }
  CHECK(sd(bonus) == miqd::test::rel(0.5 * sd(rr), 1e-3));
}

namespace {

// MIQD's emitter with the BD-distance bonus in place of MINE, as MiqdParts composes it.
using MiqdBdParts = alg::MiqdParts<miqd::env::CoopPoint, miqd::archive::Grid, miqd::descriptor::FragmentDescriptor,
                                   miqd::intrinsic::BdDistance<float>>;
static_assert(MiqdBdParts::gradient_emitter_type::reward_use == alg::RewardUse::add);  // MIQD adds, whatever I is

// A BD-distance bonus reading episode descriptors that MIQD's conditioning does not store.
using EpisodeBdEmitter = alg::GradientEmitter<alg::BatchTarget<miqd::descriptor::FragmentDescriptor>,
                                              miqd::intrinsic::BdDistance<float>,
                                              alg::ArchiveTargets<alg::NearestArchiveTeams>, alg::RewardUse::add>;
struct EpisodeBdParts {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<alg::GaEmitter, EpisodeBdEmitter>;
};

// A novelty critic scored on per-step descriptors of a plain critic that stores none.
using PlainNoveltyEmitter = alg::GradientEmitter<alg::Unconditioned<>, miqd::intrinsic::Novelty<float>,
                                                 alg::ActorTargets, alg::RewardUse::replace>;
struct PlainNoveltyParts {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<alg::GaEmitter, PlainNoveltyEmitter>;
};

// A descriptor-conditioned greedy actor on MIQD's conditioning: trained on Q(s, pi(o | fd*), fd*)
// and injected with an elite's descriptor folded in.
using BatchActorEmitter = alg::GradientEmitter<alg::BatchTarget<miqd::descriptor::FragmentDescriptor>,
                                               miqd::intrinsic::None<float>, alg::ActorTargets, alg::RewardUse::none>;
struct BatchActorParts {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<alg::GaEmitter, BatchActorEmitter>;
};

alg::GradientEmitterParams toy_gradient_params() {
  const auto mi = miqd::test::toy_miqd();
  return {.share = 0.5, .critic_steps = 20, .batch_size = 64, .buffer_capacity = 100000, .critic = mi.critic,
          .policy_gradient = mi.policy_gradient, .intrinsic_weight = 0.5};
}

}  // namespace

TEST_CASE("MiqdEmitter with intrinsic::BdDistance: builds its reward on the stored fragments, adds it, in a loop") {
  auto mi = miqd::test::toy_miqd();
  mi.intrinsic_weight = 0.5;
  // Left out, the reward's parameters read the fragments MIQD stores.
  const auto defaults = MiqdBdParts::gradient_emitter_type::default_intrinsic_params(mi);
  CHECK(defaults.source == miqd::intrinsic::DescriptorSource::fragment);
  CHECK(defaults.lengthscale == 0.1);
  MiqdBdParts::gradient_emitter_type bd(mi, miqd::test::toy_fragments(), alg::NearestArchiveTeams(3),
                                        miqd::intrinsic::BdDistanceParams{
                                            .lengthscale = 0.25, .source = miqd::intrinsic::DescriptorSource::fragment});
  alg::QdLoop<MiqdBdParts> algo(miqd::test::toy_loop(93), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                alg::miqd_emitters(std::move(bd)));
  algo.initialise();
  for (int i = 0; i < 3; ++i) algo.step();
  const auto& e = std::get<1>(algo.emitters());
  CHECK(e.intrinsic().params().lengthscale == 0.25);  // the parameters given reach the reward
  CHECK(e.last_stats().critic_steps == 40);
  CHECK(std::isfinite(e.last_stats().critic_loss));
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(5);
  e.buffer().sample(batch, 16, rng);
  MatrixX<float> target(2, 1);
  target << 0.3f, 0.7f;
  MatrixX<float> r;
  e.critic_rewards(batch, target, r);
  REQUIRE(r.cols() == 16);
  for (Eigen::Index i = 0; i < 16; ++i) {
    const double dist = (batch.fragment_descriptors.col(i).cast<double>() - target.col(0).cast<double>()).norm();
    CHECK(r(0, i) == doctest::Approx(batch.rewards(0, i) + 0.5 * std::exp(-dist / 0.25)).epsilon(1e-5).scale(0));
  }

  // The bundle's own default emitters compose and run too.
  auto toy = miqd::test::toy_loop(94);
  alg::QdLoop<MiqdBdParts> plain(toy, miqd::env::CoopPoint{}, miqd::test::toy_grid());
  CHECK(std::get<1>(plain.emitters()).intrinsic().params().source == miqd::intrinsic::DescriptorSource::fragment);
}

TEST_CASE("GradientEmitter: a reward reading a descriptor the conditioning does not store is refused at construction") {
  const auto has = [](const std::string& what, std::initializer_list<const char*> parts) {
    for (const char* p : parts) {
      if (what.find(p) == std::string::npos) return false;
    }
    return true;
  };
  // BdDistance's own default source is the episode descriptor, which BatchTarget does not store.
  EpisodeBdEmitter episode(toy_gradient_params(), alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(miqd::test::toy_fragments()),
                           alg::ArchiveTargets<alg::NearestArchiveTeams>(alg::NearestArchiveTeams(3)), {});
  std::string message;
  try {
    alg::QdLoop<EpisodeBdParts> algo(miqd::test::toy_loop(95), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                     {alg::GaEmitter({.share = 0.5}), std::move(episode)});
  } catch (const miqd::ConfigError& e) {
    message = e.what();
  }
  CHECK(has(message, {"episode descriptor", "DescriptorSource::episode", "set source = DescriptorSource::fragment"}));

  PlainNoveltyEmitter novelty(toy_gradient_params(), alg::Unconditioned<>(), alg::ActorTargets(),
                              {.source = miqd::intrinsic::DescriptorSource::fragment});
  message.clear();
  try {
    alg::QdLoop<PlainNoveltyParts> algo(miqd::test::toy_loop(96), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                        {alg::GaEmitter({.share = 0.5}), std::move(novelty)});
  } catch (const miqd::ConfigError& e) {
    message = e.what();
  }
  CHECK(has(message, {"per-step descriptor", "Unconditioned<descriptor::FragmentDescriptor>"}));

  // The same novelty critic on the features stores nothing more and runs.
  PlainNoveltyEmitter on_features(toy_gradient_params(), alg::Unconditioned<>(), alg::ActorTargets(),
                                  {.source = miqd::intrinsic::DescriptorSource::feature});
  alg::QdLoop<PlainNoveltyParts> algo(miqd::test::toy_loop(97), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                      {alg::GaEmitter({.share = 0.5}), std::move(on_features)});
  algo.initialise();
  algo.step();
  algo.step();
  CHECK(std::get<1>(algo.emitters()).last_stats().critic_steps == 20);
}

TEST_CASE("ActorTargets over BatchTarget: a conditioned actor, injected with an elite's descriptor folded in") {
  BatchActorEmitter e(toy_gradient_params(), alg::BatchTarget<miqd::descriptor::FragmentDescriptor>(miqd::test::toy_fragments()),
                      alg::ActorTargets({.injection = alg::Injection::one_per_batch}));
  alg::QdLoop<BatchActorParts> algo(miqd::test::toy_loop(98), miqd::env::CoopPoint{}, miqd::test::toy_grid(),
                                    {alg::GaEmitter({.share = 0.5}), std::move(e)});
  algo.initialise();
  alg::IterationStats s;
  for (int i = 0; i < 3; ++i) s = algo.step();
  const auto& g = std::get<1>(algo.emitters());
  CHECK(g.last_stats().actor_steps == 10);  // every policy_delay = 2 of 20 critic steps
  // The actor reads [o_a; fd*]: F = 2 more inputs per agent than the archive's teams.
  const auto& actor_layout = g.targets().actor_layout();
  CHECK(actor_layout.num_parameters() == miqd::rl::conditioned_layout(algo.layout(), 2).num_parameters());
  CHECK(actor_layout.num_parameters() > algo.layout().num_parameters());
  CHECK(s.per_emitter.at(1).offspring == 4);
  CHECK(s.per_emitter.at(1).invalid == 0);
}
