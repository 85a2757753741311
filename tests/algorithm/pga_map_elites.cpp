#include <doctest/doctest.h>

#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <sstream>

#include "algorithm/toy_setup.hpp"
#include "support/archives.hpp"

namespace {

using miqd::env::CoopPoint;

using Pga = miqd::algorithm::PgaMapElitesMA<CoopPoint>;

Pga make_pga(std::uint64_t seed, std::size_t threads = 1) {
  return Pga(miqd::test::toy_loop(seed, threads), CoopPoint{}, miqd::test::toy_grid(),
             miqd::algorithm::pga_me_emitters(miqd::test::toy_pg()));
}


}  // namespace

TEST_CASE("PgaMapElitesMA: shares split the batch into GA, PG and the greedy actor") {
  // Without termination every episode lasts exactly 50 steps, so the buffer size is known.
  miqd::env::CoopPointParams task;
  task.terminate_outside = false;
  Pga algo(miqd::test::toy_loop(1), CoopPoint(task), miqd::test::toy_grid(),
           miqd::algorithm::pga_me_emitters(miqd::test::toy_pg()));
  const auto& [ga, pg] = algo.emitters();
  CHECK(algo.emitter_counts() == std::vector<std::size_t>{4, 4});
  algo.initialise();
  // Every transition of the 32 initial 50-step episodes is in the buffer...
  CHECK(pg.buffer().size() == 32 * 50);
  CHECK(pg.last_stats().critic_steps == 0);
  algo.step();
  // ... then the critic trained for its 40 steps and all 8 offspring's episodes were added.
  CHECK(pg.last_stats().critic_steps == 40);
  CHECK(pg.buffer().size() == 40 * 50);
}

TEST_CASE("PgaMapElitesMA: thread count does not change the archive; resume is exact") {
  miqd::test::check_threads_and_resume([](std::size_t threads) { return make_pga(3, threads); });
}
