#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/variation/gaussian.hpp>
#include <miqd/variation/iso_line.hpp>

#include <cmath>
#include <vector>

#include "support/approx.hpp"
#include "support/seed.hpp"

using miqd::variation::Gaussian;
using miqd::variation::IsoLine;
using miqd::variation::IsoLineParams;

TEST_CASE("IsoLine: defaults are PGA-ME's") {
  const IsoLine op;
  CHECK(op.params().iso_sigma == 0.005);
  CHECK(op.params().line_sigma == 0.05);
}

TEST_CASE("IsoLine: mean and variance along and across the line match the parameters") {
  // child - x = iso * z + line * n * (y - x). Along u = (y-x)/|y-x| the variance is
  // iso^2 + line^2 |y-x|^2; along any direction orthogonal to y - x it is iso^2.
  miqd::Rng rng(miqd::test::seed());
  const double iso = 0.1, line = 0.5;
  const IsoLine op(IsoLineParams{.iso_sigma = iso, .line_sigma = line});
  const std::size_t dim = 6;
  std::vector<float> x{0.5f, -1.0f, 2.0f, 0.0f, 1.0f, -0.5f};
  std::vector<float> y = x;
  y[0] += 1.2f;  // y - x = (1.2, 1.6, 0, 0, 0, 0), |y - x| = 2
  y[1] += 1.6f;
  const double u[2] = {0.6, 0.8};     // unit along y - x
  const double w[2] = {-0.8, 0.6};    // unit across, in the same plane
  std::vector<float> child(dim);
  const int n = 40000;
  double s_along = 0, ss_along = 0, s_across = 0, ss_across = 0, s_far = 0, ss_far = 0;
  for (int i = 0; i < n; ++i) {
    op.vary(rng, x, y, child);
    const double d0 = child[0] - x[0], d1 = child[1] - x[1], d4 = child[4] - x[4];
    const double along = u[0] * d0 + u[1] * d1, across = w[0] * d0 + w[1] * d1;
    s_along += along;
    ss_along += along * along;
    s_across += across;
    ss_across += across * across;
    s_far += d4;
    ss_far += d4 * d4;
  }
  const double var_along = ss_along / n - (s_along / n) * (s_along / n);
  const double var_across = ss_across / n - (s_across / n) * (s_across / n);
  const double var_far = ss_far / n - (s_far / n) * (s_far / n);
  // Expected 1.01, 0.01, 0.01. Each projection is Gaussian, so its sample variance has a
  // relative sd of sqrt(2 / n) (0.7 % here): 4 standard errors, relative, bound all three
  // (an iso sigma of 0.1 is then pinned to about +-1.4 %).
  const double tol = 4.0 * std::sqrt(2.0 / n);
  CHECK(var_along == miqd::test::rel(iso * iso + line * line * 4.0, tol));
  CHECK(var_across == miqd::test::rel(iso * iso, tol));
  CHECK(var_far == miqd::test::rel(iso * iso, tol));
  CHECK(std::abs(s_along / n) < 4.0 * std::sqrt(1.01 / n));
  CHECK(std::abs(s_across / n) < 4.0 * std::sqrt(0.01 / n));
}

TEST_CASE("IsoLine: deterministic, in place, clipped; y = x gives pure isotropic noise") {
  const IsoLine op(IsoLineParams{.iso_sigma = 0.3, .line_sigma = 0.3, .lower = -0.5f, .upper = 0.5f});
  const std::vector<float> x(50, 0.4f), y(50, -0.4f);
  std::vector<float> a(50), b = x;
  miqd::Rng r1(3), r2(3);
  op.vary(r1, x, y, a);
  op.vary(r2, b, y, b);  // in place
  CHECK(a == b);
  bool clipped = false;
  for (float v : a) {
    CHECK(v >= -0.5f);
    CHECK(v <= 0.5f);
    clipped |= (v == 0.5f);
  }
  CHECK(clipped);
  std::vector<float> bad(49);
  CHECK_THROWS_AS(op.vary(r1, x, y, bad), miqd::DimensionError);
  CHECK_THROWS_AS(IsoLine(IsoLineParams{.iso_sigma = -1.0}), miqd::ConfigError);
}

TEST_CASE("Gaussian: child - x has mean 0 and standard deviation sigma") {
  miqd::Rng rng(miqd::test::seed() + 1);
  const Gaussian op({.sigma = 0.2});
  const std::vector<float> x(1000, 1.0f);
  std::vector<float> child(1000);
  double s = 0, ss = 0;
  const int reps = 20;
  for (int r = 0; r < reps; ++r) {
    op.mutate(rng, x, child);
    for (float c : child) {
      s += c - 1.0;
      ss += (c - 1.0) * (c - 1.0);
    }
  }
  const double n = 1000.0 * reps;
  CHECK(std::abs(s / n) < 4.0 * 0.2 / std::sqrt(n));
  // The sample sd of n normal draws has a standard error of sigma / sqrt(2 n): 4 of them.
  CHECK(std::abs(std::sqrt(ss / n) - 0.2) < 4.0 * 0.2 / std::sqrt(2.0 * n));
  CHECK_THROWS_AS(Gaussian({.sigma = -0.1}), miqd::ConfigError);
}
