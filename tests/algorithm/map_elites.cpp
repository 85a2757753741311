#include <doctest/doctest.h>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "support/seed.hpp"

#include "support/archives.hpp"

namespace {

using Algo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint>;

miqd::algorithm::LoopParams small_params(std::uint64_t seed, std::size_t threads) {
  miqd::algorithm::LoopParams p;
  p.batch_size = 16;
  p.init_teams = 32;
  p.threads = threads;
  p.seed = seed;
  p.actor_hidden = {8};
  // Per step r >= -(s + c) per coordinate (s = 0.05, c = 0.01, 2 coordinates, 50 steps):
  // every return is >= -6, so with this offset every elite adds to the QD-score.
  p.fitness_offset = -6.0;
  return p;
}

Algo make(std::uint64_t seed, std::size_t threads = 1) {
  return Algo(small_params(seed, threads), miqd::env::CoopPoint{},
              miqd::archive::Grid({.cells_per_dim = {10, 10}}, 1));
}


}  // namespace

TEST_CASE("MapElitesMA raises coverage and QD-score on the cooperative point task") {
  Algo algo = make(miqd::test::seed());
  const auto init = algo.initialise();
  CHECK(init.evaluations == 32);
  CHECK(init.added >= 1);
  CHECK(init.added == algo.archive().size());
  double previous_qd = init.metrics.qd_score;
  for (int i = 0; i < 60; ++i) {
    const auto s = algo.step();
    CHECK(s.iteration == static_cast<std::size_t>(i + 1));
    // An elitist archive never loses QD-score (fitness offset makes entries positive).
    CHECK(s.metrics.qd_score >= previous_qd);
    previous_qd = s.metrics.qd_score;
  }
  const auto m = algo.metrics();
  CHECK(algo.evaluations() == 32 + 60 * 16);
  CHECK(m.coverage > init.metrics.coverage * 1.5);
  CHECK(m.qd_score > init.metrics.qd_score * 1.5);
  CHECK(m.max_fitness >= init.metrics.max_fitness);
  // Every elite sits in the cell its descriptor maps to.
  for (auto cell : algo.archive().occupied_cells()) {
    CHECK(algo.archive().cell_of(algo.archive().descriptor(cell)) == cell);
  }
}

TEST_CASE("MapElitesMA: the same seed gives the same archive for 1 and 2 threads") {
  Algo a = make(5, 1), b = make(5, 2);
  a.initialise();
  b.initialise();
  for (int i = 0; i < 10; ++i) {
    a.step();
    b.step();
  }
  CHECK(miqd::test::same_archive(a.archive(), b.archive()));
  Algo c = make(6, 1);
  c.initialise();
  for (int i = 0; i < 10; ++i) c.step();
  CHECK_FALSE(miqd::test::same_archive(a.archive(), c.archive()));
}

TEST_CASE("MapElitesMA: a run resumed from a saved state ends identical to an uninterrupted one") {
  Algo full = make(11);
  full.initialise();
  for (int i = 0; i < 20; ++i) full.step();

  Algo first = make(11);
  first.initialise();
  for (int i = 0; i < 8; ++i) first.step();
  std::stringstream state;
  first.save(state);

  Algo resumed = make(11);
  resumed.load(state);
  CHECK(resumed.iteration() == 8);
  CHECK(resumed.evaluations() == first.evaluations());
  for (int i = 8; i < 20; ++i) resumed.step();
  CHECK(miqd::test::same_archive(full.archive(), resumed.archive()));
}

TEST_CASE("MapElitesMA composes with a CVT archive by changing one template argument") {
  using CvtAlgo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint, miqd::archive::Cvt>;
  CvtAlgo algo(small_params(2, 1), miqd::env::CoopPoint{},
               miqd::archive::Cvt({.num_cells = 50, .dims = 2, .num_samples = 2000}, 1));
  algo.initialise();
  for (int i = 0; i < 10; ++i) algo.step();
  CHECK(algo.archive().size() > 5);
}

TEST_CASE("QdLoop refuses an archive whose descriptor size differs from the environment's") {
  CHECK_THROWS_AS(Algo(small_params(1, 1), miqd::env::CoopPoint{},
                       miqd::archive::Grid({.cells_per_dim = {4, 4, 4}}, 1)),
                  miqd::ConfigError);
}
