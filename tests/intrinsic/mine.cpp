// Tests of intrinsic::Mine: DV gradients against finite differences, the bias-corrected
// training step against a hand-assembled Adam step, the Gaussian closed form
// I = -(d/2) log(1 - rho^2), matched-versus-mismatched rewards and checkpoints.
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include "../support/approx.hpp"
#include "../support/seed.hpp"

using miqd::intrinsic::Mine;
using miqd::intrinsic::MineParams;

static_assert(miqd::intrinsic::IntrinsicReward<Mine<float>>);
static_assert(miqd::intrinsic::TrainableIntrinsicReward<Mine<float>>);
static_assert(miqd::intrinsic::TrainableIntrinsicReward<Mine<double>>);

namespace {

template <class T>
miqd::MatrixX<T> normal_matrix(Eigen::Index rows, Eigen::Index cols, miqd::Rng& rng) {
  miqd::MatrixX<T> m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.normal());
  return m;
}

// x ~ N(0, I_d), z = rho x + sqrt(1 - rho^2) e: per-component correlation rho.
void gaussian_pairs(std::size_t d, double rho, Eigen::Index n, miqd::Rng& rng, Eigen::MatrixXf& x,
                    Eigen::MatrixXf& z) {
  const auto rows = static_cast<Eigen::Index>(d);
  x = normal_matrix<float>(rows, n, rng);
  const Eigen::MatrixXf e = normal_matrix<float>(rows, n, rng);
  z = static_cast<float>(rho) * x + static_cast<float>(std::sqrt(1 - rho * rho)) * e;
}

double gaussian_mi(std::size_t d, double rho) {
  return -0.5 * static_cast<double>(d) * std::log(1 - rho * rho);
}

// Trains on fresh batches and returns the DV estimate on a large held-out sample.
double train_and_estimate(std::size_t d, double rho, std::size_t steps, miqd::Rng& rng,
                          const MineParams& params) {
  Mine<float> mine(d, d, rng, params);
  Eigen::MatrixXf x, z;
  for (std::size_t s = 0; s < steps; ++s) {
    gaussian_pairs(d, rho, static_cast<Eigen::Index>(params.batch_size), rng, x, z);
    mine.train(x, z, rng);
  }
  gaussian_pairs(d, rho, 20000, rng, x, z);
  return mine.estimate(x, z, rng);
}

}  // namespace

TEST_CASE("Mine: the DV gradient matches central finite differences (double)") {
  miqd::Rng rng(miqd::test::seed());
  Mine<double> mine(2, 1, rng, {.hidden = {5, 4}});
  const Eigen::MatrixXd x = normal_matrix<double>(2, 7, rng);
  const Eigen::MatrixXd z = normal_matrix<double>(1, 7, rng);
  const std::vector<std::size_t> perm = {3, 0, 6, 1, 5, 2, 4};
  const std::size_t np = mine.network().num_parameters();

  for (const bool corrected : {false, true}) {
    CAPTURE(corrected);
    // The bias-corrected surrogate E_joint[T] - E_marg[exp T] / m with a fixed log m.
    const double log_den = 0.3;
    auto objective = [&] {
      const auto t = mine.dv_terms(x, z, perm);
      return corrected ? t.joint_mean - std::exp(t.log_mean_exp_marginal - log_den) : t.bound();
    };
    Eigen::VectorXd grad(static_cast<Eigen::Index>(np));
    std::span<double> g(grad.data(), np);
    if (corrected) {
      mine.gradient(x, z, perm, g, log_den);
    } else {
      mine.gradient(x, z, perm, g);
    }
    auto theta = mine.network().parameters();
    const double h = 1e-6;
    double worst = 0;
    for (std::size_t p = 0; p < np; ++p) {
      const auto i = static_cast<Eigen::Index>(p);
      const double keep = theta(i);
      theta(i) = keep + h;
      const double up = objective();
      theta(i) = keep - h;
      const double down = objective();
      theta(i) = keep;
      const double fd = (up - down) / (2 * h);
      worst = std::max(worst, std::abs(fd - grad(i)) / std::max(1.0, std::abs(fd)));
    }
    CHECK(worst < 1e-6);
    CHECK(grad.norm() > 1e-3);  // the check is not vacuous
  }
}

TEST_CASE("Mine: train() is Adam on the bias-corrected gradient with the running mean") {
  miqd::Rng rng(miqd::test::seed() + 1);
  const MineParams params{.hidden = {6}, .lr = 1e-2, .alpha = 0.5};
  Mine<double> mine(2, 2, rng, params);
  Mine<double> manual = mine;
  miqd::nn::Adam<double> adam(manual.network().num_parameters(), {.lr = params.lr});
  Eigen::VectorXd g(static_cast<Eigen::Index>(manual.network().num_parameters()));
  std::span<double> gs(g.data(), static_cast<std::size_t>(g.size()));

  double expected_log_mean = 0;
  for (int step = 0; step < 3; ++step) {
    const Eigen::MatrixXd x = normal_matrix<double>(2, 16, rng);
    const Eigen::MatrixXd z = x + 0.5 * normal_matrix<double>(2, 16, rng);
    miqd::Rng shuffle(miqd::test::seed() + 100 + static_cast<std::uint64_t>(step));
    miqd::Rng shuffle_copy = shuffle;
    std::vector<std::size_t> perm;
    miqd::intrinsic::detail::shuffle_permutation(perm, 16, shuffle_copy);

    const auto t = manual.dv_terms(x, z, perm);
    expected_log_mean = step == 0 ? t.log_mean_exp_marginal
                                  : std::log(0.5 * std::exp(expected_log_mean) +
                                             0.5 * std::exp(t.log_mean_exp_marginal));
    manual.gradient(x, z, perm, gs, expected_log_mean);
    g = -g;
    adam.step(manual.network().parameter_span(), g);

    const double bound = mine.train(x, z, shuffle);
    CHECK(bound == doctest::Approx(t.bound()).epsilon(1e-12));
    CHECK(mine.log_running_mean() == doctest::Approx(expected_log_mean).epsilon(1e-12));
    CHECK(mine.steps() == static_cast<std::uint64_t>(step + 1));
    const double diff = (mine.network().parameters() - manual.network().parameters()).cwiseAbs().maxCoeff();
    CHECK(diff < 1e-12);
  }
}

TEST_CASE("Mine: log-mean-exp and the running mean stay finite for large statistics") {
  miqd::Rng rng(miqd::test::seed() + 2);
  Mine<float> mine(1, 1, rng, {.hidden = {4}, .lr = 1e-3});
  // Shift the output bias so that T is about 200: exp(T) overflows float (and exp(800)
  // would overflow double), the factored forms do not.
  auto& net = mine.network();
  net.bias(net.layout().num_layers() - 1)(0) = 200.f;
  const Eigen::MatrixXf x = normal_matrix<float>(1, 32, rng);
  const Eigen::MatrixXf z = normal_matrix<float>(1, 32, rng);
  const double est = mine.train(x, z, rng);
  CHECK(std::isfinite(est));
  CHECK(std::abs(est) < 5.0);  // the offset cancels between the two terms
  CHECK(mine.log_running_mean() > 150.0);
  Eigen::MatrixXf r(1, 32);
  mine.reward(x, z, r);
  CHECK(r.allFinite());
  CHECK(std::abs(r.mean()) < 5.0f);
}

TEST_CASE("Mine estimates the Gaussian mutual information (d = 1, quick)") {
  miqd::Rng rng(miqd::test::seed() + 3);
  const MineParams params{.hidden = {32, 32}, .lr = 1e-3, .batch_size = 256};
  const double truth = gaussian_mi(1, 0.8);  // 0.511 nats
  const double est = train_and_estimate(1, 0.8, 1500, rng, params);
  CAPTURE(est);
  // A DV estimate from a finite network undershoots a little, and the held-out sample
  // (n = 20000) adds noise of about 0.01 nats; seeds seen land within 3%, so 10% leaves
  // room without letting a wrong estimator (e.g. a sign error in the marginal term) pass.
  CHECK(est > 0.9 * truth);
  CHECK(est < 1.1 * truth);

  const double independent = train_and_estimate(1, 0.0, 500, rng, params);
  CAPTURE(independent);
  CHECK(std::abs(independent) < 0.05);
}

TEST_SUITE("slow") {
TEST_CASE("Mine estimates the Gaussian mutual information (d = 2)") {
  miqd::Rng rng(miqd::test::seed() + 4);
  const MineParams params{.hidden = {64, 64}, .lr = 1e-3, .batch_size = 256};
  const double truth = gaussian_mi(2, 0.8);  // 1.022 nats
  const double est = train_and_estimate(2, 0.8, 4000, rng, params);
  CAPTURE(est);
  CHECK(est > 0.9 * truth);
  CHECK(est < 1.1 * truth);
  const double independent = train_and_estimate(2, 0.0, 1000, rng, params);
  CAPTURE(independent);
  CHECK(std::abs(independent) < 0.05);
}
}

namespace {
// A replay batch whose fragment descriptor depends on the state and the action.
void fill_batch(miqd::rl::Batch<float>& b, Eigen::Index n, miqd::Rng& rng) {
  miqd::rl::ReplayBufferLayout layout{.state_size = 1, .action_size = 1,
                                      .fragment_descriptor_size = 1};
  b.resize(layout, static_cast<std::size_t>(n));
  b.states = normal_matrix<float>(1, n, rng);
  b.actions = normal_matrix<float>(1, n, rng);
  const Eigen::MatrixXf e = normal_matrix<float>(1, n, rng);
  b.fragment_descriptors = 0.8f * (b.states + b.actions) / std::sqrt(2.f) + 0.6f * e;
}
}  // namespace

TEST_CASE("Mine: after training, matched (s, u, fd) pairs earn more than mismatched ones") {
  miqd::Rng rng(miqd::test::seed() + 5);
  Mine<float> mine(2, 1, rng, {.hidden = {32, 32}, .lr = 1e-3, .batch_size = 256});
  miqd::rl::Batch<float> batch;
  for (int s = 0; s < 1000; ++s) {
    fill_batch(batch, 256, rng);
    mine.train(batch, rng);
  }
  fill_batch(batch, 4000, rng);
  Eigen::MatrixXf matched(1, 4000), mismatched(1, 4000);
  mine.rewards(batch, batch.fragment_descriptors, matched);
  Eigen::MatrixXf shuffled = batch.fragment_descriptors;
  std::vector<std::size_t> perm;
  miqd::intrinsic::detail::shuffle_permutation(perm, 4000, rng);
  for (std::size_t i = 0; i < 4000; ++i) {
    shuffled(0, static_cast<Eigen::Index>(i)) = batch.fragment_descriptors(0, static_cast<Eigen::Index>(perm[i]));
  }
  mine.rewards(batch, shuffled, mismatched);
  CAPTURE(matched.mean());
  CAPTURE(mismatched.mean());
  // Ideally E_joint[r] = I = 0.51 and E_marg[r] <= 0 (Jensen); their gap tends to
  // KL(P||Q) + KL(Q||P) = rho^2 / (1 - rho^2) = 1.78 nats.
  CHECK(matched.mean() > 0.3f);
  CHECK(mismatched.mean() < 0.0f);
  CHECK(matched.mean() - mismatched.mean() > 0.8f);
  // The DV estimate on a held-out sample of 20000 (whose own noise is about 0.01 nats):
  // over 40 seeds it landed at 0.986 +- 0.013 of the truth (worst 0.946), so 10 % relative
  // is more than 4 of those sds and still rejects a biased estimator.
  miqd::rl::Batch<float> held_out;
  fill_batch(held_out, 20000, rng);
  CHECK(mine.estimate(held_out, rng) == miqd::test::rel(gaussian_mi(1, 0.8), 0.1));

  SUBCASE("a single target column is used for every transition") {
    Eigen::MatrixXf one(1, 1), many = Eigen::MatrixXf::Constant(1, 4000, 0.7f);
    one << 0.7f;
    Eigen::MatrixXf a(1, 4000), b(1, 4000);
    mine.rewards(batch, one, a);
    mine.rewards(batch, many, b);
    CHECK(a == b);
  }
}

TEST_CASE("Mine: shape and configuration errors") {
  miqd::Rng rng(1);
  CHECK_THROWS_AS(Mine<float>(0, 1, rng), miqd::ConfigError);
  CHECK_THROWS_AS(Mine<float>(1, 0, rng), miqd::ConfigError);
  CHECK_THROWS_AS(Mine<float>(1, 1, rng, {.hidden = {}}), miqd::ConfigError);
  CHECK_THROWS_AS(Mine<float>(1, 1, rng, {.alpha = 0.0}), miqd::ConfigError);
  CHECK_THROWS_AS(Mine<float>(1, 1, rng, {.alpha = 1.5}), miqd::ConfigError);
  CHECK_THROWS_AS(Mine<float>(1, 1, rng, {.lr = -1.0}), miqd::ConfigError);
  Mine<float> mine(2, 1, rng, {.hidden = {4}});
  Eigen::MatrixXf x(2, 5), z(1, 5), bad_x(3, 5), bad_z(1, 4), one(2, 1), out(1, 5), bad_out(1, 4);
  x.setRandom();
  z.setRandom();
  CHECK_THROWS_AS(mine.train(bad_x, z, rng), miqd::DimensionError);
  CHECK_THROWS_AS(mine.train(x, bad_z, rng), miqd::DimensionError);
  CHECK_THROWS_AS(mine.train(one, z.leftCols(1), rng), miqd::DimensionError);  // n < 2
  CHECK_THROWS_AS(mine.reward(x, z, bad_out), miqd::DimensionError);
  CHECK_THROWS_AS(mine.reward(x, bad_z, out), miqd::DimensionError);
  miqd::rl::Batch<float> batch;
  batch.resize({.state_size = 2, .action_size = 1, .fragment_descriptor_size = 1}, 5);
  CHECK_THROWS_AS(mine.train(batch, rng), miqd::DimensionError);  // x would be 3-D
}

TEST_CASE("Mine: save and load round trip; truncated or corrupted records are refused") {
  miqd::Rng rng(miqd::test::seed() + 6);
  Mine<float> mine(2, 1, rng, {.hidden = {8, 8}, .lr = 1e-3, .alpha = 0.1});
  miqd::rl::Batch<float> batch;
  for (int s = 0; s < 5; ++s) {
    fill_batch(batch, 32, rng);
    mine.train(batch, rng);
  }
  std::stringstream ss;
  mine.save(ss);
  const std::string bytes = ss.str();

  miqd::Rng other_rng(99);
  Mine<float> back(5, 3, other_rng);
  std::stringstream in(bytes);
  back.load(in);
  CHECK(back.x_size() == 2);
  CHECK(back.z_size() == 1);
  CHECK(back.params().hidden == std::vector<std::size_t>{8, 8});
  CHECK(back.params().alpha == 0.1);
  CHECK(back.steps() == 5);
  CHECK(back.log_running_mean() == mine.log_running_mean());
  CHECK(back.network().parameters() == mine.network().parameters());

  // Training goes on identically (the Adam moments and step count were restored).
  fill_batch(batch, 32, rng);
  miqd::Rng r1(3), r2(3);
  mine.train(batch, r1);
  back.train(batch, r2);
  CHECK(back.network().parameters() == mine.network().parameters());
  CHECK(back.log_running_mean() == mine.log_running_mean());

  for (std::size_t cut : {std::size_t{0}, std::size_t{20}, bytes.size() / 2, bytes.size() - 1}) {
    CAPTURE(cut);
    std::stringstream t(bytes.substr(0, cut));
    Mine<float> victim(2, 1, other_rng, {.hidden = {8, 8}});
    const Eigen::VectorXf before = victim.network().parameters();
    CHECK_THROWS_AS(victim.load(t), miqd::FormatError);
    CHECK(victim.network().parameters() == before);
    CHECK(victim.steps() == 0);
  }
  std::string bad = bytes;
  bad[bad.size() / 3] = static_cast<char>(bad[bad.size() / 3] ^ 0x01);
  std::stringstream c(bad);
  CHECK_THROWS_AS(back.load(c), miqd::FormatError);
  std::stringstream wrong(bytes);
  Mine<double> wrong_type(2, 1, other_rng, {.hidden = {8, 8}});
  CHECK_THROWS_AS(wrong_type.load(wrong), miqd::FormatError);
}
