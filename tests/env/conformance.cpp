#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>

#include "env/conformance.hpp"
#include "support/seed.hpp"

using miqd::env::CoopPoint;
using miqd::env::CoopPointFeature;

TEST_CASE("CoopPoint: Environment conformance, several shapes") {
  miqd::test::check_environment_conformance(CoopPoint{}, miqd::test::seed(), 60);
  miqd::test::check_environment_conformance(
      CoopPoint({.num_agents = 3, .dims_per_agent = 2, .episode_length = 10}),
      miqd::test::seed(), 40);
  miqd::test::check_environment_conformance(
      CoopPoint({.num_agents = 1, .feature = CoopPointFeature::upper_half}),
      miqd::test::seed(), 40);
  // A small box: random steps terminate often, so resets mid-run are exercised.
  miqd::test::check_environment_conformance(
      CoopPoint({.step_size = 0.2, .goal = 0.1, .bound = 0.3}), miqd::test::seed(), 60);
}
