#include <doctest/doctest.h>

#include <miqd/archive/grid.hpp>
#include <miqd/archive/metrics.hpp>

#include <cmath>
#include <vector>

using miqd::archive::Grid;
using miqd::archive::GridParams;

TEST_CASE("Metrics: QD-score with offset, coverage, max and mean by hand") {
  Grid g(GridParams{.cells_per_dim = {4, 4}}, 1);
  auto empty = miqd::archive::metrics(g, -5.0);
  CHECK(empty.qd_score == 0.0);
  CHECK(empty.coverage == 0.0);
  CHECK(std::isinf(empty.max_fitness));
  CHECK(empty.max_fitness < 0.0);
  CHECK(std::isnan(empty.mean_fitness));
  CHECK(empty.capacity == 16);

  const std::vector<float> sol{0, 0, 0, 0};
  const std::vector<double> fit{1.0, -2.0, 4.0, 3.0};  // the last one loses to 4.0
  const std::vector<float> desc{0.1f, 0.1f, 0.9f, 0.9f, 0.6f, 0.1f, 0.6f, 0.2f};
  g.add(sol, fit, desc);
  const auto m = miqd::archive::metrics(g, -5.0);
  CHECK(m.size == 3);
  CHECK(m.qd_score == doctest::Approx((1 + 5) + (-2 + 5) + (4 + 5)));
  CHECK(m.coverage == doctest::Approx(3.0 / 16.0));
  CHECK(m.max_fitness == 4.0);
  CHECK(m.mean_fitness == doctest::Approx(1.0));
  CHECK(miqd::archive::qd_score(g) == doctest::Approx(3.0));
  CHECK(miqd::archive::coverage(g) == doctest::Approx(3.0 / 16.0));
  CHECK(miqd::archive::max_fitness(g) == 4.0);
}
