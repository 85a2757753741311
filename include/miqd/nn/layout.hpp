/**
 * @file
 * @brief miqd::nn::MlpLayout: layer sizes, activations and where each layer lives in the
 * flat parameter buffer.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/nn/activation.hpp>

namespace miqd::nn {

/**
 * @brief The shape of a multi-layer perceptron and the layout of its flat parameter vector.
 *
 * @code{.cpp}
 * miqd::nn::MlpLayout layout({17, 64, 64, 6}, {Activation::relu, Activation::relu,
 *                                              Activation::tanh});
 * layout.num_parameters();   // (64*17+64) + (64*64+64) + (6*64+6) = 5702
 * layout.weight_offset(1);   // where layer 1's 64 x 64 weight matrix starts
 * @endcode
 *
 * Layer `l` maps `sizes[l]` inputs to `sizes[l+1]` outputs. Its weight matrix (out x in,
 * column-major) is stored first, immediately followed by its bias (out), and the layers
 * follow one another without padding. Keeping everything in one packed vector is what lets
 * variation operators, CEM and Polyak averaging treat a network as a plain vector, and a
 * team of agents as the concatenation of its agents' vectors.
 */
class MlpLayout {
 public:
  /**
   * @brief Builds and validates a layout.
   * @param sizes layer widths from input to output, at least two, all positive.
   * @param activations one activation per layer, `sizes.size() - 1` of them.
   * @throws ConfigError when fewer than two sizes are given, a size is zero or the number
   *         of activations does not match the number of layers.
   */
  MlpLayout(std::vector<std::size_t> sizes, std::vector<Activation> activations)
      : sizes_(std::move(sizes)), activations_(std::move(activations)) {
    if (sizes_.size() < 2) {
      throw ConfigError("MlpLayout: need at least 2 layer sizes (input and output), got " +
                        std::to_string(sizes_.size()));
    }
    for (std::size_t i = 0; i < sizes_.size(); ++i) {
      if (sizes_[i] == 0) {
        throw ConfigError("MlpLayout: layer size " + std::to_string(i) + " is zero");
      }
    }
    if (activations_.size() != sizes_.size() - 1) {
      throw ConfigError("MlpLayout: " + std::to_string(sizes_.size() - 1) +
                        " layers need as many activations, got " +
                        std::to_string(activations_.size()));
    }
    offsets_.reserve(sizes_.size());
    std::size_t offset = 0;
    for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
      offsets_.push_back(offset);
      offset += sizes_[l + 1] * (sizes_[l] + 1);
    }
    offsets_.push_back(offset);
  }

  /// @brief Number of layers (affine maps), `sizes().size() - 1`.
  [[nodiscard]] std::size_t num_layers() const noexcept { return activations_.size(); }
  /// @brief Size of the network's input.
  [[nodiscard]] std::size_t input_size() const noexcept { return sizes_.front(); }
  /// @brief Size of the network's output.
  [[nodiscard]] std::size_t output_size() const noexcept { return sizes_.back(); }
  /// @brief Total number of weights and biases.
  [[nodiscard]] std::size_t num_parameters() const noexcept { return offsets_.back(); }
  /// @brief Layer widths from input to output.
  [[nodiscard]] const std::vector<std::size_t>& sizes() const noexcept { return sizes_; }
  /// @brief One activation per layer.
  [[nodiscard]] const std::vector<Activation>& activations() const noexcept {
    return activations_;
  }
  /// @brief Largest width over all layers, input and output included.
  [[nodiscard]] std::size_t max_width() const noexcept {
    return *std::max_element(sizes_.begin(), sizes_.end());
  }

  /// @brief Input size of layer `l` (no bounds check).
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] std::size_t fan_in(std::size_t l) const noexcept { return sizes_[l]; }
  /// @brief Output size of layer `l` (no bounds check).
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] std::size_t fan_out(std::size_t l) const noexcept { return sizes_[l + 1]; }
  /// @brief Activation of layer `l` (no bounds check).
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] Activation activation(std::size_t l) const noexcept { return activations_[l]; }
  /// @brief Offset of layer `l`'s weight matrix (out x in, column-major) in the flat buffer.
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] std::size_t weight_offset(std::size_t l) const noexcept { return offsets_[l]; }
  /// @brief Offset of layer `l`'s bias (out entries) in the flat buffer.
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] std::size_t bias_offset(std::size_t l) const noexcept {
    return offsets_[l] + sizes_[l] * sizes_[l + 1];
  }
  /// @brief Number of parameters (weights and bias) of layer `l`.
  /// @param l layer index, `l < num_layers()`.
  [[nodiscard]] std::size_t layer_size(std::size_t l) const noexcept {
    return offsets_[l + 1] - offsets_[l];
  }

  /// @brief A readable form such as "17-64(relu)-64(relu)-6(tanh)", for error messages.
  [[nodiscard]] std::string to_string() const {
    std::string s = std::to_string(sizes_[0]);
    for (std::size_t l = 0; l < num_layers(); ++l) {
      // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on chained operator+.
      s += '-';
      s += std::to_string(sizes_[l + 1]);
      s += '(';
      s += nn::to_string(activations_[l]);
      s += ')';
    }
    return s;
  }

  /// @brief Two layouts are equal when their sizes and activations are.
  friend bool operator==(const MlpLayout& a, const MlpLayout& b) {
    return a.sizes_ == b.sizes_ && a.activations_ == b.activations_;
  }

 private:
  std::vector<std::size_t> sizes_;
  std::vector<Activation> activations_;
  std::vector<std::size_t> offsets_;  // num_layers() + 1 boundaries
};

}  // namespace miqd::nn
