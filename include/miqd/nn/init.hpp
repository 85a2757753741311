/**
 * @file
 * @brief Weight initialisers for miqd::nn networks, driven by an explicit miqd::Rng.
 */
#pragma once

#include <cmath>
#include <cstddef>

#include <Eigen/Core>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

/**
 * @brief PyTorch's `nn.Linear` default: W and b ~ U(-g/sqrt(fan_in), g/sqrt(fan_in)).
 *
 * The initialisation of most RL reference code (TD3, PGA-MAP-Elites), which builds its
 * networks from `nn.Linear` layers without re-initialising them. Draws in parameter
 * order, so the same stream state gives the same weights.
 *
 * @tparam T scalar type.
 * @param net the network to overwrite (an Mlp or an MlpView).
 * @param rng the random stream.
 * @param gain multiplies the bound (1 = PyTorch's default).
 */
template <class T>
void init_uniform_fan_in(MlpView<T>& net, Rng& rng, double gain = 1.0) {
  for (std::size_t l = 0; l < net.layout().num_layers(); ++l) {
    const double bound = gain / std::sqrt(static_cast<double>(net.layout().fan_in(l)));
    auto w = net.weight(l);
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = static_cast<T>(rng.uniform(-bound, bound));
    auto b = net.bias(l);
    for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = static_cast<T>(rng.uniform(-bound, bound));
  }
}

}  // namespace miqd::nn
