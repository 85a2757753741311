// Every algorithm alias, MAP-Elites to MIQD's ablations, resumes exactly on a MaMuJoCo
// task: the CoopPoint checks (tests/algorithm) leave out a robot's episodes in the replay
// buffers and its feet-contact descriptors. Short episodes and small critics keep the
// whole case to a few seconds.
#include <doctest/doctest.h>

#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/algorithm/qd_pg.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>

#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

#include "support/resume.hpp"

namespace {

namespace alg = miqd::algorithm;
using miqd::env::mujoco::MaMuJoCo;

constexpr std::size_t kEpisode = 30;

MaMuJoCo halfcheetah() {
  miqd::env::mujoco::TaskOptions options;
  options.episode_length = kEpisode;
  return miqd::env::mujoco::make_task("halfcheetah-2x3", options);
}

// The loop's defaults but for the budget: the paper's batch of 8, few initial teams and
// one small hidden layer per actor.
alg::LoopParams small_loop() {
  alg::LoopParams p;
  p.batch_size = 8;
  p.init_teams = 8;
  p.seed = 83;
  p.actor_hidden = {8};
  p.rollout.episode_length = kEpisode;
  return p;
}

// `Algo` on halfcheetah-2x3 with a 10 x 10 grid over the two feet's contact fractions.
template <class Algo>
Algo build(typename Algo::emitters_type emitters) {
  return Algo(small_loop(), halfcheetah(), miqd::archive::Grid({.cells_per_dim = {10, 10}}, 1),
              std::move(emitters));
}

// A few critic and policy-gradient steps on small batches: every record a gradient
// emitter saves (buffer, critics, actors, optimisers) holds trained values.
template <class Params>
Params small_budget(Params p) {
  p.critic_steps = 6;
  p.buffer_capacity = 2000;
  p.policy_gradient.steps = 3;
  p.policy_gradient.batch_size = 32;
  if constexpr (requires { p.policy_delay; }) {  // PGA-ME's, QD-PG's and DCG-ME's critics
    p.batch_size = 32;
    p.critic.hidden_sizes = {16, 16};
  }
  return p;
}

alg::PgEmitterParams small_pg(double share) {
  auto pg = small_budget(alg::PgEmitterParams{.share = share});
  pg.fragments.half_window = 2;
  return pg;
}

// DCG-ME clips its relabelled rewards at 0: the offset keeps HalfCheetah's small negative
// rewards (control cost, running backwards) from all being clipped.
alg::DcgEmitterParams small_dcg() {
  return small_budget(alg::DcgEmitterParams{.reward_offset = 1.0});
}

alg::MiqdEmitterParams small_miqd() {
  auto mi = small_budget(alg::MiqdEmitterParams{.batch_size = 32});
  mi.critic.hidden_sizes = {16, 16};
  mi.mine.hidden = {16};
  return mi;
}

// MIQD or one of its ablations, its descriptor on fragments of 5 steps where it has them.
template <class Algo>
Algo build_miqd() {
  using Gradient = std::tuple_element_t<1, typename Algo::emitters_type>;
  using Descriptor = typename Gradient::descriptor_type;
  Descriptor descriptor = [] {
    if constexpr (std::is_same_v<Descriptor, miqd::descriptor::FragmentDescriptor>) {
      return Descriptor({.half_window = 2});
    } else {
      return Descriptor();
    }
  }();
  return build<Algo>(alg::miqd_emitters(Gradient(small_miqd(), std::move(descriptor))));
}

}  // namespace

TEST_CASE("every algorithm alias resumes exactly on halfcheetah-2x3") {
  using miqd::test::check_exact_resume;
  SUBCASE("MapElitesMA") {
    check_exact_resume([] {
      return build<alg::MapElitesMA<MaMuJoCo>>(std::tuple<alg::GaEmitter>(alg::GaEmitter()));
    });
  }
  SUBCASE("PgaMapElitesMA") {
    check_exact_resume(
        [] { return build<alg::PgaMapElitesMA<MaMuJoCo>>(alg::pga_me_emitters(small_pg(0.5))); });
  }
  SUBCASE("QdPgMA") {
    check_exact_resume([] {
      return build<alg::QdPgMA<MaMuJoCo>>(alg::qd_pg_emitters(small_pg(0.34), small_pg(0.33)));
    });
  }
  SUBCASE("DcgMapElitesMA") {
    check_exact_resume(
        [] { return build<alg::DcgMapElitesMA<MaMuJoCo>>(alg::dcg_me_emitters(small_dcg())); });
  }
  SUBCASE("Miqd") { check_exact_resume(build_miqd<alg::Miqd<MaMuJoCo>>); }
  SUBCASE("MiqdEpisodeDescriptor") {
    check_exact_resume(build_miqd<alg::MiqdEpisodeDescriptor<MaMuJoCo>>);
  }
  SUBCASE("MiqdNoMutualInformation") {
    check_exact_resume(build_miqd<alg::MiqdNoMutualInformation<MaMuJoCo>>);
  }
  SUBCASE("MiqdRandomPolicies") {
    check_exact_resume(build_miqd<alg::MiqdRandomPolicies<MaMuJoCo>>);
  }
}
