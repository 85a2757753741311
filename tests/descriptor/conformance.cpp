// The semantic requirements of miqd::descriptor::StepDescriptor, checked on every shipped
// model: sizes are checked, the output depends only on the episode (whatever was computed
// before: scratch memory does not leak between episodes), and, since the shipped models
// average features (fragments over windows, the episode over all steps), every d_t is a
// convex combination of the episode's features: a constant episode gives its constant,
// and each d_t lies between the smallest and largest feature.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>

#include "support/seed.hpp"

namespace {

constexpr std::size_t kF = 3;

struct Fragments3 {
  static miqd::descriptor::FragmentDescriptor make() { return miqd::descriptor::FragmentDescriptor({.half_window = 3}); }
};
struct Fragments0 {
  static miqd::descriptor::FragmentDescriptor make() { return miqd::descriptor::FragmentDescriptor({.half_window = 0}); }
};
struct Fragments25 {
  static miqd::descriptor::FragmentDescriptor make() { return miqd::descriptor::FragmentDescriptor({.half_window = 25}); }
};
struct Episode {
  static miqd::descriptor::EpisodeDescriptor make() { return {}; }
};

struct EpisodeData {
  std::vector<float> phi, mean;
};

EpisodeData random_episode(std::size_t steps, miqd::Rng& rng) {
  EpisodeData e;
  e.phi.resize(steps * kF);
  for (auto& x : e.phi) x = static_cast<float>(rng.uniform(-1.0, 2.0));
  e.mean.assign(kF, 0.0f);
  for (std::size_t t = 0; t < steps; ++t)
    for (std::size_t k = 0; k < kF; ++k) e.mean[k] += e.phi[t * kF + k] / static_cast<float>(steps);
  return e;
}

template <class D>
std::vector<float> per_step(D& d, const EpisodeData& e) {
  std::vector<float> out(e.phi.size());
  d.per_step(e.phi, kF, e.mean, out);
  return out;
}

}  // namespace

TEST_CASE_TEMPLATE("StepDescriptor conformance", M, Fragments0, Fragments3, Fragments25, Episode) {
  auto d = M::make();
  static_assert(miqd::descriptor::StepDescriptor<decltype(d)>);
  miqd::Rng rng(miqd::test::seed(), 41);

  SUBCASE("sizes that do not fit are refused") {
    const auto e = random_episode(10, rng);
    std::vector<float> out(e.phi.size());
    std::vector<float> short_out(e.phi.size() - 1);
    CHECK_THROWS_AS(d.per_step(e.phi, kF, e.mean, short_out), miqd::DimensionError);
    const std::vector<float> ragged(e.phi.begin(), e.phi.end() - 1);  // not a whole step
    std::vector<float> ragged_out(ragged.size());
    CHECK_THROWS_AS(d.per_step(ragged, kF, e.mean, ragged_out), miqd::DimensionError);
    const std::vector<float> wrong_mean(kF + 1, 0.0f);
    CHECK_THROWS_AS(d.per_step(e.phi, kF, wrong_mean, out), miqd::DimensionError);
    CHECK_THROWS_AS(d.per_step(e.phi, 0, e.mean, out), miqd::DimensionError);
  }

  SUBCASE("the output depends on the episode only, not on what was computed before") {
    const auto e = random_episode(40, rng);
    auto fresh = M::make();
    const auto first = per_step(fresh, e);
    (void)per_step(d, random_episode(200, rng));  // a longer episode through the scratch
    (void)per_step(d, random_episode(1, rng));
    CHECK(per_step(d, e) == first);
  }

  SUBCASE("a constant episode gives its constant at every step") {
    EpisodeData e;
    const float c[kF] = {0.25f, 1.0f, 0.0f};
    for (std::size_t t = 0; t < 30; ++t) e.phi.insert(e.phi.end(), c, c + kF);
    e.mean.assign(c, c + kF);
    const auto out = per_step(d, e);
    for (std::size_t i = 0; i < out.size(); ++i) CHECK(out[i] == doctest::Approx(c[i % kF]).epsilon(1e-6));
  }

  SUBCASE("every d_t lies between the episode's smallest and largest feature") {
    for (const std::size_t steps : {1, 2, 7, 60}) {
      const auto e = random_episode(steps, rng);
      const auto out = per_step(d, e);
      for (std::size_t k = 0; k < kF; ++k) {
        float lo = e.phi[k], hi = e.phi[k];
        for (std::size_t t = 0; t < steps; ++t) {
          lo = std::min(lo, e.phi[t * kF + k]);
          hi = std::max(hi, e.phi[t * kF + k]);
        }
        for (std::size_t t = 0; t < steps; ++t) {
          CHECK(out[t * kF + k] >= lo - 1e-6f);
          CHECK(out[t * kF + k] <= hi + 1e-6f);
        }
      }
    }
  }
}
