#include <doctest/doctest.h>

#include <miqd/rl/twin_critic.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "support/approx.hpp"
#include "support/seed.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;
using miqd::rl::CriticActionGradient;
using miqd::rl::TwinCritic;
using miqd::rl::TwinCriticParams;

TwinCriticParams tiny(std::size_t conditioning = 0) {
  TwinCriticParams p;
  p.hidden_sizes = {8, 6};
  p.conditioning_size = conditioning;
  return p;
}

template <class T>
MatrixX<T> random_matrix(Eigen::Index r, Eigen::Index c, miqd::Rng& rng) {
  MatrixX<T> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.uniform(-1, 1));
  return m;
}

// Q of one sample through a head, by a separate single-sample forward on [s; u; d].
template <class T>
T single_q(miqd::nn::Mlp<T>& head, const VectorX<T>& s, const VectorX<T>& u,
           const VectorX<T>& d) {
  VectorX<T> x(s.size() + u.size() + d.size());
  x << s, u, d;
  VectorX<T> y(1);
  head.forward(x, y);
  return y(0);
}

}  // namespace

TEST_CASE("TwinCritic: online and target values match single-sample recomputation") {
  miqd::Rng rng(miqd::test::seed());
  TwinCritic<float> critic(3, 2, tiny(2), rng);
  CHECK(critic.input_size() == 7);
  const auto s = random_matrix<float>(3, 40, rng), u = random_matrix<float>(2, 40, rng),
             d = random_matrix<float>(2, 40, rng);
  // Make the targets differ from the heads, and make min_j pick each head on about half the
  // samples: Q'_1 is centred on its median over the batch and Q'_2 = -Q'_1.
  {
    auto& t1 = critic.target_head(0);
    for (auto& x : t1.parameters()) x += static_cast<float>(rng.uniform(-0.5, 0.5));
    std::vector<float> v;
    for (Eigen::Index i = 0; i < 40; ++i) {
      v.push_back(single_q<float>(t1, s.col(i), u.col(i), d.col(i)));
    }
    std::nth_element(v.begin(), v.begin() + 20, v.end());
    const std::size_t last = t1.layout().num_layers() - 1;
    t1.bias(last)(0) -= v[20] - 1e-3f;
    auto& t2 = critic.target_head(1);
    t2.set_parameters(t1.parameter_span());
    t2.weight(last) *= -1.0f;
    t2.bias(last) *= -1.0f;
  }
  MatrixX<float> q1(1, 40), q2(1, 40), qmin(1, 40);
  critic.q_values(s, u, d, q1, q2);
  critic.target_min_q(s, u, d, qmin);
  int picked_second = 0;
  for (Eigen::Index i = 0; i < 40; ++i) {
    const VectorX<float> si = s.col(i), ui = u.col(i), di = d.col(i);
    CHECK(q1(0, i) == doctest::Approx(single_q(critic.head(0), si, ui, di)).epsilon(1e-5));
    CHECK(q2(0, i) == doctest::Approx(single_q(critic.head(1), si, ui, di)).epsilon(1e-5));
    const float t1 = single_q(critic.target_head(0), si, ui, di);
    const float t2 = single_q(critic.target_head(1), si, ui, di);
    CHECK(qmin(0, i) == doctest::Approx(std::min(t1, t2)).epsilon(1e-5));
    picked_second += t2 < t1;
  }
  CHECK(picked_second > 0);
  CHECK(picked_second < 40);
  MatrixX<float> bad(3, 40);
  CHECK_THROWS_AS(critic.q_values(s, bad, d, q1, q2), miqd::DimensionError);
  CHECK_THROWS_AS(critic.q_values(s, u, MatrixX<float>(), q1, q2), miqd::DimensionError);
}

TEST_CASE("TwinCritic: TD targets by hand") {
  miqd::Rng rng(1);
  TwinCriticParams p = tiny();
  p.gamma = 0.9;
  p.reward_scale = 2.0;
  TwinCritic<double> critic(2, 1, p, rng);
  MatrixX<double> r(1, 3), done(1, 3), v(1, 3), y(1, 3);
  r << 1.0, -0.5, 3.0;
  done << 0.0, 1.0, 0.0;
  v << 10.0, 100.0, -4.0;
  critic.compute_targets(r, done, v, y);
  // y = 2 r + 0.9 (1 - done) v
  CHECK(y(0, 0) == doctest::Approx(2.0 + 9.0));
  CHECK(y(0, 1) == doctest::Approx(-1.0));  // terminal: no bootstrapping
  CHECK(y(0, 2) == doctest::Approx(6.0 - 3.6));
}

TEST_CASE("TwinCritic: Polyak averaging is exact") {
  miqd::Rng rng(2);
  TwinCritic<double> critic(2, 2, tiny(), rng);
  std::vector<VectorX<double>> before;
  for (std::size_t j = 0; j < 2; ++j) {
    auto t = critic.target_head(j).parameters();
    for (Eigen::Index i = 0; i < t.size(); ++i) t(i) = rng.uniform(-2, 2);
    before.emplace_back(t);
  }
  critic.soft_update_targets();  // tau = 0.005
  for (std::size_t j = 0; j < 2; ++j) {
    const VectorX<double> expected =
        0.005 * critic.head(j).parameters() + 0.995 * before[j];
    CHECK((critic.target_head(j).parameters() - expected).cwiseAbs().maxCoeff() < 1e-15);
  }
  critic.soft_update_targets(1.0);
  for (std::size_t j = 0; j < 2; ++j) {
    CHECK(critic.target_head(j).parameters() == critic.head(j).parameters());
  }
}

TEST_CASE("TwinCritic: dQ1/du matches central finite differences") {
  miqd::Rng rng(3);
  TwinCriticParams p = tiny(1);
  p.hidden_activation = miqd::nn::Activation::tanh;  // smooth, so differences are exact-ish
  TwinCritic<double> critic(3, 4, p, rng);
  const auto s = random_matrix<double>(3, 6, rng), u = random_matrix<double>(4, 6, rng),
             d = random_matrix<double>(1, 6, rng);
  CriticActionGradient<double> grad(critic);
  MatrixX<double> g(4, 6);
  const double mean_q = grad.compute(s, u, d, g);
  MatrixX<double> q1(1, 6), q2(1, 6);
  critic.q_values(s, u, d, q1, q2);
  CHECK(mean_q == doctest::Approx(q1.mean()).epsilon(1e-12));
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < 6; ++i) {
    for (Eigen::Index a = 0; a < 4; ++a) {
      MatrixX<double> up = u, dn = u;
      up(a, i) += h;
      dn(a, i) -= h;
      MatrixX<double> qp(1, 6), qm(1, 6);
      critic.q_values(s, up, d, qp, q2);
      critic.q_values(s, dn, d, qm, q2);
      CHECK(g(a, i) == doctest::Approx((qp(0, i) - qm(0, i)) / (2 * h)).epsilon(1e-6));
    }
  }
}

TEST_CASE("TwinCritic: the first Adam step follows the sign of the TD-loss gradient") {
  // Adam's first step is -lr * g / (|g| + eps'), i.e. -lr sign(g): it checks the direction
  // of every parameter gradient against finite differences of the loss.
  miqd::Rng rng(4);
  TwinCriticParams p = tiny();
  p.hidden_activation = miqd::nn::Activation::tanh;
  p.learning_rate = 1e-4;
  TwinCritic<double> critic(2, 2, p, rng);
  const auto s = random_matrix<double>(2, 7, rng), u = random_matrix<double>(2, 7, rng),
             y = random_matrix<double>(1, 7, rng);
  auto loss = [&](TwinCritic<double>& c) {
    MatrixX<double> q1(1, 7), q2(1, 7);
    c.q_values(s, u, MatrixX<double>(), q1, q2);
    return ((q1 - y).squaredNorm() + (q2 - y).squaredNorm()) / 7.0;
  };
  TwinCritic<double> probe = critic;
  const VectorX<double> theta0 = critic.head(1).parameters();
  const double l0 = critic.update(s, u, MatrixX<double>(), y);
  CHECK(l0 == doctest::Approx(loss(probe)).epsilon(1e-12));
  const VectorX<double> delta = critic.head(1).parameters() - theta0;
  int checked = 0;
  for (Eigen::Index i = 0; i < theta0.size(); ++i) {
    auto param = probe.head(1).parameters();
    const double keep = param(i);
    param(i) = keep + 1e-6;
    const double lp = loss(probe);
    param(i) = keep - 1e-6;
    const double lm = loss(probe);
    param(i) = keep;
    const double g = (lp - lm) / 2e-6;
    if (std::abs(g) < 1e-5) continue;
    ++checked;
    // Adam's first step is -lr g / (|g| + eps) exactly (eps = 1e-8); relative, so a flipped
    // sign or a missing step fails.
    CHECK(delta(i) == miqd::test::rel(-1e-4 * g / (std::abs(g) + 1e-8), 1e-6));
  }
  CHECK(checked > static_cast<int>(theta0.size()) / 2);
  CHECK(critic.updates() == 1);
}

TEST_CASE("TwinCritic: the TD loss falls when regressing fixed targets") {
  miqd::Rng rng(miqd::test::seed());
  TwinCriticParams p;
  p.hidden_sizes = {32, 32};
  p.learning_rate = 3e-3;
  TwinCritic<float> critic(3, 2, p, rng);
  const auto s = random_matrix<float>(3, 128, rng), u = random_matrix<float>(2, 128, rng);
  // A smooth function of (s, u) the critic can represent.
  MatrixX<float> y(1, 128);
  for (Eigen::Index i = 0; i < 128; ++i) {
    y(0, i) = std::sin(2 * s(0, i)) + s(1, i) * u(0, i) - u(1, i) * u(1, i);
  }
  const double first = critic.update(s, u, MatrixX<float>(), y);
  double last = first;
  for (int k = 0; k < 400; ++k) last = critic.update(s, u, MatrixX<float>(), y);
  MESSAGE("TD loss " << first << " -> " << last);
  CHECK(last < 0.05 * first);
}

TEST_CASE("TwinCritic: invalid parameters are ConfigErrors") {
  miqd::Rng rng(5);
  TwinCriticParams p = tiny();
  p.tau = 0.0;
  CHECK_THROWS_AS(TwinCritic<float>(2, 2, p, rng), miqd::ConfigError);
  p = tiny();
  p.gamma = 1.5;
  CHECK_THROWS_AS(TwinCritic<float>(2, 2, p, rng), miqd::ConfigError);
  p = tiny();
  p.learning_rate = 0;
  CHECK_THROWS_AS(TwinCritic<float>(2, 2, p, rng), miqd::ConfigError);
  CHECK_THROWS_AS(TwinCritic<float>(2, 0, tiny(), rng), miqd::ConfigError);
}
