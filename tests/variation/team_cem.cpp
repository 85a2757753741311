#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/variation/team_cem.hpp>

#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "support/approx.hpp"
#include "support/seed.hpp"

using miqd::variation::CemVarianceCentre;
using miqd::variation::TeamCem;
using miqd::variation::TeamCemParams;

TEST_CASE("TeamCem: rank weights log(1+mu) - log(i), normalised, by hand") {
  // mu = 2: log 3 - log 1 = 1.098612, log 3 - log 2 = 0.405465; sum 1.504077.
  const auto w2 = TeamCem::weights(2);
  CHECK(w2[0] == doctest::Approx(1.098612 / 1.504077));
  CHECK(w2[1] == doctest::Approx(0.405465 / 1.504077));
  // mu = 4: log 5 - log i = 1.609438, 0.916291, 0.510826, 0.223144; sum 3.259699.
  const auto w4 = TeamCem::weights(4);
  const double raw[] = {1.609438, 0.916291, 0.510826, 0.223144};
  for (int i = 0; i < 4; ++i) CHECK(w4[i] == doctest::Approx(raw[i] / 3.259699));
  CHECK(TeamCem::weights(1) == std::vector<double>{1.0});
}

TEST_CASE("TeamCem: one update by hand (top half, weighted mean and variance)") {
  // Teams 1, 2, 3, 4 with fitness 1, 4, 3, 2: the top half is team 2 (best), then team 3.
  const std::vector<float> teams{1, 2, 3, 4};
  const std::vector<double> fitness{1, 4, 3, 2};
  const auto w = TeamCem::weights(2);
  const double mean = w[0] * 2 + w[1] * 3;
  {
    TeamCem cem(std::vector<float>{0.0f});
    cem.tell(teams, fitness);
    CHECK(cem.mean()[0] == doctest::Approx(mean));
    // Weighted variance of two points around their weighted mean: w1 w2 (a - b)^2.
    CHECK(cem.variance()[0] == doctest::Approx(w[0] * w[1] * 1.0 + 1e-3));
    // Relative: the default tolerance (about 1e-5 absolute) is 1 % of this value.
    CHECK(cem.noise() == miqd::test::rel(0.95 * 1e-3 + 0.05 * 1e-5, 1e-12));
    CHECK(cem.generation() == 1);
  }
  {
    TeamCem cem(std::vector<float>{0.0f}, TeamCemParams{.centre = CemVarianceCentre::old_mean});
    cem.tell(teams, fitness);
    CHECK(cem.mean()[0] == doctest::Approx(mean));
    CHECK(cem.variance()[0] == doctest::Approx(w[0] * 4.0 + w[1] * 9.0 + 1e-3));
  }
}

TEST_CASE("TeamCem: ask samples N(mean, variance) and is deterministic") {
  miqd::Rng rng(miqd::test::seed());
  const TeamCem cem(std::vector<float>{1.0f, -2.0f}, TeamCemParams{.initial_variance = 0.25});
  const auto s = cem.ask(rng, 20000);
  double m0 = 0, m1 = 0, v0 = 0;
  for (std::size_t i = 0; i < 20000; ++i) {
    m0 += s[2 * i];
    m1 += s[2 * i + 1];
    v0 += (s[2 * i] - 1.0) * (s[2 * i] - 1.0);
  }
  // 4 standard errors of n = 20000 draws of N(., 0.25): sd / sqrt(n) for a mean, and a
  // relative sqrt(2 / n) for a second moment about the true mean.
  const double n = 20000;
  CHECK(std::abs(m0 / n - 1.0) < 4.0 * 0.5 / std::sqrt(n));
  CHECK(std::abs(m1 / n + 2.0) < 4.0 * 0.5 / std::sqrt(n));
  CHECK(v0 / n == miqd::test::rel(0.25, 4.0 * std::sqrt(2.0 / n)));
  miqd::Rng a(5), b(5);
  CHECK(cem.ask(a, 3) == cem.ask(b, 3));
  std::vector<float> odd(3);
  CHECK_THROWS_AS(cem.ask(a, odd), miqd::DimensionError);
}

TEST_CASE("TeamCem: converges on a quadratic") {
  miqd::Rng rng(miqd::test::seed());
  const std::size_t dim = 10;
  std::vector<double> optimum(dim);
  for (auto& c : optimum) c = rng.uniform(-1.0, 1.0);
  for (const auto centre : {CemVarianceCentre::new_mean, CemVarianceCentre::old_mean}) {
    TeamCem cem(std::vector<float>(dim, 0.0f),
                TeamCemParams{.initial_variance = 0.5, .centre = centre});
    const std::size_t pop = 20;
    for (int gen = 0; gen < 200; ++gen) {
      const auto teams = cem.ask(rng, pop);
      std::vector<double> fitness(pop);
      for (std::size_t i = 0; i < pop; ++i) {
        double f = 0.0;
        for (std::size_t j = 0; j < dim; ++j) {
          f -= (teams[i * dim + j] - optimum[j]) * (teams[i * dim + j] - optimum[j]);
        }
        fitness[i] = f;
      }
      cem.tell(teams, fitness);
    }
    double err = 0.0;
    for (std::size_t j = 0; j < dim; ++j) err += std::pow(cem.mean()[j] - optimum[j], 2);
    CHECK(std::sqrt(err) < 0.05);
  }
}

TEST_CASE("TeamCem: bad input") {
  TeamCem cem(std::vector<float>{0.0f, 0.0f});
  const std::vector<float> teams{1, 2, 3, 4};
  CHECK_THROWS_AS(cem.tell(teams, std::vector<double>{1.0}), miqd::DimensionError);
  CHECK_THROWS_AS(cem.tell(teams, std::vector<double>{1.0, std::numeric_limits<double>::quiet_NaN()}),
                  miqd::NumericError);
  CHECK(cem.generation() == 0);
  CHECK(cem.mean()[0] == 0.0);
  CHECK_THROWS_AS(TeamCem(std::vector<float>{}), miqd::ConfigError);
  CHECK_THROWS_AS(TeamCem(std::vector<float>{0.0f}, TeamCemParams{.elite_fraction = 0.0}),
                  miqd::ConfigError);
}

TEST_CASE("team cem: save/load round trip continues identically; damaged records are refused") {
  std::vector<float> mean(6, 0.25f);
  miqd::variation::TeamCem a(mean);
  miqd::Rng rng(9);
  std::vector<float> teams = a.ask(rng, 4);
  a.tell(teams, std::vector<double>{1.0, 3.0, 2.0, 0.5});
  std::stringstream s;
  a.save(s);
  const std::string bytes = s.str();

  miqd::variation::TeamCem b(std::vector<float>(6, 0.0f));
  std::stringstream in(bytes);
  b.load(in);
  CHECK(b.generation() == a.generation());
  CHECK(b.noise() == a.noise());
  for (std::size_t j = 0; j < 6; ++j) {
    CHECK(b.mean()[j] == a.mean()[j]);
    CHECK(b.variance()[j] == a.variance()[j]);
  }
  miqd::Rng r1(3), r2(3);
  CHECK(a.ask(r1, 2) == b.ask(r2, 2));

  miqd::variation::TeamCem c(std::vector<float>(6, 0.0f));
  std::string flipped = bytes;
  flipped[40] ^= 0x10;
  std::stringstream bad(flipped);
  CHECK_THROWS_AS(c.load(bad), miqd::FormatError);
  CHECK(c.generation() == 0);
  CHECK(c.mean()[0] == 0.0);
  std::stringstream truncated(bytes.substr(0, bytes.size() - 9));
  CHECK_THROWS_AS(c.load(truncated), miqd::FormatError);
  miqd::variation::TeamCem d(std::vector<float>(5, 0.0f));
  std::stringstream wrong(bytes);
  CHECK_THROWS_AS(d.load(wrong), miqd::DimensionError);
}
