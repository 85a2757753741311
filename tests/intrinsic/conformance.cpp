// The semantic requirements of miqd::intrinsic::IntrinsicReward, checked on every shipped
// component: one reward per column, shape errors, determinism, no hidden randomness.
#include <doctest/doctest.h>

#include <cstddef>

#include <Eigen/Core>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include "../support/seed.hpp"

namespace {

constexpr std::size_t kDesc = 2;

miqd::rl::Batch<float> random_batch(std::size_t n, miqd::Rng& rng) {
  miqd::rl::ReplayBufferLayout layout{.state_size = 3, .action_size = 2, .feature_size = kDesc,
                                      .fragment_descriptor_size = kDesc,
                                      .episode_descriptor_size = kDesc};
  miqd::rl::Batch<float> b;
  b.resize(layout, n);
  for (auto* m : {&b.states, &b.actions, &b.rewards, &b.features, &b.fragment_descriptors,
                  &b.episode_descriptors}) {
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = static_cast<float>(rng.uniform());
  }
  return b;
}

// One factory per component, each giving a ready-to-use instance.
struct MakeNone {
  static miqd::intrinsic::None<float> make(miqd::Rng&) { return {}; }
};
struct MakeBd {
  static miqd::intrinsic::BdDistance<float> make(miqd::Rng&) { return {}; }
};
struct MakeNovelty {
  static miqd::intrinsic::Novelty<float> make(miqd::Rng& rng) {
    miqd::intrinsic::Novelty<float> nov(kDesc, {.threshold = -1.0});
    Eigen::MatrixXf a(static_cast<Eigen::Index>(kDesc), 50);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = static_cast<float>(rng.uniform());
    nov.add(a);
    return nov;
  }
};
struct MakeMine {
  static miqd::intrinsic::Mine<float> make(miqd::Rng& rng) {
    miqd::intrinsic::Mine<float> mine(5, kDesc, rng, {.hidden = {8}});
    auto batch = random_batch(16, rng);
    mine.train(batch, rng);
    return mine;
  }
};

}  // namespace

TYPE_TO_STRING(MakeNone);
TYPE_TO_STRING(MakeBd);
TYPE_TO_STRING(MakeNovelty);
TYPE_TO_STRING(MakeMine);

TEST_CASE_TEMPLATE("IntrinsicReward conformance", F, MakeNone, MakeBd, MakeNovelty, MakeMine) {
  miqd::Rng rng(miqd::test::seed());
  auto r = F::make(rng);
  static_assert(miqd::intrinsic::IntrinsicReward<decltype(r)>);
  const auto batch = random_batch(9, rng);
  Eigen::MatrixXf targets(static_cast<Eigen::Index>(kDesc), 9), one(static_cast<Eigen::Index>(kDesc), 1);
  for (Eigen::Index i = 0; i < targets.size(); ++i) targets.data()[i] = static_cast<float>(rng.uniform());
  one = targets.col(4);

  Eigen::MatrixXf a(1, 9), b(1, 9);
  r.rewards(batch, targets, a);
  r.rewards(batch, targets, b);
  CHECK(a.allFinite());
  CHECK(a == b);  // deterministic, and rewards() leaves the state as it was

  // A single target column is the same as that column repeated.
  Eigen::MatrixXf c(1, 9), d(1, 9);
  r.rewards(batch, one, c);
  r.rewards(batch, one.replicate(1, 9), d);
  CHECK(c == d);

  Eigen::MatrixXf wrong_cols(1, 8), wrong_rows(2, 9);
  CHECK_THROWS_AS(r.rewards(batch, targets, wrong_cols), miqd::DimensionError);
  CHECK_THROWS_AS(r.rewards(batch, targets, wrong_rows), miqd::DimensionError);
}
