#include <doctest/doctest.h>

#include <miqd/archive/cvt.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

#include <algorithm>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "support/seed.hpp"

using miqd::archive::Cvt;
using miqd::archive::CvtParams;
using miqd::archive::CvtTessellation;

namespace {

std::size_t brute_nearest(std::span<const float> centroids, std::size_t dims,
                          std::span<const float> x) {
  double best = std::numeric_limits<double>::infinity();
  std::size_t arg = 0;
  for (std::size_t c = 0; c < centroids.size() / dims; ++c) {
    double d2 = 0.0;
    for (std::size_t k = 0; k < dims; ++k) {
      const double diff = static_cast<double>(centroids[c * dims + k]) - x[k];
      d2 += diff * diff;
    }
    if (d2 < best) {
      best = d2;
      arg = c;
    }
  }
  return arg;
}

// Mean squared distance of fresh uniform points in the box to their nearest centroid.
double quantisation_error(const CvtTessellation& t, std::uint64_t seed) {
  miqd::Rng rng(seed);
  const auto& p = t.params();
  double total = 0.0;
  const int n = 4000;
  std::vector<float> x(p.dims);
  for (int i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < p.dims; ++k) {
      x[k] = static_cast<float>(rng.uniform(p.lower[k], p.upper[k]));
    }
    const auto c = t.centroid(brute_nearest(t.centroids(), p.dims, x));
    for (std::size_t k = 0; k < p.dims; ++k) total += (c[k] - x[k]) * (c[k] - x[k]);
  }
  return total / n;
}

}  // namespace

TEST_CASE("Cvt: the same seed gives the same centroids, another seed others") {
  const CvtParams p{.num_cells = 32, .dims = 2, .num_samples = 2000, .kmeans_iterations = 10,
                    .seed = 5};
  const CvtTessellation a(p), b(p);
  CvtParams q = p;
  q.seed = 6;
  const CvtTessellation c(q);
  CHECK(a == b);
  CHECK(std::vector<float>(a.centroids().begin(), a.centroids().end()) ==
        std::vector<float>(b.centroids().begin(), b.centroids().end()));
  CHECK_FALSE(a == c);
  CHECK(a.centroids().size() == 64);
}

TEST_CASE("Cvt: every centroid lies inside the bounds") {
  const CvtTessellation t(CvtParams{.num_cells = 50, .dims = 3, .lower = {-1.0, 2.0, 0.0},
                                    .upper = {1.0, 5.0, 0.01}, .num_samples = 3000,
                                    .kmeans_iterations = 15, .seed = miqd::test::seed()});
  for (std::size_t c = 0; c < t.num_cells(); ++c) {
    const auto x = t.centroid(c);
    CHECK(x[0] >= -1.0f);
    CHECK(x[0] <= 1.0f);
    CHECK(x[1] >= 2.0f);
    CHECK(x[1] <= 5.0f);
    CHECK(x[2] >= 0.0f);
    CHECK(x[2] <= 0.01f);
  }
}

TEST_CASE("Cvt: k-means lowers the quantisation error below that of the initial centroids") {
  CvtParams p{.num_cells = 40, .dims = 2, .num_samples = 4000, .kmeans_iterations = 0,
              .seed = miqd::test::seed()};
  const CvtTessellation initial(p);
  p.kmeans_iterations = 30;
  const CvtTessellation trained(p);
  const double e0 = quantisation_error(initial, 99);
  const double e1 = quantisation_error(trained, 99);
  CHECK(e1 < 0.85 * e0);
  // A CVT of the unit square with n cells approaches the hexagonal optimum (Gersho's
  // conjecture, proven in 2-D): mean squared distance d * G / n with the hexagon's
  // normalised second moment G = 5 / (36 sqrt(3)) ~ 0.0802, so ~0.1604 / n; the square's
  // boundary makes it a little larger, and nothing can be smaller.
  CHECK(e1 < 1.2 * 0.1604 / 40.0);
  CHECK(e1 > 0.97 * 0.1604 / 40.0);
}

TEST_CASE("Cvt: cell_of is the nearest centroid, inside and outside the bounds") {
  miqd::Rng rng(miqd::test::seed());
  const Cvt archive(CvtParams{.num_cells = 100, .dims = 2, .num_samples = 2000,
                              .kmeans_iterations = 5, .seed = 3},
                    4);
  const auto& t = archive.tessellation();
  CHECK(archive.capacity() == 100);
  for (int i = 0; i < 500; ++i) {
    const std::vector<float> x{static_cast<float>(rng.uniform(-0.5, 1.5)),
                               static_cast<float>(rng.uniform(-0.5, 1.5))};
    CHECK(archive.cell_of(x) == brute_nearest(t.centroids(), 2, x));
  }
}

TEST_CASE("Cvt: insertion follows eq. 4 like the grid") {
  Cvt archive(CvtParams{.num_cells = 8, .dims = 1, .num_samples = 200, .seed = 1}, 2);
  const std::vector<float> d{0.3f, 0.3f, 0.3f};
  const std::vector<double> f{1.0, 2.0, 2.0};
  const std::vector<float> s{1, 1, 2, 2, 3, 3};
  const auto st = archive.add(s, f, d);
  using miqd::archive::InsertStatus;
  CHECK(st == std::vector<InsertStatus>{InsertStatus::rejected, InsertStatus::added,
                                        InsertStatus::rejected});
  CHECK(archive.size() == 1);
  CHECK(archive.solution(archive.cell_of(std::vector<float>{0.3f}))[0] == 2.0f);
}

TEST_CASE("CvtTessellation from given centroids: their cells, a saved copy, bad ones named") {
  // Three centroids in [0, 2] x [0, 1]; a hand-worked nearest for each query.
  const std::vector<float> centroids{0.5f, 0.25f, 1.5f, 0.25f, 1.0f, 0.75f};
  const CvtTessellation t(centroids, 2, {0.0, 0.0}, {2.0, 1.0});
  CHECK(t.num_cells() == 3);
  CHECK(std::vector<float>(t.centroids().begin(), t.centroids().end()) == centroids);
  CHECK(t.params().kmeans_iterations == 0);
  CHECK(t.params().num_samples == 3);
  CHECK(!t.uses_task_box());
  CHECK(t.cell_of(std::vector<float>{0.1f, 0.1f}) == 0);
  CHECK(t.cell_of(std::vector<float>{1.9f, 0.0f}) == 1);
  CHECK(t.cell_of(std::vector<float>{1.0f, 0.9f}) == 2);
  CHECK(t.cell_of(std::vector<float>{1.0f, 0.25f}) == 0);   // equidistant from 0 and 1: the lower
  CHECK(t.cell_of(std::vector<float>{5.0f, -3.0f}) == 1);  // outside the box: an edge cell

  Cvt archive(t, 2);
  const std::vector<float> s{1, 1, 2, 2};
  const std::vector<double> f{1.0, 2.0};
  const std::vector<float> d{0.4f, 0.3f, 1.1f, 0.8f};
  archive.add(s, f, d);
  CHECK(archive.occupied(0));
  CHECK(archive.occupied(2));
  CHECK(!archive.occupied(1));
  // a saved archive keeps the given centroids (nothing recomputes them)
  std::ostringstream os(std::ios::binary);
  archive.write(os);
  std::istringstream is(os.str(), std::ios::binary);
  const Cvt back = Cvt::read(is);
  CHECK(back.tessellation() == t);
  CHECK(back.fitness(2) == 2.0);

  using miqd::ConfigError;
  const std::vector<double> lo{0.0, 0.0}, hi{2.0, 1.0};
  CHECK_THROWS_WITH_AS(CvtTessellation(std::vector<float>{0.5f, 0.25f, 2.5f, 0.5f}, 2, lo, hi),
                       doctest::Contains("centroid 1 component 0"), ConfigError);
  CHECK_THROWS_WITH_AS(CvtTessellation(std::vector<float>{0.5f, std::numeric_limits<float>::quiet_NaN()}, 2, lo, hi),
                       doctest::Contains("centroid 0 component 1"), ConfigError);
  CHECK_THROWS_WITH_AS(CvtTessellation(std::vector<float>{0.5f, 0.25f, 1.0f}, 2, lo, hi),
                       doctest::Contains("3 centroid values"), ConfigError);
  CHECK_THROWS_AS(CvtTessellation(std::vector<float>{}, 2, lo, hi), ConfigError);
  CHECK_THROWS_WITH_AS(CvtTessellation(centroids, 2, {}, {}), doctest::Contains("need their box"), ConfigError);
  CHECK_THROWS_AS(CvtTessellation(centroids, 2, {0.0, 0.0}, {2.0, 0.0}), ConfigError);
  CHECK_THROWS_AS(CvtTessellation(centroids, 0, lo, hi), ConfigError);
}

TEST_CASE("Cvt: bad parameters throw ConfigError") {
  CHECK_THROWS_AS(CvtTessellation(CvtParams{.num_cells = 0}), miqd::ConfigError);
  CHECK_THROWS_AS(CvtTessellation(CvtParams{.num_cells = 10, .dims = 0}), miqd::ConfigError);
  CHECK_THROWS_AS(CvtTessellation(CvtParams{.num_cells = 10, .num_samples = 5}),
                  miqd::ConfigError);
  CHECK_THROWS_AS(CvtTessellation(CvtParams{.num_cells = 10, .dims = 2, .lower = {0.0, 1.0},
                                            .upper = {1.0, 1.0}, .num_samples = 20}),
                  miqd::ConfigError);
}

TEST_CASE("CvtTessellation: progress is reported after each k-means iteration, same centroids") {
  const miqd::archive::CvtParams p{.num_cells = 40, .dims = 3, .num_samples = 4000, .kmeans_iterations = 12, .seed = 9};
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  const miqd::archive::CvtTessellation with(p, [&](std::size_t done, std::size_t total) {
    calls.emplace_back(done, total);
  });
  const miqd::archive::CvtTessellation without(p);
  REQUIRE_FALSE(calls.empty());
  CHECK(calls.size() <= 12);
  for (std::size_t i = 0; i < calls.size(); ++i) {
    CHECK(calls[i].first == i + 1);
    CHECK(calls[i].second == 12);
  }
  const auto a = with.centroids(), b = without.centroids();
  CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
}
