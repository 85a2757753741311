/**
 * @file
 * @brief Weight initialisers for miqd::nn networks, driven by an explicit miqd::Rng.
 *
 * Every initialiser draws in parameter order from the stream it is given, so the same
 * stream state gives bit-identical weights, on any compiler (miqd::Rng's distributions
 * are its own). Each has a whole-network form and a single-layer form, so that a network
 * can mix them (e.g. orthogonal hidden layers with gain sqrt(2) and a small output gain,
 * as in PPO-style code).
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include <Eigen/Core>
#include <Eigen/QR>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

namespace detail {
inline void check_layer(const MlpLayout& layout, std::size_t l, const char* who) {
  if (l >= layout.num_layers()) {
    throw DimensionError(std::string(who) + ": layer " + std::to_string(l) + " of a " +
                         std::to_string(layout.num_layers()) + "-layer network");
  }
}
}  // namespace detail

/**
 * @brief PyTorch's `nn.Linear` default for one layer: W, b ~ U(-g/sqrt(fan_in), g/sqrt(fan_in)).
 *
 * @tparam T scalar type.
 * @param net the network to write into (an Mlp or an MlpView).
 * @param layer the layer index.
 * @param rng the random stream.
 * @param gain multiplies the bound (1 = PyTorch's default).
 * @throws DimensionError when `layer` is out of range.
 */
template <class T>
void init_uniform_fan_in(MlpView<T>& net, std::size_t layer, Rng& rng, double gain = 1.0) {
  miqd::nn::detail::check_layer(net.layout(), layer, "init_uniform_fan_in");
  const double bound = gain / std::sqrt(static_cast<double>(net.layout().fan_in(layer)));
  auto w = net.weight(layer);
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    w.data()[i] = static_cast<T>(rng.uniform(-bound, bound));
  }
  auto b = net.bias(layer);
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = static_cast<T>(rng.uniform(-bound, bound));
}

/**
 * @brief PyTorch's `nn.Linear` default for every layer: W, b ~ U(-g/sqrt(fan_in), g/sqrt(fan_in)).
 *
 * The initialisation of most RL reference code (TD3 by Fujimoto et al., 2018;
 * PGA-MAP-Elites by Nilsson & Cully, 2021), whose networks are `nn.Linear` layers left at
 * their defaults. (PyTorch reaches these bounds through Kaiming-uniform with a = sqrt(5).)
 *
 * @tparam T scalar type.
 * @param net the network to overwrite (an Mlp or an MlpView).
 * @param rng the random stream.
 * @param gain multiplies the bound (1 = PyTorch's default).
 */
template <class T>
void init_uniform_fan_in(MlpView<T>& net, Rng& rng, double gain = 1.0) {
  for (std::size_t l = 0; l < net.layout().num_layers(); ++l) init_uniform_fan_in(net, l, rng, gain);
}

/**
 * @brief Xavier/Glorot uniform for one layer: W ~ U(-a, a), a = g sqrt(6 / (fan_in + fan_out)); b = 0.
 *
 * Glorot & Bengio, 2010, "Understanding the difficulty of training deep feedforward neural
 * networks", AISTATS.
 *
 * @tparam T scalar type.
 * @param net the network to write into.
 * @param layer the layer index.
 * @param rng the random stream.
 * @param gain multiplies the bound.
 * @throws DimensionError when `layer` is out of range.
 */
template <class T>
void init_xavier_uniform(MlpView<T>& net, std::size_t layer, Rng& rng, double gain = 1.0) {
  miqd::nn::detail::check_layer(net.layout(), layer, "init_xavier_uniform");
  const auto fans = static_cast<double>(net.layout().fan_in(layer) + net.layout().fan_out(layer));
  const double bound = gain * std::sqrt(6.0 / fans);
  auto w = net.weight(layer);
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    w.data()[i] = static_cast<T>(rng.uniform(-bound, bound));
  }
  net.bias(layer).setZero();
}

/**
 * @brief Xavier/Glorot uniform for every layer (biases zero).
 * @tparam T scalar type.
 * @param net the network to overwrite.
 * @param rng the random stream.
 * @param gain multiplies the bound.
 */
template <class T>
void init_xavier_uniform(MlpView<T>& net, Rng& rng, double gain = 1.0) {
  for (std::size_t l = 0; l < net.layout().num_layers(); ++l) init_xavier_uniform(net, l, rng, gain);
}

/**
 * @brief Orthogonal initialisation of one layer: W = g Q with orthonormal rows or columns; b = 0.
 *
 * Saxe, McClelland & Ganguli, 2014, "Exact solutions to the nonlinear dynamics of learning
 * in deep linear neural networks", ICLR. A standard normal matrix of the layer's shape is
 * factored by Householder QR and Q's columns are sign-corrected by sign(diag R), which makes
 * Q Haar-distributed (Mezzadri, 2007) rather than biased by the QR convention. When
 * out >= in, W^T W = g^2 I; otherwise W W^T = g^2 I.
 *
 * @tparam T scalar type.
 * @param net the network to write into.
 * @param layer the layer index.
 * @param rng the random stream.
 * @param gain scales W (e.g. sqrt(2) before relu).
 * @throws DimensionError when `layer` is out of range.
 */
template <class T>
void init_orthogonal(MlpView<T>& net, std::size_t layer, Rng& rng, double gain = 1.0) {
  miqd::nn::detail::check_layer(net.layout(), layer, "init_orthogonal");
  const auto out = static_cast<Eigen::Index>(net.layout().fan_out(layer));
  const auto in = static_cast<Eigen::Index>(net.layout().fan_in(layer));
  const Eigen::Index rows = std::max(out, in), cols = std::min(out, in);
  // Draws in double whatever T is, so that float and double networks get the same weights.
  Eigen::MatrixXd a(rows, cols);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = rng.normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
  const auto& r = qr.matrixQR();
  for (Eigen::Index j = 0; j < cols; ++j) {
    if (r(j, j) < 0) q.col(j) = -q.col(j);
  }
  auto w = net.weight(layer);
  if (out >= in) {
    w = (gain * q).cast<T>();
  } else {
    w = (gain * q.transpose()).cast<T>();
  }
  net.bias(layer).setZero();
}

/**
 * @brief Orthogonal initialisation of every layer with the same gain (biases zero).
 * @tparam T scalar type.
 * @param net the network to overwrite.
 * @param rng the random stream.
 * @param gain scales every W.
 */
template <class T>
void init_orthogonal(MlpView<T>& net, Rng& rng, double gain = 1.0) {
  for (std::size_t l = 0; l < net.layout().num_layers(); ++l) init_orthogonal(net, l, rng, gain);
}

}  // namespace miqd::nn
