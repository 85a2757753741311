// Tests of the stateless and archive-based intrinsic rewards: None, BdDistance, Novelty.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include "../support/approx.hpp"
#include "../support/seed.hpp"

using miqd::intrinsic::BdDistance;
using miqd::intrinsic::DescriptorSource;
using miqd::intrinsic::None;
using miqd::intrinsic::Novelty;

static_assert(miqd::intrinsic::IntrinsicReward<None<float>>);
static_assert(miqd::intrinsic::IntrinsicReward<BdDistance<float>>);
static_assert(miqd::intrinsic::IntrinsicReward<Novelty<float>>);
static_assert(miqd::intrinsic::IntrinsicReward<Novelty<double>>);
static_assert(!miqd::intrinsic::TrainableIntrinsicReward<None<float>>);
static_assert(!miqd::intrinsic::TrainableIntrinsicReward<Novelty<float>>);

namespace {

miqd::rl::Batch<float> make_batch(std::size_t n, std::size_t feature, std::size_t fragment,
                                  std::size_t episode) {
  miqd::rl::ReplayBufferLayout layout{.state_size = 3, .action_size = 2, .feature_size = feature,
                                      .fragment_descriptor_size = fragment,
                                      .episode_descriptor_size = episode};
  miqd::rl::Batch<float> b;
  b.resize(layout, n);
  b.states.setZero();
  b.actions.setZero();
  b.rewards.setZero();
  b.features.setZero();
  b.fragment_descriptors.setZero();
  b.episode_descriptors.setZero();
  return b;
}

// The k-nearest mean squared distance by sorting every distance (independent of the
// blocked search under test).
double naive_novelty(const Eigen::MatrixXd& archive, const Eigen::VectorXd& q, std::size_t k) {
  std::vector<double> d;
  for (Eigen::Index j = 0; j < archive.cols(); ++j) d.push_back((archive.col(j) - q).squaredNorm());
  std::sort(d.begin(), d.end());
  k = std::min<std::size_t>(k, d.size());
  double s = 0;
  for (std::size_t i = 0; i < k; ++i) s += d[i];
  return s / static_cast<double>(k);
}

}  // namespace

TEST_CASE("None writes zeros and checks the output shape") {
  auto batch = make_batch(4, 1, 0, 0);
  None<float> none;
  Eigen::MatrixXf out = Eigen::MatrixXf::Constant(1, 4, 7.f);
  none.rewards(batch, Eigen::MatrixXf(0, 1), out);
  CHECK(out.isZero());
  Eigen::MatrixXf wrong(1, 3);
  CHECK_THROWS_AS(none.rewards(batch, Eigen::MatrixXf(0, 1), wrong), miqd::DimensionError);
}

TEST_CASE("BdDistance: exp(-||d - d*|| / l) by hand") {
  BdDistance<float> bd({.lengthscale = 5.0});
  Eigen::MatrixXf d(2, 3), t(2, 3), out(1, 3);
  d << 0, 1, 2,
       0, 1, 2;
  t << 3, 1, 2,
       4, 1, -1;
  bd.similarity(d, t, out);
  CHECK(out(0, 0) == doctest::Approx(std::exp(-1.0)));   // distance 5
  CHECK(out(0, 1) == doctest::Approx(1.0));              // d = d*
  CHECK(out(0, 2) == doctest::Approx(std::exp(-0.6)));   // distance 3

  SUBCASE("a single target column is used for every transition") {
    Eigen::MatrixXf one(2, 1);
    one << 3, 4;
    bd.similarity(d, one, out);
    CHECK(out(0, 0) == doctest::Approx(std::exp(-1.0)));
    CHECK(out(0, 1) == doctest::Approx(std::exp(-std::sqrt(4.0 + 9.0) / 5.0)));
    CHECK(out(0, 2) == doctest::Approx(std::exp(-std::sqrt(1.0 + 4.0) / 5.0)));
  }
  SUBCASE("shape errors") {
    Eigen::MatrixXf t3(3, 3), t2(2, 2), o2(1, 2);
    CHECK_THROWS_AS(bd.similarity(d, t3, out), miqd::DimensionError);
    CHECK_THROWS_AS(bd.similarity(d, t2, out), miqd::DimensionError);
    CHECK_THROWS_AS(bd.similarity(d, t, o2), miqd::DimensionError);
  }
  CHECK_THROWS_AS(BdDistance<float>({.lengthscale = 0.0}), miqd::ConfigError);
  CHECK_THROWS_AS(BdDistance<float>({.lengthscale = -1.0}), miqd::ConfigError);
}

TEST_CASE("BdDistance reads the chosen descriptor of a batch; DCG-ME's product with r") {
  auto batch = make_batch(2, 1, 2, 2);
  batch.episode_descriptors << 0, 0,
                               0, 0;
  batch.fragment_descriptors << 3, 0,
                                4, 0;
  batch.rewards << 2, 3;
  Eigen::MatrixXf target = Eigen::MatrixXf::Zero(2, 1);
  Eigen::MatrixXf out(1, 2);

  BdDistance<float>({.lengthscale = 5.0}).rewards(batch, target, out);
  CHECK(out(0, 0) == doctest::Approx(1.0));
  CHECK(out(0, 1) == doctest::Approx(1.0));

  BdDistance<float>({.lengthscale = 5.0, .source = DescriptorSource::fragment}).rewards(batch, target, out);
  CHECK(out(0, 0) == doctest::Approx(std::exp(-1.0)));
  CHECK(out(0, 1) == doctest::Approx(1.0));

  BdDistance<float>({.lengthscale = 5.0, .source = DescriptorSource::fragment, .multiply_extrinsic = true})
      .rewards(batch, target, out);
  CHECK(out(0, 0) == doctest::Approx(2.0 * std::exp(-1.0)));
  CHECK(out(0, 1) == doctest::Approx(3.0));
}

TEST_CASE("Novelty: mean squared distance to the k nearest entries, by hand") {
  Novelty<float> nov(2, {.k = 2, .capacity = 10, .threshold = -1.0});
  Eigen::MatrixXf q(2, 2), out(1, 2);
  q << 0, 1,
       0, 1;
  nov.novelty(q, out);
  CHECK(out.isZero());  // empty archive

  Eigen::MatrixXf a(2, 4);
  a << 0, 1, 0, 3,
       0, 0, 2, 3;
  CHECK(nov.add(a) == 4);
  CHECK(nov.size() == 4);
  nov.novelty(q, out);
  // (0,0): squared distances 0, 1, 4, 18 -> (0 + 1) / 2.
  CHECK(out(0, 0) == doctest::Approx(0.5));
  // (1,1): 2, 1, 2, 8 -> (1 + 2) / 2.
  CHECK(out(0, 1) == doctest::Approx(1.5));

  SUBCASE("scale multiplies, and fewer than k entries average over all of them") {
    Novelty<float> scaled(2, {.k = 10, .capacity = 10, .threshold = -1.0, .scale = 2.0});
    scaled.add(a);
    scaled.novelty(q, out);
    CHECK(out(0, 0) == doctest::Approx(2.0 * (0 + 1 + 4 + 18) / 4.0));
    CHECK(out(0, 1) == doctest::Approx(2.0 * (2 + 1 + 2 + 8) / 4.0));
  }
  SUBCASE("rewards() scores the batch's features and ignores targets") {
    auto batch = make_batch(2, 2, 0, 0);
    batch.features = q;
    Eigen::MatrixXf r(1, 2);
    nov.rewards(batch, Eigen::MatrixXf(0, 1), r);
    CHECK(r(0, 0) == doctest::Approx(0.5));
    CHECK(r(0, 1) == doctest::Approx(1.5));
  }
  SUBCASE("shape errors") {
    Eigen::MatrixXf q3(3, 2), o1(1, 1);
    CHECK_THROWS_AS(nov.novelty(q3, out), miqd::DimensionError);
    CHECK_THROWS_AS(nov.novelty(q, o1), miqd::DimensionError);
    CHECK_THROWS_AS(nov.add(q3), miqd::DimensionError);
  }
}

TEST_CASE("Novelty: blocked k-nearest search equals sorting every distance") {
  miqd::Rng rng(miqd::test::seed());
  // 5000 entries of 3 floats span several 16 KiB blocks.
  Novelty<float> nov(3, {.k = 5, .capacity = 5000, .threshold = -1.0});
  Eigen::MatrixXf a(3, 5000);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  nov.add(a);
  Eigen::MatrixXf q(3, 20), out(1, 20);
  for (Eigen::Index i = 0; i < q.size(); ++i) q.data()[i] = static_cast<float>(rng.uniform(-1.2, 1.2));
  nov.novelty(q, out);
  const Eigen::MatrixXd ad = a.cast<double>();
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    const double expected = naive_novelty(ad, q.col(i).cast<double>(), 5);
    // Relative: the values are about 1e-2, and float squared distances are good to ~1e-6.
    CHECK(out(0, i) == miqd::test::rel(expected, 1e-5));
  }
}

TEST_CASE("Novelty: FIFO capacity drops the oldest entry") {
  Novelty<float> nov(1, {.k = 1, .capacity = 3, .threshold = -1.0});
  Eigen::MatrixXf a(1, 5);
  a << 1, 2, 3, 4, 5;
  CHECK(nov.add(a) == 5);
  CHECK(nov.size() == 3);
  CHECK(nov.head() == 2);
  CHECK(nov.entries()(0, 0) == 4.f);
  CHECK(nov.entries()(1, 0) == 5.f);
  CHECK(nov.entries()(2, 0) == 3.f);
  Eigen::MatrixXf q(1, 1), out(1, 1);
  q << 1;
  nov.novelty(q, out);
  CHECK(out(0, 0) == doctest::Approx(4.0));  // 1 and 2 are gone; nearest is 3
}

TEST_CASE("Novelty: the add rule rejects descriptors within the threshold, batch included") {
  Novelty<float> nov(2, {.k = 1, .capacity = 10, .threshold = 0.5});
  Eigen::MatrixXf a(2, 6);
  a << 0, 0.3f, 1, 1,    1,    0,
       0, 0,    0, 0.4f, 0.6f, 0;
  // (0,0) in; (0.3,0) at 0.3 out; (1,0) in; (1,0.4) at 0.4 out; (1,0.6) at 0.6 in;
  // the repeated (0,0) is out (it meets the first one, accepted in the same call).
  CHECK(nov.add(a) == 3);
  CHECK(nov.size() == 3);
  CHECK(nov.entries()(2, 0) == 1.f);
  CHECK(nov.entries()(2, 1) == 0.6f);
  CHECK_THROWS_AS(Novelty<float>(0), miqd::ConfigError);
  CHECK_THROWS_AS(Novelty<float>(2, {.k = 0}), miqd::ConfigError);
  CHECK_THROWS_AS(Novelty<float>(2, {.capacity = 0}), miqd::ConfigError);
}

TEST_CASE("Novelty: save and load round trip; truncated or corrupted records are refused") {
  Novelty<float> nov(2, {.k = 3, .capacity = 4, .threshold = -1.0, .scale = 1.5});
  Eigen::MatrixXf a(2, 6);
  a << 0, 1, 2, 3, 4, 5,
       5, 4, 3, 2, 1, 0;
  nov.add(a);
  std::stringstream ss;
  nov.save(ss);
  const std::string bytes = ss.str();

  Novelty<float> back(1);
  std::stringstream in(bytes);
  back.load(in);
  CHECK(back.dim() == 2);
  CHECK(back.size() == 4);
  CHECK(back.head() == nov.head());
  CHECK(back.params().k == 3);
  CHECK(back.params().scale == 1.5);
  Eigen::MatrixXf q(2, 3), o1(1, 3), o2(1, 3);
  q << 0, 2.5f, 9,
       0, 1, -1;
  nov.novelty(q, o1);
  back.novelty(q, o2);
  CHECK(o1 == o2);
  Eigen::MatrixXf more(2, 1);
  more << 7, 7;
  nov.add(more);
  back.add(more);
  CHECK(nov.entries() == back.entries());

  for (std::size_t cut : {std::size_t{0}, std::size_t{10}, std::size_t{30}, bytes.size() - 1}) {
    std::stringstream t(bytes.substr(0, cut));
    Novelty<float> victim(2);
    CHECK_THROWS_AS(victim.load(t), miqd::FormatError);
    CHECK(victim.size() == 0);
  }
  std::string bad = bytes;
  bad[bad.size() / 2] = static_cast<char>(bad[bad.size() / 2] ^ 0x10);
  std::stringstream c(bad);
  CHECK_THROWS_AS(back.load(c), miqd::FormatError);
  CHECK(back.size() == 4);
  std::stringstream other(bytes);
  Novelty<double> wrong_type(2);
  CHECK_THROWS_AS(wrong_type.load(other), miqd::FormatError);
}
