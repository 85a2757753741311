/**
 * @file
 * @brief miqd::nn::Activation, the element-wise non-linearities of an Mlp layer.
 */
#pragma once

#include <string>

#include <miqd/core/error.hpp>

namespace miqd::nn {

/**
 * @brief The element-wise function a layer applies after its affine map.
 *
 * Each activation's derivative can be computed from its *output* alone (relu: y > 0,
 * tanh: 1 - y^2), which is why the batch workspace keeps only post-activation values.
 */
enum class Activation {
  identity,  ///< y = z (linear output layers, e.g. a critic's Q value)
  relu,      ///< y = max(z, 0)
  tanh,      ///< y = tanh(z) (bounded outputs, e.g. actions in [-1, 1])
};

/**
 * @brief The lowercase name of an activation ("identity", "relu", "tanh").
 * @param a the activation.
 * @return its name, as used in error messages and logs.
 */
inline std::string to_string(Activation a) {
  switch (a) {
    case Activation::identity: return "identity";
    case Activation::relu: return "relu";
    case Activation::tanh: return "tanh";
  }
  return "activation(" + std::to_string(static_cast<int>(a)) + ")";
}

/**
 * @brief Parses an activation name written by to_string().
 * @param name "identity", "relu" or "tanh".
 * @return the activation.
 * @throws ConfigError for any other name.
 */
inline Activation activation_from_string(const std::string& name) {
  if (name == "identity") return Activation::identity;
  if (name == "relu") return Activation::relu;
  if (name == "tanh") return Activation::tanh;
  throw ConfigError("activation: unknown name '" + name + "' (expected identity, relu or tanh)");
}

}  // namespace miqd::nn
