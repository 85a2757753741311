#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/algorithm/miqd.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "algorithm/toy_setup.hpp"
#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;
using Algo = miqd::algorithm::Miqd<CoopPoint>;

Algo make(std::uint64_t seed, std::size_t threads = 1, miqd::env::CoopPointParams task = {}) {
  return Algo(miqd::test::toy_loop(seed, threads), CoopPoint(task), miqd::test::toy_grid(),
              miqd::algorithm::miqd_emitters(miqd::test::toy_miqd()));
}


}  // namespace

TEST_CASE("Miqd: shares, fragment descriptors in the buffer, critic and MINE train") {
  miqd::env::CoopPointParams task;
  task.terminate_outside = false;  // every episode lasts 50 steps
  Algo algo = make(1, 1, task);
  auto& [ga, mi, cem] = algo.emitters();
  CHECK(ga.count(8) == 2);
  CHECK(mi.count(8) == 4);
  CHECK(cem.count(8) == 2);
  algo.initialise();
  REQUIRE(mi.buffer().size() == 32 * 50);
  // The buffer holds fd_t (eqs. 6-7, K = 5) of each step: recompute the first episode's.
  {
    const auto& buf = mi.buffer();
    const auto feats = buf.features();
    const auto fds = buf.fragment_descriptors();
    std::vector<float> phi(2 * 50);
    for (int t = 0; t < 50; ++t)
      for (int f = 0; f < 2; ++f) phi[static_cast<std::size_t>(2 * t + f)] = feats(f, t);
    const auto expected = miqd::descriptor::fragment_descriptors(phi, 2, 5);
    for (int t = 0; t < 50; ++t)
      for (int f = 0; f < 2; ++f)
        CHECK(fds(f, t) == doctest::Approx(expected[static_cast<std::size_t>(2 * t + f)]));
  }
  CHECK(cem.distribution() == nullptr);
  algo.step();
  CHECK(cem.distribution() != nullptr);
  CHECK(cem.distribution()->generation() == 1);
  CHECK(std::isfinite(mi.last_critic_loss()));
  CHECK(std::isfinite(mi.last_mutual_information()));
  CHECK(mi.buffer().size() == 40 * 50);
}

TEST_CASE("Miqd: thread count does not change the archive; resume is exact") {
  miqd::test::check_threads_and_resume([](std::size_t threads) { return make(4, threads); });
}

TEST_CASE("Miqd: a truncated state is refused and the loop keeps its own") {
  Algo a = make(5);
  a.initialise();
  a.step();
  std::stringstream state;
  a.save(state);
  std::string bytes = state.str();
  bytes.resize(bytes.size() - 100);
  std::stringstream truncated(bytes);
  Algo b = make(5);
  b.initialise();
  const double before = b.metrics().qd_score;
  CHECK_THROWS_AS(b.load(truncated), miqd::FormatError);
  CHECK(b.metrics().qd_score == before);
  CHECK(b.iteration() == 0);
  b.step();  // still usable
}

TEST_SUITE("slow") {
TEST_CASE("Miqd raises the QD-score above MapElitesMA for the same evaluations") {
  // Same seeds, batch and evaluation budget (32 + 100 x 8 episodes). Measured over seeds
  // 21-31 at this budget: MIQD ahead of ME on every seed; over 24-31, ME 241 +- 22 and
  // MIQD 301 +- 22 (QD-score, mean +- sd). The mean of 3 seeds then spreads by about 13
  // for each, so a required 10% lead (about 24) sits well inside the measured gap of 60.
  using Me = miqd::algorithm::MapElitesMA<CoopPoint>;
  double me_total = 0, mi_total = 0;
  for (std::uint64_t seed : {21u, 22u, 23u}) {
    Me me(miqd::test::toy_loop(seed), CoopPoint{}, miqd::test::toy_grid());
    me.initialise();
    Algo mi = make(seed);
    mi.initialise();
    for (int i = 0; i < 100; ++i) {
      me.step();
      mi.step();
    }
    CHECK(me.evaluations() == mi.evaluations());
    me_total += me.metrics().qd_score;
    mi_total += mi.metrics().qd_score;
    MESSAGE("seed " << seed << ": ME " << me.metrics().qd_score << ", MIQD " << mi.metrics().qd_score);
  }
  CHECK(mi_total > 1.10 * me_total);
}
}
