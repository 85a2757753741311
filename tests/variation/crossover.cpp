#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/variation/concepts.hpp>
#include <miqd/variation/gaussian.hpp>
#include <miqd/variation/iso_line.hpp>
#include <miqd/variation/team_crossover.hpp>

#include <algorithm>
#include <vector>

#include "support/seed.hpp"

using miqd::variation::TeamCrossover;
using miqd::variation::TeamCrossoverParams;

static_assert(miqd::variation::Variation<TeamCrossover>);
static_assert(miqd::variation::Variation<miqd::variation::IsoLine>);
static_assert(miqd::variation::Variation<miqd::variation::Gaussian>);
static_assert(miqd::variation::Mutation<miqd::variation::Gaussian>);

namespace {

const std::vector<std::size_t> kOffsets{0, 3, 4, 9, 11};  // agents of 3, 1, 5 and 2 parameters

std::vector<float> team(float base) {
  std::vector<float> t(11);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = base + static_cast<float>(i);
  return t;
}

bool slice_equal(const std::vector<float>& a, const std::vector<float>& b, std::size_t agent) {
  return std::equal(a.begin() + static_cast<std::ptrdiff_t>(kOffsets[agent]),
                    a.begin() + static_cast<std::ptrdiff_t>(kOffsets[agent + 1]),
                    b.begin() + static_cast<std::ptrdiff_t>(kOffsets[agent]));
}

}  // namespace

TEST_CASE("Team crossover: whole agents, and the two children hold each parent slice once") {
  miqd::Rng rng(miqd::test::seed());
  const TeamCrossover crossover(kOffsets);
  CHECK(crossover.num_agents() == 4);
  CHECK(crossover.team_size() == 11);
  const auto x = team(100.0f), y = team(200.0f);
  std::vector<float> c1(11), c2(11);
  std::vector<int> from_y(4, 0);
  const int trials = 4000;
  for (int trial = 0; trial < trials; ++trial) {
    crossover.cross(rng, x, y, c1, c2);
    std::size_t taken_from_y = 0;
    for (std::size_t a = 0; a < 4; ++a) {
      const bool c1x = slice_equal(c1, x, a), c1y = slice_equal(c1, y, a);
      const bool c2x = slice_equal(c2, x, a), c2y = slice_equal(c2, y, a);
      // Each agent slice of a child is that agent's slice of exactly one parent, and the
      // other child has the other parent's.
      REQUIRE(c1x != c1y);
      REQUIRE(c2x != c2y);
      REQUIRE(c1x == c2y);
      from_y[a] += c1y ? 1 : 0;
      taken_from_y += c1y ? 1 : 0;
    }
    // ensure_mixed: never a copy of a parent.
    CHECK(taken_from_y > 0);
    CHECK(taken_from_y < 4);
  }
  // By symmetry each agent is exchanged with probability 1/2 (binomial sd ~ 32 of 4000).
  for (int a = 0; a < 4; ++a) {
    CHECK(from_y[a] > trials / 2 - 160);
    CHECK(from_y[a] < trials / 2 + 160);
  }
}

TEST_CASE("Team crossover: explicit exchange set, vary() equals child 1, in place") {
  const TeamCrossover crossover(kOffsets);
  const auto x = team(100.0f), y = team(200.0f);
  std::vector<float> c1(11), c2(11);
  const std::vector<std::uint8_t> swaps{0, 1, 0, 1};
  crossover.cross(x, y, swaps, c1, c2);
  const std::vector<float> want1{100, 101, 102, 203, 104, 105, 106, 107, 108, 209, 210};
  const std::vector<float> want2{200, 201, 202, 103, 204, 205, 206, 207, 208, 109, 110};
  CHECK(c1 == want1);
  CHECK(c2 == want2);

  miqd::Rng r1(7), r2(7);
  std::vector<float> d1(11), d2(11), v(11);
  crossover.cross(r1, x, y, d1, d2);
  crossover.vary(r2, x, y, v);
  CHECK(v == d1);
  std::vector<float> in_place = x;
  miqd::Rng r3(7);
  crossover.vary(r3, in_place, y, in_place);
  CHECK(in_place == d1);
}

TEST_CASE("Team crossover: swap probability 0 and 1 without mixing; one agent; bad input") {
  const auto x = team(100.0f), y = team(200.0f);
  std::vector<float> c1(11), c2(11);
  miqd::Rng rng(1);
  TeamCrossover never(kOffsets, TeamCrossoverParams{.swap_probability = 0.0, .ensure_mixed = false});
  never.cross(rng, x, y, c1, c2);
  CHECK(c1 == x);
  CHECK(c2 == y);
  TeamCrossover always(kOffsets, TeamCrossoverParams{.swap_probability = 1.0, .ensure_mixed = false});
  always.cross(rng, x, y, c1, c2);
  CHECK(c1 == y);
  CHECK(c2 == x);
  // With mixing on, probability 0 still exchanges exactly one agent.
  TeamCrossover mixed(kOffsets, TeamCrossoverParams{.swap_probability = 0.0});
  mixed.cross(rng, x, y, c1, c2);
  int exchanged = 0;
  for (std::size_t a = 0; a < 4; ++a) exchanged += slice_equal(c1, y, a) ? 1 : 0;
  CHECK(exchanged == 1);

  const std::vector<std::size_t> one{0, 11};
  TeamCrossover single(one);
  single.cross(rng, x, y, c1, c2);
  CHECK(((c1 == x && c2 == y) || (c1 == y && c2 == x)));

  std::vector<float> short_child(10);
  CHECK_THROWS_AS(mixed.cross(rng, x, y, short_child, c2), miqd::DimensionError);
  CHECK_THROWS_AS(TeamCrossover(std::vector<std::size_t>{0}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamCrossover(std::vector<std::size_t>{1, 4}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamCrossover(std::vector<std::size_t>{0, 4, 4}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamCrossover(kOffsets, TeamCrossoverParams{.swap_probability = 1.5}),
                  miqd::ConfigError);
}
