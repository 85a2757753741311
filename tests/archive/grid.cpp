#include <doctest/doctest.h>

#include <miqd/archive/concepts.hpp>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "support/seed.hpp"

using miqd::archive::Grid;
using miqd::archive::GridParams;
using miqd::archive::InsertStatus;

static_assert(miqd::archive::Archive<Grid>);
static_assert(miqd::archive::Archive<miqd::archive::Cvt>);

namespace {

// A 4x4 grid over [0,1]^2 with 3 floats per solution.
Grid small_grid() { return Grid(GridParams{.cells_per_dim = {4, 4}}, 3); }

// Solution of candidate `tag`: {tag, tag + 0.25, tag + 0.5}.
std::vector<float> solution_of(float tag) { return {tag, tag + 0.25f, tag + 0.5f}; }

struct Batch {
  std::vector<float> solutions;
  std::vector<double> fitness;
  std::vector<float> descriptors;
  void push(float tag, double f, float d0, float d1) {
    for (float x : solution_of(tag)) solutions.push_back(x);
    fitness.push_back(f);
    descriptors.push_back(d0);
    descriptors.push_back(d1);
  }
};

std::vector<InsertStatus> add(Grid& g, const Batch& b) {
  return g.add(b.solutions, b.fitness, b.descriptors);
}

bool same_solution(std::span<const float> s, float tag) {
  const auto expected = solution_of(tag);
  return std::equal(s.begin(), s.end(), expected.begin(), expected.end());
}

}  // namespace

TEST_CASE("Grid: cell indices are row-major with the first dimension most significant") {
  const Grid g = small_grid();
  CHECK(g.capacity() == 16);
  CHECK(g.descriptor_size() == 2);
  CHECK(g.solution_size() == 3);
  const std::vector<float> a{0.1f, 0.6f}, b{0.3f, 0.9f}, c{0.0f, 0.0f}, d{0.76f, 0.26f};
  CHECK(g.cell_of(a) == 0 * 4 + 2);
  CHECK(g.cell_of(b) == 1 * 4 + 3);
  CHECK(g.cell_of(c) == 0);
  CHECK(g.cell_of(d) == 3 * 4 + 1);
  std::vector<std::size_t> coords(2);
  g.tessellation().coordinates(13, coords);
  CHECK(coords == std::vector<std::size_t>{3, 1});
  const auto centre = g.tessellation().centre(13);
  CHECK(centre[0] == doctest::Approx(0.875));
  CHECK(centre[1] == doctest::Approx(0.375));
}

TEST_CASE("Grid: descriptors outside the bounds are clipped to the edge cell") {
  const Grid g = small_grid();
  CHECK(g.cell_of(std::vector<float>{-5.0f, 2.0f}) == 0 * 4 + 3);
  CHECK(g.cell_of(std::vector<float>{1.0f, 1.0f}) == 15);  // the upper bound is in the last bin
  CHECK(g.cell_of(std::vector<float>{0.999f, -1e-4f}) == 12);
  CHECK(g.cell_of(std::vector<float>{1e30f, -1e30f}) == 12);
  // Other bounds.
  const Grid h(GridParams{.cells_per_dim = {10}, .lower = {-2.0}, .upper = {3.0}}, 1);
  CHECK(h.cell_of(std::vector<float>{-2.0f}) == 0);
  CHECK(h.cell_of(std::vector<float>{-1.4f}) == 1);
  CHECK(h.cell_of(std::vector<float>{2.9f}) == 9);
  CHECK(h.cell_of(std::vector<float>{7.0f}) == 9);
}

TEST_CASE("Grid: eq. 4 on hand cases: empty, better, worse, tie") {
  Grid g = small_grid();
  Batch b1;
  b1.push(1.0f, 5.0, 0.1f, 0.1f);  // cell 0, empty
  CHECK(add(g, b1) == std::vector<InsertStatus>{InsertStatus::added});
  CHECK(g.size() == 1);
  CHECK(g.occupied(0));
  CHECK_FALSE(g.occupied(1));
  CHECK(g.fitness(0) == 5.0);
  CHECK(same_solution(g.solution(0), 1.0f));
  CHECK(g.descriptor(0)[0] == 0.1f);

  Batch worse;
  worse.push(2.0f, 4.0, 0.2f, 0.05f);
  CHECK(add(g, worse) == std::vector<InsertStatus>{InsertStatus::rejected});
  Batch tie;
  tie.push(3.0f, 5.0, 0.2f, 0.05f);
  CHECK(add(g, tie) == std::vector<InsertStatus>{InsertStatus::rejected});
  CHECK(same_solution(g.solution(0), 1.0f));
  CHECK(g.descriptor(0)[0] == 0.1f);

  Batch better;
  better.push(4.0f, 5.5, 0.2f, 0.05f);
  CHECK(add(g, better) == std::vector<InsertStatus>{InsertStatus::improved});
  CHECK(g.size() == 1);
  CHECK(g.fitness(0) == 5.5);
  CHECK(same_solution(g.solution(0), 4.0f));
  CHECK(g.descriptor(0)[0] == 0.2f);
  CHECK(g.descriptor(0)[1] == 0.05f);
  // An out-of-bounds descriptor is stored unclipped, in the edge cell.
  Batch outside;
  outside.push(5.0f, 1.0, 2.0f, -1.0f);
  CHECK(add(g, outside) == std::vector<InsertStatus>{InsertStatus::added});
  CHECK(g.occupied(12));
  CHECK(g.descriptor(12)[0] == 2.0f);
  CHECK(g.descriptor(12)[1] == -1.0f);
}

TEST_CASE("Grid: several candidates for one cell in one batch: the best wins, ties to the first") {
  Grid g = small_grid();
  Batch b;
  b.push(1.0f, 1.0, 0.9f, 0.9f);  // cell 15
  b.push(2.0f, 3.0, 0.8f, 0.8f);  // cell 15, best (first of the two 3.0)
  b.push(3.0f, 3.0, 0.95f, 0.99f);  // cell 15, tie with candidate 1: loses
  b.push(4.0f, 2.0, 0.76f, 0.76f);  // cell 15
  b.push(5.0f, 0.5, 0.1f, 0.1f);  // cell 0
  const auto s = add(g, b);
  CHECK(s == std::vector<InsertStatus>{InsertStatus::rejected, InsertStatus::added,
                                       InsertStatus::rejected, InsertStatus::rejected,
                                       InsertStatus::added});
  CHECK(g.size() == 2);
  CHECK(same_solution(g.solution(15), 2.0f));
  CHECK(g.fitness(15) == 3.0);
  CHECK(g.descriptor(15)[0] == 0.8f);

  // Occupied cell (fitness 3): candidates 2.5, 4, 3.5, 4 -> the first 4 improves.
  Batch c;
  c.push(6.0f, 2.5, 0.9f, 0.9f);
  c.push(7.0f, 4.0, 0.9f, 0.9f);
  c.push(8.0f, 3.5, 0.9f, 0.9f);
  c.push(9.0f, 4.0, 0.9f, 0.9f);
  std::vector<InsertStatus> st(4);
  const auto counts = g.add(c.solutions, c.fitness, c.descriptors, st);
  CHECK(st == std::vector<InsertStatus>{InsertStatus::rejected, InsertStatus::improved,
                                        InsertStatus::rejected, InsertStatus::rejected});
  CHECK(counts.added == 0);
  CHECK(counts.improved == 1);
  CHECK(counts.rejected == 3);
  CHECK(same_solution(g.solution(15), 7.0f));
  // The occupied list holds each cell once, in first-fill order.
  CHECK(std::vector<std::size_t>(g.occupied_cells().begin(), g.occupied_cells().end()) ==
        std::vector<std::size_t>{15, 0});
}

TEST_CASE("Grid: add with a report gives each candidate's cell and the elite before the call") {
  Grid g = small_grid();
  Batch a;
  a.push(1.0f, 3.0, 0.9f, 0.9f);  // cell 15, fitness 3
  add(g, a);
  // Two candidates for occupied cell 15 (one beats 3, one does not), two for empty cell 0,
  // one for empty cell 4 (d0 in [0.25, 0.5), d1 in [0, 0.25): row 1, column 0).
  Batch b;
  b.push(2.0f, 2.0, 0.8f, 0.8f);
  b.push(3.0f, 5.0, 0.95f, 0.76f);
  b.push(4.0f, -1.0, 0.1f, 0.1f);
  b.push(5.0f, 0.5, 0.2f, 0.0f);
  b.push(6.0f, 7.0, 0.3f, 0.1f);
  std::vector<InsertStatus> status(5);
  std::vector<std::size_t> cells(5, 99);
  std::vector<double> occupant(5, 99.0);
  const auto counts = g.add(b.solutions, b.fitness, b.descriptors, status, cells, occupant);
  constexpr double none = -std::numeric_limits<double>::infinity();
  CHECK(cells == std::vector<std::size_t>{15, 15, 0, 0, 4});
  // every candidate of cell 15 is measured against the elite of before the call (3), even the
  // one after the winner; empty cells report -infinity
  CHECK(occupant == std::vector<double>{3.0, 3.0, none, none, none});
  CHECK(status == std::vector<InsertStatus>{InsertStatus::rejected, InsertStatus::improved, InsertStatus::rejected,
                                            InsertStatus::added, InsertStatus::added});
  CHECK(counts.improved == 1);
  CHECK(counts.added == 2);
  CHECK(g.fitness(15) == 5.0);
  CHECK(g.fitness(0) == 0.5);
  // the plain add() agrees on a copy of the archive before the batch
  Grid h = small_grid();
  add(h, a);
  CHECK(add(h, b) == status);
  // report spans of another length are refused before anything changes
  std::vector<std::size_t> short_cells(4);
  CHECK_THROWS_AS(g.add(b.solutions, b.fitness, b.descriptors, status, short_cells, occupant), miqd::DimensionError);
}

TEST_CASE("Grid: the archive matches a sequential one-candidate-at-a-time reference") {
  // Random batches with many collisions; the reference applies eq. 4 candidate by candidate,
  // which is what the batch rule (best of the batch, ties to the first) must equal.
  miqd::Rng rng(miqd::test::seed());
  Grid g(GridParams{.cells_per_dim = {3, 2}}, 2);
  std::vector<double> ref_f(6, -std::numeric_limits<double>::infinity());
  std::vector<float> ref_s(6 * 2, 0.0f);
  for (int round = 0; round < 50; ++round) {
    const std::size_t n = 1 + rng.uniform_int(12);
    std::vector<float> sol(n * 2), desc(n * 2);
    std::vector<double> fit(n);
    for (std::size_t i = 0; i < n; ++i) {
      fit[i] = static_cast<double>(rng.uniform_int(8));  // many ties
      desc[i * 2] = static_cast<float>(rng.uniform(-0.2, 1.2));
      desc[i * 2 + 1] = static_cast<float>(rng.uniform(-0.2, 1.2));
      sol[i * 2] = static_cast<float>(round);
      sol[i * 2 + 1] = static_cast<float>(i);
    }
    const auto status = g.add(sol, fit, desc);
    std::vector<int> winners(6, -1);
    std::vector<bool> was_empty(6);
    for (std::size_t c = 0; c < 6; ++c) was_empty[c] = std::isinf(ref_f[c]);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t c = g.cell_of(std::span<const float>(desc).subspan(i * 2, 2));
      if (fit[i] > ref_f[c]) {
        ref_f[c] = fit[i];
        ref_s[c * 2] = sol[i * 2];
        ref_s[c * 2 + 1] = sol[i * 2 + 1];
        winners[c] = static_cast<int>(i);
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t c = g.cell_of(std::span<const float>(desc).subspan(i * 2, 2));
      const InsertStatus expected = winners[c] != static_cast<int>(i) ? InsertStatus::rejected
                                    : was_empty[c]                   ? InsertStatus::added
                                                                     : InsertStatus::improved;
      CHECK(status[i] == expected);
    }
    for (std::size_t c = 0; c < 6; ++c) {
      CHECK(g.occupied(c) == !std::isinf(ref_f[c]));
      CHECK(g.fitness(c) == ref_f[c]);
      if (g.occupied(c)) {
        CHECK(g.solution(c)[0] == ref_s[c * 2]);
        CHECK(g.solution(c)[1] == ref_s[c * 2 + 1]);
      }
    }
  }
}

TEST_CASE("Grid: non-finite input throws NumericError naming the candidate, archive unchanged") {
  Grid g = small_grid();
  Batch b;
  b.push(1.0f, 1.0, 0.1f, 0.1f);
  add(g, b);
  Batch bad;
  bad.push(2.0f, 9.0, 0.1f, 0.1f);
  bad.push(3.0f, 9.0, 0.5f, 0.5f);
  bad.push(4.0f, std::numeric_limits<double>::quiet_NaN(), 0.9f, 0.9f);
  try {
    add(g, bad);
    FAIL("expected NumericError");
  } catch (const miqd::NumericError& e) {
    CHECK(std::string(e.what()).find("candidate 2") != std::string::npos);
  }
  bad.fitness[2] = 1.0;
  bad.descriptors[3] = std::numeric_limits<float>::infinity();
  try {
    add(g, bad);
    FAIL("expected NumericError");
  } catch (const miqd::NumericError& e) {
    CHECK(std::string(e.what()).find("candidate 1") != std::string::npos);
  }
  CHECK(g.size() == 1);
  CHECK(g.fitness(0) == 1.0);
  CHECK(same_solution(g.solution(0), 1.0f));
  CHECK_THROWS_AS((void)g.cell_of(std::vector<float>{NAN, 0.0f}), miqd::NumericError);
}

TEST_CASE("Grid: wrong sizes throw DimensionError; bad parameters throw ConfigError") {
  Grid g = small_grid();
  Batch b;
  b.push(1.0f, 1.0, 0.1f, 0.1f);
  b.solutions.pop_back();
  CHECK_THROWS_AS(add(g, b), miqd::DimensionError);
  Batch c;
  c.push(1.0f, 1.0, 0.1f, 0.1f);
  c.descriptors.push_back(0.0f);
  CHECK_THROWS_AS(add(g, c), miqd::DimensionError);
  CHECK(g.empty());
  CHECK_THROWS_AS((void)g.cell_of(std::vector<float>{0.1f}), miqd::DimensionError);
  CHECK_THROWS_AS((void)g.fitness(16), miqd::DimensionError);
  CHECK_THROWS_AS(Grid(GridParams{}, 3), miqd::ConfigError);
  CHECK_THROWS_AS(Grid(GridParams{.cells_per_dim = {4, 0}}, 3), miqd::ConfigError);
  CHECK_THROWS_AS(Grid(GridParams{.cells_per_dim = {4}, .lower = {1.0}, .upper = {1.0}}, 3),
                  miqd::ConfigError);
  CHECK_THROWS_AS(Grid(GridParams{.cells_per_dim = {4, 4}, .lower = {0.0}}, 3),
                  miqd::ConfigError);
  CHECK_THROWS_AS(Grid(GridParams{.cells_per_dim = {4}}, 0), miqd::ConfigError);
}

TEST_CASE("Grid: clear empties every cell; elites() visits each elite") {
  Grid g = small_grid();
  Batch b;
  b.push(1.0f, 1.0, 0.1f, 0.1f);
  b.push(2.0f, 2.0, 0.9f, 0.9f);
  add(g, b);
  double total = 0.0;
  std::size_t count = 0;
  for (const auto& e : g.elites()) {
    total += e.fitness;
    CHECK(e.solution.size() == 3);
    CHECK(e.descriptor.size() == 2);
    CHECK(g.cell_of(e.descriptor) == e.cell);
    ++count;
  }
  CHECK(count == 2);
  CHECK(total == 3.0);
  g.clear();
  CHECK(g.size() == 0);
  CHECK_FALSE(g.occupied(0));
  CHECK(std::isinf(g.fitness(15)));
  // A cleared cell is filled again as "added", even with a low fitness.
  Batch c;
  c.push(3.0f, -100.0, 0.1f, 0.1f);
  CHECK(add(g, c) == std::vector<InsertStatus>{InsertStatus::added});
}

TEST_CASE("Archive: sample returns only occupied cells, uniformly") {
  miqd::Rng rng(miqd::test::seed());
  Grid g(GridParams{.cells_per_dim = {8, 8}}, 1);
  CHECK_THROWS_AS((void)g.sample(rng, 1), miqd::Error);
  CHECK(g.sample(rng, 0).empty());
  // Occupy 10 cells.
  std::vector<float> sol, desc;
  std::vector<double> fit;
  for (int i = 0; i < 10; ++i) {
    sol.push_back(static_cast<float>(i));
    fit.push_back(1.0);
    desc.push_back(static_cast<float>(i % 8) / 8.0f + 0.01f);
    desc.push_back(static_cast<float>(i / 8 * 3) / 8.0f + 0.01f);
  }
  g.add(sol, fit, desc);
  REQUIRE(g.size() == 10);
  const std::size_t n = 100000;
  const auto draws = g.sample(rng, n);
  CHECK(draws.size() == n);
  std::vector<double> counts(64, 0.0);
  for (auto c : draws) {
    REQUIRE(g.occupied(c));
    counts[c] += 1.0;
  }
  // Pearson chi-square over the 10 occupied cells (9 degrees of freedom): P(X > 33) < 2e-4.
  double chi2 = 0.0;
  const double expected = static_cast<double>(n) / 10.0;
  for (auto c : g.occupied_cells()) chi2 += (counts[c] - expected) * (counts[c] - expected) / expected;
  CHECK(chi2 < 33.0);
  for (auto c : g.occupied_cells()) CHECK(counts[c] > 0.0);
}

TEST_CASE("Archive: nearest(k) equals a brute-force sort by distance") {
  miqd::Rng rng(miqd::test::seed() + 1);
  Grid g(GridParams{.cells_per_dim = {10, 10, 3}}, 1);
  const std::size_t n = 400;
  std::vector<float> sol(n), desc(n * 3);
  std::vector<double> fit(n);
  for (std::size_t i = 0; i < n; ++i) {
    sol[i] = static_cast<float>(i);
    fit[i] = rng.uniform();
    for (int k = 0; k < 3; ++k) desc[i * 3 + k] = static_cast<float>(rng.uniform());
  }
  // Two batches, so that the second replaces some elites' descriptors.
  const std::size_t h = n / 2;
  g.add(std::span<const float>(sol).first(h), std::span<const double>(fit).first(h),
        std::span<const float>(desc).first(h * 3));
  const std::size_t before = g.size();
  const auto st = g.add(std::span<const float>(sol).subspan(h), std::span<const double>(fit).subspan(h),
                        std::span<const float>(desc).subspan(h * 3));
  REQUIRE(std::count(st.begin(), st.end(), InsertStatus::improved) > 10);
  REQUIRE(g.size() > before);
  CHECK(g.nearest(std::vector<float>{0.5f, 0.5f, 0.5f}, 0).empty());
  for (int q = 0; q < 50; ++q) {
    std::vector<float> query(3);
    for (auto& x : query) x = static_cast<float>(rng.uniform(-0.5, 1.5));
    std::vector<std::pair<double, std::size_t>> all;
    for (auto c : g.occupied_cells()) {
      double d2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double diff = static_cast<double>(g.descriptor(c)[k]) - query[k];
        d2 += diff * diff;
      }
      all.emplace_back(d2, c);
    }
    std::sort(all.begin(), all.end());
    for (std::size_t k : {std::size_t{1}, std::size_t{5}, std::size_t{17}}) {
      const auto got = g.nearest(query, k);
      REQUIRE(got.size() == k);
      for (std::size_t i = 0; i < k; ++i) CHECK(got[i] == all[i].second);
    }
  }
  // k larger than the archive returns every elite.
  CHECK(g.nearest(std::vector<float>{0.0f, 0.0f, 0.0f}, 100000).size() == g.size());
}

TEST_CASE("Grid: fractions k/T on a bin edge go to the upper bin, as in exact arithmetic") {
  // Feet-contact descriptors are fractions k/T stored as float; 0.7f is just below 7/10.
  for (std::size_t steps : {250u, 1000u}) {
    for (std::size_t n : {10u, 50u, 100u}) {
      const miqd::archive::GridTessellation grid({.cells_per_dim = {n}});
      for (std::size_t k = 0; k <= steps; ++k) {
        CAPTURE(steps);
        CAPTURE(n);
        CAPTURE(k);
        const std::size_t exact = std::min(n - 1, k * n / steps);  // floor(k n / T), integers
        const float via_double = static_cast<float>(static_cast<double>(k) / static_cast<double>(steps));
        const float via_float = static_cast<float>(k) / static_cast<float>(steps);
        REQUIRE(grid.cell_of(std::vector<float>{via_double}) == exact);
        REQUIRE(grid.cell_of(std::vector<float>{via_float}) == exact);
      }
    }
  }
  // Shifted bounds: edges at -1 + 2 j / n.
  const miqd::archive::GridTessellation shifted({.cells_per_dim = {10}, .lower = {-1.0}, .upper = {1.0}});
  CHECK(shifted.cell_of(std::vector<float>{0.4f}) == 7);
  CHECK(shifted.cell_of(std::vector<float>{-0.6f}) == 2);
  CHECK(shifted.cell_of(std::vector<float>{std::nextafter(-0.6f, -1.0f) - 1e-6f}) == 1);
}
