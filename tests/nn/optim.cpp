// Optimisers, clipping, Polyak averaging and initialisers against hand-worked values and
// closed forms.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/clip.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/polyak.hpp>
#include <miqd/nn/sgd.hpp>

#include "support/approx.hpp"
#include "support/seed.hpp"

using miqd::nn::Activation;
using miqd::nn::Mlp;

TEST_CASE("Adam: three steps worked out by hand") {
  // lr 0.1, beta1 0.9, beta2 0.999, eps 1e-8; theta0 = (1, -2).
  // Step 1, g = (0.5, 0):  m = (0.05, 0), v = (2.5e-4, 0); m_hat = 0.5, v_hat = 0.25,
  //   theta_0 = 1 - 0.1 * 0.5 / (0.5 + 1e-8) = 0.900000002; theta_1 unchanged (0 / eps).
  // Step 2, g = (-1, 2):  m = (-0.055, 0.2), v = (1.24975e-3, 4e-3); c1 = 0.19, c2 = 0.001999;
  //   theta_0 += 0.1 * 0.289473684 / 0.790688 = 0.936610354, theta_1 = -2.074413682.
  // Step 3, g = (0.25, -0.5): theta = (0.950279420, -2.114715766).
  miqd::nn::Adam<double> adam(2, {.lr = 0.1, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8});
  std::vector<double> theta = {1.0, -2.0};
  const std::vector<std::vector<double>> grads = {{0.5, 0.0}, {-1.0, 2.0}, {0.25, -0.5}};
  const std::vector<std::vector<double>> expected = {{0.900000002000, -2.0},
                                                     {0.936610354241, -2.074413681831},
                                                     {0.950279420339, -2.114715766103}};
  for (std::size_t s = 0; s < 3; ++s) {
    adam.step(std::span<double>(theta), std::span<const double>(grads[s]));
    CAPTURE(s);
    CHECK(theta[0] == doctest::Approx(expected[s][0]).epsilon(1e-11));
    CHECK(theta[1] == doctest::Approx(expected[s][1]).epsilon(1e-11));
  }
  CHECK(adam.steps() == 3);
  // m_0 = 0.9 (-0.055) + 0.1 (0.25), v_1 = 0.999 (4e-3) + 0.001 (0.25): relative, since
  // the default tolerance is about 1e-5 in absolute terms, 0.2 % of v_1.
  CHECK(adam.first_moment()(0) == miqd::test::rel(-0.0245, 1e-12));
  CHECK(adam.second_moment()(1) == miqd::test::rel(0.004246, 1e-12));

  // Float gives the same numbers to float precision.
  miqd::nn::Adam<float> adamf(2, {.lr = 0.1});
  Eigen::VectorXf thetaf(2);
  thetaf << 1.0f, -2.0f;
  for (const auto& g : grads) {
    Eigen::VectorXf gf = Eigen::Vector2d(g[0], g[1]).cast<float>();
    adamf.step(thetaf, gf);
  }
  CHECK(thetaf(0) == doctest::Approx(0.950279420).epsilon(1e-6));
  CHECK(thetaf(1) == doctest::Approx(-2.114715766).epsilon(1e-6));

  adam.reset();
  CHECK(adam.steps() == 0);
  CHECK(adam.first_moment().isZero());
  CHECK_THROWS_AS(adam.step(std::span<double>(theta), std::span<const double>(grads[0]).first(1)),
                  miqd::DimensionError);
  CHECK_THROWS_AS(miqd::nn::Adam<float>(3, {.lr = -1.0}), miqd::ConfigError);
  CHECK_THROWS_AS(miqd::nn::Adam<float>(3, {.beta1 = 1.0}), miqd::ConfigError);
  CHECK_THROWS_AS(miqd::nn::Adam<float>(3, {.eps = 0.0}), miqd::ConfigError);
}

TEST_CASE("Adam<float>: every step is the documented formula with exact square roots, bit for bit") {
  // The reference is written element by element with std::sqrt, which IEEE 754 makes
  // correctly rounded on every processor. Eigen's vectorised float sqrt would differ in the
  // last bits (an rsqrt estimate), and from one CPU to another: that broke reproducibility
  // across machines.
  const std::size_t n = 2500;  // several of the step's 1024-value blocks, packets and a tail
  miqd::Rng rng(miqd::test::seed());
  const miqd::nn::AdamParams params{.lr = 3e-4, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8};
  miqd::nn::Adam<float> adam(n, params);
  std::vector<float> theta(n), ref(n), m(n, 0.0f), v(n, 0.0f), g(n);
  for (std::size_t i = 0; i < n; ++i) theta[i] = ref[i] = static_cast<float>(rng.normal());
  for (int t = 1; t <= 5; ++t) {
    // Gradients over many magnitudes, so that v spans many binades.
    for (std::size_t i = 0; i < n; ++i) g[i] = static_cast<float>(rng.normal() * std::pow(10.0, rng.uniform(-6.0, 2.0)));
    adam.step(std::span<float>(theta), std::span<const float>(g));
    const double c1 = 1.0 - std::pow(params.beta1, t), c2 = 1.0 - std::pow(params.beta2, t);
    const auto step = static_cast<float>(params.lr / c1);
    const auto inv = static_cast<float>(1.0 / std::sqrt(c2));
    const auto eps = static_cast<float>(params.eps);
    const auto b1 = static_cast<float>(params.beta1), b2 = static_cast<float>(params.beta2);
    for (std::size_t i = 0; i < n; ++i) {
      m[i] = b1 * m[i] + (1.0f - b1) * g[i];
      v[i] = b2 * v[i] + (1.0f - b2) * (g[i] * g[i]);
      ref[i] -= step * m[i] / (std::sqrt(v[i]) * inv + eps);
    }
    std::size_t differ = 0;
    for (std::size_t i = 0; i < n; ++i) differ += theta[i] != ref[i];
    CAPTURE(t);
    CHECK(differ == 0);
  }
}

TEST_CASE("Adam minimises a quadratic through an Mlp's parameter span") {
  // f(theta) = 0.5 ||theta - c||^2 has gradient theta - c; Adam converges to c.
  Mlp<double> net({2, 2}, {Activation::identity});
  Eigen::VectorXd c = Eigen::VectorXd::LinSpaced(6, -1.0, 1.5);
  miqd::nn::Adam<double> adam(net.num_parameters(), {.lr = 0.05});
  Eigen::VectorXd grad(6);
  for (int i = 0; i < 2000; ++i) {
    grad = net.parameters() - c;
    adam.step(net.parameter_span(), grad);
  }
  CHECK((net.parameters() - c).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("Sgd: theta -= lr * grad") {
  miqd::nn::Sgd<double> sgd(0.25);
  std::vector<double> theta = {1.0, 2.0, -3.0};
  const std::vector<double> g = {4.0, -2.0, 0.5};
  sgd.step(std::span<double>(theta), std::span<const double>(g));
  CHECK(theta[0] == 0.0);
  CHECK(theta[1] == 2.5);
  CHECK(theta[2] == -3.125);
  CHECK_THROWS_AS(miqd::nn::Sgd<double>(0.0), miqd::ConfigError);
  CHECK_THROWS_AS(sgd.step(std::span<double>(theta).first(2), std::span<const double>(g)),
                  miqd::DimensionError);
}

TEST_CASE("clip_grad_norm: returns the norm before clipping, scales to max_norm") {
  std::vector<float> g = {3.0f, 4.0f};  // norm 5
  CHECK(miqd::nn::clip_grad_norm(std::span<float>(g), 10.0f) == doctest::Approx(5.0f));
  CHECK(g[0] == 3.0f);  // under the limit: untouched
  CHECK(miqd::nn::clip_grad_norm(std::span<float>(g), 1.0f) == doctest::Approx(5.0f));
  CHECK(g[0] == doctest::Approx(0.6f));
  CHECK(g[1] == doctest::Approx(0.8f));
  Eigen::VectorXd gd = Eigen::VectorXd::Constant(4, 2.0);  // norm 4
  CHECK(miqd::nn::clip_grad_norm(gd, 2.0) == doctest::Approx(4.0));
  CHECK(gd.norm() == doctest::Approx(2.0));
  CHECK_THROWS_AS(miqd::nn::clip_grad_norm(std::span<float>(g), 0.0f), miqd::ConfigError);
  g[1] = std::nanf("");
  CHECK_THROWS_AS(miqd::nn::clip_grad_norm(std::span<float>(g), 1.0f), miqd::NumericError);
}

TEST_CASE("soft_update: exact Polyak averaging and layout checks") {
  Mlp<double> target({2, 3, 1}, {Activation::relu, Activation::identity});
  Mlp<double> source(target.layout());
  const auto n = static_cast<Eigen::Index>(target.num_parameters());
  target.parameters() = Eigen::VectorXd::Constant(n, 1.0);
  source.parameters() = Eigen::VectorXd::LinSpaced(n, 0.0, 8.0);
  miqd::nn::soft_update(target, source, 0.25);
  for (Eigen::Index i = 0; i < n; ++i) {
    // 0.25 * (8 i / (n-1)) + 0.75 * 1, with all values exactly representable.
    CHECK(target.parameters()(i) == 0.25 * source.parameters()(i) + 0.75);
  }
  miqd::nn::soft_update(target, source, 1.0);
  CHECK(target.parameters() == source.parameters());
  Eigen::VectorXd before = target.parameters();
  source.parameters().setZero();
  miqd::nn::soft_update(target, source, 0.0);
  CHECK(target.parameters() == before);

  Mlp<double> other({2, 3, 1}, {Activation::tanh, Activation::identity});
  CHECK_THROWS_AS(miqd::nn::soft_update(target, other, 0.5), miqd::DimensionError);
  Mlp<double> wider({2, 4, 1}, {Activation::relu, Activation::identity});
  CHECK_THROWS_AS(miqd::nn::soft_update(target, wider, 0.5), miqd::DimensionError);
  CHECK_THROWS_AS(miqd::nn::soft_update(target, source, 1.5), miqd::ConfigError);
}

TEST_CASE("Initialisers: determinism, bounds and orthogonality") {
  const std::vector<std::size_t> sizes = {17, 64, 32, 6};
  const std::vector<Activation> acts = {Activation::relu, Activation::relu, Activation::tanh};
  Mlp<float> a(sizes, acts), b(sizes, acts), c(sizes, acts);
  miqd::Rng ra(miqd::test::seed()), rb(miqd::test::seed()), rc(miqd::test::seed() + 1);
  miqd::nn::init_uniform_fan_in(a, ra);
  miqd::nn::init_uniform_fan_in(b, rb);
  miqd::nn::init_uniform_fan_in(c, rc);
  CHECK(a.parameters() == b.parameters());
  CHECK(a.parameters() != c.parameters());
  for (std::size_t l = 0; l < a.layout().num_layers(); ++l) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(sizes[l]));
    CHECK(a.weight(l).cwiseAbs().maxCoeff() <= bound);
    CHECK(a.bias(l).cwiseAbs().maxCoeff() <= bound);
    // U(-a, a) has mean 0 and variance a^2 / 3; w^2 has variance a^4 / 5 - a^4 / 9, so the
    // mean of n squares has a relative standard error of sqrt(0.8 / n) (6.5 % for the
    // smallest layer, n = 192): 4 of them. (The bound above alone allows any variance
    // up to a^2, e.g. weights all at +-a.)
    const auto n = static_cast<double>(a.weight(l).size());
    const double var = a.weight(l).cast<double>().squaredNorm() / n;
    CHECK(var == miqd::test::rel(bound * bound / 3.0, 4.0 * std::sqrt(0.8 / n)));
  }

  miqd::nn::init_xavier_uniform(a, ra, 2.0);
  for (std::size_t l = 0; l < a.layout().num_layers(); ++l) {
    CHECK(a.weight(l).cwiseAbs().maxCoeff() <= 2.0 * std::sqrt(6.0 / static_cast<double>(sizes[l] + sizes[l + 1])));
    CHECK(a.bias(l).isZero());
  }

  Mlp<double> o({17, 64, 64, 6}, acts), o2({17, 64, 64, 6}, acts);
  miqd::Rng r1(miqd::test::seed()), r2(miqd::test::seed());
  miqd::nn::init_orthogonal(o, r1, std::sqrt(2.0));
  miqd::nn::init_orthogonal(o2, r2, std::sqrt(2.0));
  CHECK(o.parameters() == o2.parameters());
  // Layers 0, 1 (out >= in): W^T W = 2 I. Layer 2 (6 x 64): W W^T = 2 I.
  for (std::size_t l = 0; l < 2; ++l) {
    const Eigen::MatrixXd wtw = o.weight(l).transpose() * o.weight(l);
    CHECK((wtw - 2.0 * Eigen::MatrixXd::Identity(wtw.rows(), wtw.cols())).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(o.bias(l).isZero());
  }
  const Eigen::MatrixXd wwt = o.weight(2) * o.weight(2).transpose();
  CHECK((wwt - 2.0 * Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff() < 1e-12);
  // Single-layer form with its own gain.
  miqd::nn::init_orthogonal(o, 2, r1, 0.01);
  const Eigen::MatrixXd small = o.weight(2) * o.weight(2).transpose();
  CHECK((small - 1e-4 * Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff() < 1e-15);
  CHECK_THROWS_AS(miqd::nn::init_orthogonal(o, 3, r1), miqd::DimensionError);

  // Float and double networks get the same orthogonal weights from the same stream.
  Mlp<float> of({17, 64, 64, 6}, acts);
  miqd::Rng r3(miqd::test::seed());
  miqd::nn::init_orthogonal(of, r3, std::sqrt(2.0));
  CHECK((of.parameters().cast<double>() - o2.parameters()).head(64 * 17).cwiseAbs().maxCoeff() < 1e-6);
}
