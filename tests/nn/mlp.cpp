// Mlp forward and backward against independent truth: hand-computed outputs and central
// finite differences in double precision.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

#include "support/seed.hpp"

using miqd::nn::Activation;
using miqd::nn::Mlp;
using miqd::nn::MlpLayout;

namespace {

// Fills a matrix with U(-scale, scale) from the test seed.
Eigen::MatrixXd random_matrix(miqd::Rng& rng, Eigen::Index rows, Eigen::Index cols,
                              double scale = 1.0) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < m.size(); ++j) m.data()[j] = rng.uniform(-scale, scale);
  return m;
}

// L = 0.5 * ||net(X) - target||^2, evaluated with forward_batch.
double loss(Mlp<double>& net, const Eigen::MatrixXd& x, const Eigen::MatrixXd& target) {
  return 0.5 * (net.forward_batch(x) - target).squaredNorm();
}

}  // namespace

TEST_CASE("MlpLayout: offsets, sizes and validation") {
  MlpLayout layout({3, 4, 2}, {Activation::relu, Activation::tanh});
  CHECK(layout.num_layers() == 2);
  CHECK(layout.input_size() == 3);
  CHECK(layout.output_size() == 2);
  CHECK(layout.num_parameters() == 4 * 3 + 4 + 2 * 4 + 2);
  CHECK(layout.weight_offset(0) == 0);
  CHECK(layout.bias_offset(0) == 12);
  CHECK(layout.weight_offset(1) == 16);
  CHECK(layout.bias_offset(1) == 24);
  CHECK(layout.layer_size(1) == 10);
  CHECK(layout.max_width() == 4);
  CHECK(layout.to_string() == "3-4(relu)-2(tanh)");
  CHECK(MlpLayout({17, 64, 64, 6}, {Activation::relu, Activation::relu, Activation::tanh})
            .num_parameters() == 1152 + 4160 + 390);

  CHECK_THROWS_AS(MlpLayout({3}, {}), miqd::ConfigError);
  CHECK_THROWS_AS(MlpLayout({3, 0, 2}, {Activation::relu, Activation::relu}), miqd::ConfigError);
  CHECK_THROWS_AS(MlpLayout({3, 4, 2}, {Activation::relu}), miqd::ConfigError);
  CHECK(MlpLayout({3, 4}, {Activation::relu}) == MlpLayout({3, 4}, {Activation::relu}));
  CHECK_FALSE(MlpLayout({3, 4}, {Activation::relu}) == MlpLayout({3, 4}, {Activation::tanh}));
}

TEST_CASE("Mlp forward: a hand-worked 2-2-1 network") {
  // W0 = [[1, -1], [2, 0.5]], b0 = [0.5, -3]; relu; W1 = [[2, -1]], b1 = [0.25]; identity.
  Mlp<double> net({2, 2, 1}, {Activation::relu, Activation::identity});
  std::vector<double> theta = {1, 2, -1, 0.5, 0.5, -3, 2, -1, 0.25};  // column-major W0
  net.set_parameters(theta);
  Eigen::Vector2d x(1.0, 2.0);
  Eigen::VectorXd y(1);
  // z0 = [1 - 2 + 0.5, 2 + 1 - 3] = [-0.5, 0] -> relu [0, 0] -> y = 0.25.
  net.forward(x, y);
  CHECK(y(0) == doctest::Approx(0.25));
  // x = (3, 1): z0 = [2.5, 3.5] -> y = 5 - 3.5 + 0.25 = 1.75.
  x << 3.0, 1.0;
  net.forward(x, y);
  CHECK(y(0) == doctest::Approx(1.75));

  // Span overload and batch path agree with the vector path.
  std::vector<double> xs = {3.0, 1.0}, ys(1);
  net.forward(std::span<const double>(xs), std::span<double>(ys));
  CHECK(ys[0] == doctest::Approx(1.75));
  Eigen::MatrixXd xb(2, 2);
  xb << 1, 3, 2, 1;
  auto yb = net.forward_batch(xb);
  CHECK(yb(0, 0) == doctest::Approx(0.25));
  CHECK(yb(0, 1) == doctest::Approx(1.75));
}

TEST_CASE("Mlp forward: wrong sizes raise DimensionError naming both sizes") {
  Mlp<float> net({3, 4, 2}, {Activation::relu, Activation::tanh});
  Eigen::VectorXf x(5), y(2);
  try {
    net.forward(x, y);
    FAIL("no exception");
  } catch (const miqd::DimensionError& e) {
    const std::string what = e.what();
    CHECK(what.find("expected size 3") != std::string::npos);
    CHECK(what.find("got 5") != std::string::npos);
  }
  Eigen::VectorXf x3(3), y3(3);
  CHECK_THROWS_AS(net.forward(x3, y3), miqd::DimensionError);
  CHECK_THROWS_AS(net.forward_batch(Eigen::MatrixXf(4, 8)), miqd::DimensionError);
  Eigen::VectorXf grad(net.num_parameters());
  CHECK_THROWS_AS(net.backward(Eigen::MatrixXf(2, 8), grad), miqd::DimensionError);  // no fwd
  net.forward_batch(Eigen::MatrixXf::Zero(3, 8));
  CHECK_THROWS_AS(net.backward(Eigen::MatrixXf(2, 7), grad), miqd::DimensionError);
  CHECK_THROWS_AS(net.backward(Eigen::MatrixXf(3, 8), grad), miqd::DimensionError);
  Eigen::VectorXf short_grad(3);
  CHECK_THROWS_AS(net.backward(Eigen::MatrixXf(2, 8), short_grad), miqd::DimensionError);
  Eigen::MatrixXf dx(2, 8);
  CHECK_THROWS_AS(net.backward(Eigen::MatrixXf(2, 8), grad, dx), miqd::DimensionError);
  CHECK_THROWS_AS(net.set_parameters(std::vector<float>(3)), miqd::DimensionError);
}

TEST_CASE("Mlp backward matches central finite differences (double)") {
  miqd::Rng rng(miqd::test::seed());
  struct Shape {
    std::vector<std::size_t> sizes;
    std::vector<Activation> acts;
    Eigen::Index batch;
  };
  const std::vector<Shape> shapes = {
      {{3, 5, 2}, {Activation::tanh, Activation::identity}, 4},
      {{4, 6, 6, 3}, {Activation::relu, Activation::relu, Activation::tanh}, 5},
      {{2, 3}, {Activation::relu}, 3},
      {{5, 4, 7, 1}, {Activation::tanh, Activation::tanh, Activation::relu}, 6},
      {{1, 8, 1}, {Activation::identity, Activation::tanh}, 1},
      // Large enough (m + n + k >= 20) for the blocked, allocation-free matrix products.
      {{12, 24, 16, 3}, {Activation::relu, Activation::tanh, Activation::identity}, 10},
  };
  for (const auto& shape : shapes) {
    Mlp<double> net(shape.sizes, shape.acts);
    CAPTURE(net.layout().to_string());
    miqd::nn::init_uniform_fan_in(net, rng);
    // Biases away from zero so that relu units are active on some samples and not others.
    const Eigen::MatrixXd x = random_matrix(rng, static_cast<Eigen::Index>(net.input_size()),
                                            shape.batch, 1.5);
    const Eigen::MatrixXd target = random_matrix(
        rng, static_cast<Eigen::Index>(net.output_size()), shape.batch);

    const Eigen::MatrixXd dy = net.forward_batch(x) - target;
    Eigen::VectorXd grad(net.num_parameters());
    Eigen::MatrixXd dx(x.rows(), x.cols());
    net.backward(dy, grad, dx);

    const double h = 1e-6;
    auto theta = net.parameters();
    for (Eigen::Index i = 0; i < theta.size(); ++i) {
      const double saved = theta(i);
      theta(i) = saved + h;
      const double up = loss(net, x, target);
      theta(i) = saved - h;
      const double down = loss(net, x, target);
      theta(i) = saved;
      CAPTURE(i);
      CHECK(grad(i) == doctest::Approx((up - down) / (2 * h)).epsilon(1e-6).scale(1.0));
    }
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      Eigen::MatrixXd xp = x, xm = x;
      xp.data()[i] += h;
      xm.data()[i] -= h;
      CAPTURE(i);
      CHECK(dx.data()[i] ==
            doctest::Approx((loss(net, xp, target) - loss(net, xm, target)) / (2 * h))
                .epsilon(1e-6)
                .scale(1.0));
    }

    // The parameter-only and input-only variants agree with the full pass.
    net.forward_batch(x);
    Eigen::VectorXd grad_only(net.num_parameters());
    net.backward(dy, grad_only);
    CHECK((grad_only - grad).cwiseAbs().maxCoeff() < 1e-12);
    Eigen::MatrixXd dx_only(x.rows(), x.cols());
    net.backward_input(dy, dx_only);
    CHECK((dx_only - dx).cwiseAbs().maxCoeff() < 1e-12);
    // Accumulation adds to what is there.
    Eigen::VectorXd acc = grad;
    net.backward(dy, acc, true);
    CHECK((acc - 2 * grad).cwiseAbs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("Mlp batch forward equals per-sample forward, for alternating batch sizes") {
  miqd::Rng rng(miqd::test::seed() + 1);
  Mlp<float> net({7, 16, 16, 3}, {Activation::relu, Activation::tanh, Activation::tanh});
  miqd::nn::init_uniform_fan_in(net, rng);
  for (Eigen::Index batch : {5, 2, 9, 1}) {
    Eigen::MatrixXf x = random_matrix(rng, 7, batch).cast<float>();
    Eigen::MatrixXf yb(3, batch);
    net.forward_batch(x, yb);
    for (Eigen::Index j = 0; j < batch; ++j) {
      Eigen::VectorXf y(3);
      net.forward(x.col(j), y);
      CHECK((y - yb.col(j)).cwiseAbs().maxCoeff() < 1e-5f);
    }
  }
}

TEST_CASE("Mlp parameters() is a zero-copy view") {
  Mlp<float> net({2, 3, 1}, {Activation::tanh, Activation::identity});
  miqd::Rng rng(miqd::test::seed());
  miqd::nn::init_uniform_fan_in(net, rng);
  Eigen::VectorXf x = Eigen::VectorXf::Ones(2), y(1), y2(1);
  net.forward(x, y);
  auto theta = net.parameters();
  CHECK(theta.data() == net.parameter_span().data());
  // Output bias is the last parameter: adding 1 to it adds 1 to the output.
  theta(theta.size() - 1) += 1.0f;
  net.forward(x, y2);
  CHECK(y2(0) == doctest::Approx(y(0) + 1.0f));
  // Zero everything through the map: output becomes 0.
  theta.setZero();
  net.forward(x, y2);
  CHECK(y2(0) == 0.0f);
  // Round trip through set_parameters.
  Eigen::VectorXf v = Eigen::VectorXf::LinSpaced(static_cast<Eigen::Index>(net.num_parameters()),
                                                 -1.0f, 1.0f);
  net.set_parameters(v);
  CHECK(net.parameters() == v);
  CHECK(net.bias(1)(0) == 1.0f);
  CHECK(net.weight(0)(0, 0) == -1.0f);
}

TEST_CASE("MlpView and ConstMlpView share an external buffer; copies are deep") {
  MlpLayout layout({3, 4, 2}, {Activation::relu, Activation::tanh});
  std::vector<float> team(2 * layout.num_parameters());
  miqd::Rng rng(miqd::test::seed());
  for (auto& v : team) v = static_cast<float>(rng.uniform(-1, 1));
  const std::size_t n = layout.num_parameters();
  miqd::nn::MlpView<float> second(layout, std::span<float>(team).subspan(n, n));
  miqd::nn::ConstMlpView<float> reader(layout, std::span<const float>(team).subspan(n, n));
  Mlp<float> owned(layout);
  owned.set_parameters(std::span<const float>(team).subspan(n, n));

  Eigen::VectorXf x = Eigen::VectorXf::LinSpaced(3, -1.0f, 1.0f), a(2), b(2), c(2);
  second.forward(x, a);
  reader.forward(x, b);
  owned.forward(x, c);
  CHECK(a == b);
  CHECK(a == c);
  second.parameters().setZero();
  CHECK(team[n] == 0.0f);
  CHECK(team[0] != 0.0f);
  reader.forward(x, b);
  CHECK(b.isZero());
  reader.rebind(std::span<const float>(team).first(n));
  CHECK_THROWS_AS(reader.rebind(std::span<const float>(team)), miqd::DimensionError);
  CHECK_THROWS_AS(miqd::nn::MlpView<float>(layout, std::span<float>(team)),
                  miqd::DimensionError);

  Mlp<float> copy = owned;
  copy.parameters().setZero();
  owned.forward(x, a);
  CHECK(a == c);
  CHECK(copy.parameter_span().data() != owned.parameter_span().data());
  Mlp<float> moved = std::move(copy);
  moved.forward(x, b);
  CHECK(b.isZero());
  copy = owned;
  copy.forward(x, b);
  CHECK(b == c);
}

TEST_CASE("Mlp backward: alternating batch sizes reuse the workspace and agree with a fresh copy") {
  miqd::Rng rng(miqd::test::seed() + 2);
  Mlp<float> net({12, 24, 16, 3}, {Activation::relu, Activation::tanh, Activation::identity});
  miqd::nn::init_uniform_fan_in(net, rng);
  for (Eigen::Index batch : {10, 4, 23, 10, 1}) {
    CAPTURE(batch);
    const Eigen::MatrixXf x = random_matrix(rng, 12, batch).cast<float>();
    const Eigen::MatrixXf dy = random_matrix(rng, 3, batch).cast<float>();
    Eigen::VectorXf g(net.num_parameters()), g_fresh(net.num_parameters());
    Eigen::MatrixXf dx(12, batch), dx_fresh(12, batch);
    net.forward_batch(x);
    net.backward(dy, g, dx);
    Mlp<float> fresh = net;  // same weights, new workspace
    fresh.forward_batch(x);
    fresh.backward(dy, g_fresh, dx_fresh);
    CHECK((g - g_fresh).cwiseAbs().maxCoeff() < 1e-5f);
    CHECK((dx - dx_fresh).cwiseAbs().maxCoeff() < 1e-5f);
    CHECK(net.batch_size() == static_cast<std::size_t>(batch));
  }
}
