#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>

#include <algorithm>
#include <vector>

#include "support/seed.hpp"

using miqd::descriptor::episode_descriptor;
using miqd::descriptor::fragment_descriptors;

namespace {

// The definition written out directly: O(T x K x F), truncated windows.
std::vector<double> brute_force(const std::vector<float>& phi, std::size_t f, std::size_t k) {
  const std::size_t steps = phi.size() / f;
  const auto lo = [&](std::size_t t) { return t >= k ? t - k : 0; };
  const auto hi = [&](std::size_t t) { return std::min(steps - 1, t + k); };
  std::vector<double> m(phi.size()), fd(phi.size());
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t j = 0; j < f; ++j) {
      double s = 0.0;
      for (std::size_t u = lo(t); u <= hi(t); ++u) s += phi[u * f + j];
      m[t * f + j] = s / static_cast<double>(hi(t) - lo(t) + 1);
    }
  }
  for (std::size_t t = 0; t < steps; ++t) {
    for (std::size_t j = 0; j < f; ++j) {
      double s = 0.0;
      for (std::size_t u = lo(t); u <= hi(t); ++u) s += m[u * f + j];
      fd[t * f + j] = s / static_cast<double>(hi(t) - lo(t) + 1);
    }
  }
  return fd;
}

}  // namespace

TEST_CASE("Episode descriptor: the mean of phi over the steps (eq. 15)") {
  // Two feet, four steps: foot 0 touches at steps 0, 1, 3; foot 1 at step 2.
  const std::vector<float> phi{1, 0, 1, 0, 0, 1, 1, 0};
  const auto bd = episode_descriptor(phi, 2);
  CHECK(bd[0] == doctest::Approx(0.75));
  CHECK(bd[1] == doctest::Approx(0.25));
  CHECK_THROWS_AS((void)episode_descriptor(phi, 3), miqd::DimensionError);
  CHECK_THROWS_AS((void)episode_descriptor(std::vector<float>{}, 2), miqd::DimensionError);
  CHECK_THROWS_AS((void)episode_descriptor(phi, 0), miqd::DimensionError);
}

TEST_CASE("Fragment descriptor: T = 5, K = 1 worked by hand") {
  // Feature 0 = [1, 0, 0, 1, 1], feature 1 = [0, 1, 1, 1, 0], stored step-major.
  const std::vector<float> phi{1, 0, 0, 1, 0, 1, 1, 1, 1, 0};
  // Level 1, windows [0,1], [0,2], [1,3], [2,4], [3,4]:
  //   m(feature 0) = [1/2, 1/3, 1/3, 2/3, 1],  m(feature 1) = [1/2, 2/3, 1, 2/3, 1/2].
  // Level 2 over the same windows:
  //   fd(feature 0) = [(1/2+1/3)/2, (1/2+1/3+1/3)/3, (1/3+1/3+2/3)/3, (1/3+2/3+1)/3, (2/3+1)/2]
  //                 = [5/12, 7/18, 4/9, 2/3, 5/6]
  //   fd(feature 1) = [(1/2+2/3)/2, (1/2+2/3+1)/3, (2/3+1+2/3)/3, (1+2/3+1/2)/3, (2/3+1/2)/2]
  //                 = [7/12, 13/18, 7/9, 13/18, 7/12]
  const double f0[] = {5.0 / 12, 7.0 / 18, 4.0 / 9, 2.0 / 3, 5.0 / 6};
  const double f1[] = {7.0 / 12, 13.0 / 18, 7.0 / 9, 13.0 / 18, 7.0 / 12};
  const auto fd = fragment_descriptors(phi, 2, 1);
  REQUIRE(fd.size() == 10);
  for (int t = 0; t < 5; ++t) {
    CHECK(fd[t * 2] == doctest::Approx(f0[t]).epsilon(1e-6));
    CHECK(fd[t * 2 + 1] == doctest::Approx(f1[t]).epsilon(1e-6));
  }
}

TEST_CASE("Fragment descriptor: limits K = 0 and K >= T") {
  const std::vector<float> phi{1, 0, 0, 1, 1, 0, 0.5f};
  CHECK(fragment_descriptors(phi, 1, 0) == phi);
  const float mean = episode_descriptor(phi, 1)[0];
  for (std::size_t k : {std::size_t{6}, std::size_t{100}, static_cast<std::size_t>(-1)}) {
    for (float x : fragment_descriptors(phi, 1, k)) CHECK(x == doctest::Approx(mean));
  }
  // A constant feature stays constant, at the edges too (truncated, not zero-padded).
  const std::vector<float> ones(30, 1.0f);
  for (float x : fragment_descriptors(ones, 3, 4)) CHECK(x == doctest::Approx(1.0));
}

TEST_CASE("Fragment descriptor: prefix sums equal the O(T K) definition on random data") {
  miqd::Rng rng(miqd::test::seed());
  miqd::descriptor::FragmentDescriptor reusable({.half_window = 3});
  for (int trial = 0; trial < 30; ++trial) {
    const std::size_t f = 1 + rng.uniform_int(4);
    const std::size_t steps = 1 + rng.uniform_int(120);
    const std::size_t k = rng.uniform_int(20);
    std::vector<float> phi(f * steps);
    for (auto& x : phi) x = rng.bernoulli(0.4) ? 1.0f : static_cast<float>(rng.uniform());
    const auto got = fragment_descriptors(phi, f, k);
    const auto want = brute_force(phi, f, k);
    for (std::size_t i = 0; i < phi.size(); ++i) CHECK(got[i] == doctest::Approx(want[i]).epsilon(1e-5));
    // The reusable component with its own workspace gives the same numbers.
    std::vector<float> again(phi.size());
    reusable.compute(phi, f, again);
    const auto want3 = brute_force(phi, f, 3);
    for (std::size_t i = 0; i < phi.size(); ++i) CHECK(again[i] == doctest::Approx(want3[i]).epsilon(1e-5));
  }
  std::vector<float> out(3);
  std::vector<double> ws;
  CHECK_THROWS_AS(fragment_descriptors(std::vector<float>{1, 2, 3, 4}, 2, 1, out, ws),
                  miqd::DimensionError);
}

TEST_CASE("StepDescriptor parts: fragments per step, or the episode descriptor at every step") {
  // Three steps of two features; K = 1: windows {0,1}, {0,1,2}, {1,2}.
  const std::vector<float> phi = {0, 1, 3, 1, 6, 4};  // phi_0 = (0, 1), phi_1 = (3, 1), phi_2 = (6, 4)
  const std::vector<float> episode = {3, 2};
  std::vector<float> out(6);
  miqd::descriptor::FragmentDescriptor fragments({.half_window = 1});
  fragments.per_step(phi, 2, episode, out);
  // m = (1.5, 1), (3, 2), (4.5, 2.5); fd_0 = mean(m_0, m_1), fd_1 = mean(m_0..m_2), fd_2 = mean(m_1, m_2).
  const std::vector<float> expected = {2.25f, 1.5f, 3.0f, 11.0f / 6, 3.75f, 2.25f};
  for (std::size_t i = 0; i < 6; ++i) CHECK(out[i] == doctest::Approx(expected[i]).epsilon(1e-6).scale(0));
  miqd::descriptor::EpisodeDescriptor whole;
  whole.per_step(phi, 2, episode, out);
  CHECK(out == std::vector<float>{3, 2, 3, 2, 3, 2});
  std::vector<float> wrong(5);
  CHECK_THROWS_AS(whole.per_step(phi, 2, episode, wrong), miqd::DimensionError);
  CHECK_THROWS_AS(whole.per_step(phi, 2, std::vector<float>{1}, out), miqd::DimensionError);
}
