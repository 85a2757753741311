// End to end: an Mlp trained with Adam on sin over [-pi, pi] reaches a low mean squared
// error, which needs forward, backward, initialiser and optimiser to be right together.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include <miqd/core/rng.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>

#include "support/seed.hpp"

using miqd::nn::Activation;

TEST_CASE("fit sin on [-pi, pi]: MSE below 1e-3") {
  miqd::Rng rng(miqd::test::seed());
  miqd::nn::Mlp<float> net({1, 32, 32, 1},
                           {Activation::tanh, Activation::tanh, Activation::identity});
  miqd::nn::init_uniform_fan_in(net, rng);
  miqd::nn::Adam<float> adam(net.num_parameters(), {.lr = 1e-2});

  constexpr Eigen::Index n = 128;
  Eigen::MatrixXf x(1, n), y(1, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    x(0, j) = static_cast<float>(-std::numbers::pi + 2 * std::numbers::pi * static_cast<double>(j) / (n - 1));
    y(0, j) = std::sin(x(0, j));
  }
  Eigen::VectorXf grad(net.num_parameters());
  Eigen::MatrixXf dy(1, n);
  float mse = 0;
  for (int step = 0; step < 1500; ++step) {
    dy = net.forward_batch(x) - y;
    mse = dy.squaredNorm() / n;
    dy *= 2.0f / n;  // d(mean squared error)/dy
    net.backward(dy, grad);
    adam.step(net.parameter_span(), grad);
  }
  // Evaluate on points between the training points.
  Eigen::MatrixXf xt(1, n - 1);
  for (Eigen::Index j = 0; j + 1 < n; ++j) xt(0, j) = 0.5f * (x(0, j) + x(0, j + 1));
  const float test_mse = (net.forward_batch(xt) - xt.array().sin().matrix()).squaredNorm() / (n - 1);
  MESSAGE("train MSE " << mse << ", test MSE " << test_mse);
  CHECK(mse < 1e-3f);
  CHECK(test_mse < 1e-3f);
}
