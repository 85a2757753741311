#include <doctest/doctest.h>

#include <miqd/core/rng.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

TEST_CASE("Rng: equal seeds give equal streams, different seeds differ") {
  miqd::Rng a(1), b(1), c(2);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const auto x = a();
    CHECK(x == b());
    differs |= (x != c());
  }
  CHECK(differs);
}

TEST_CASE("Rng: split is pure and gives distinct children") {
  miqd::Rng root(99);
  const miqd::Rng before = root;
  miqd::Rng c0 = root.split(0), c0b = root.split(0), c1 = root.split(1);
  CHECK(root == before);
  CHECK(c0 == c0b);
  CHECK_FALSE(c0 == c1);
  CHECK(c0() != c1());
}

TEST_CASE("Rng: uniform moments and range") {
  miqd::Rng r(5);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  // Standard error of the mean is sqrt(1/12/n) ~ 6.5e-4; 5 sigma margins.
  CHECK(std::abs(mean - 0.5) < 3.3e-3);
  CHECK(std::abs(var - 1.0 / 12.0) < 2e-3);
}

TEST_CASE("Rng: normal moments") {
  miqd::Rng r(6);
  const int n = 200000;
  double s1 = 0, s2 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = r.normal();
    s1 += z;
    s2 += z * z;
    s4 += z * z * z * z;
  }
  CHECK(std::abs(s1 / n) < 0.012);           // se 1/sqrt(n) = 2.2e-3
  CHECK(std::abs(s2 / n - 1.0) < 0.016);     // se sqrt(2/n) = 3.2e-3
  CHECK(std::abs(s4 / n - 3.0) < 0.11);      // se sqrt(96/n) = 2.2e-2
}

TEST_CASE("Rng: uniform_int is unbiased over a non-power-of-two range") {
  miqd::Rng r(7);
  std::vector<int> counts(6, 0);
  const int n = 60000;
  for (int i = 0; i < n; ++i) ++counts[r.uniform_int(6)];
  for (int c : counts) CHECK(std::abs(c - 10000) < 500);  // sd ~ 91, 5 sigma
}

TEST_CASE("Rng: state round trip") {
  miqd::Rng a(11);
  a();
  miqd::Rng b(0);
  b.set_state(a.state());
  CHECK(a() == b());
}
