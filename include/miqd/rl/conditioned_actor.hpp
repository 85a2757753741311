/**
 * @file
 * @brief Descriptor-conditioned team actors pi_a(o_a | d) (DCG-MAP-Elites): their layout,
 * their inputs, and folding a descriptor into a plain team of the archive's shape.
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/team.hpp>

namespace miqd::rl {

/**
 * @brief The layout of a descriptor-conditioned team: each agent's actor of `plain` with
 * `descriptor_size` more inputs, [o_a; d], and the same hidden and output layers.
 * @param plain the unconditioned team (the archive's).
 * @param descriptor_size F, the size of d.
 * @return the conditioned layout.
 */
inline nn::TeamLayout conditioned_layout(const nn::TeamLayout& plain, std::size_t descriptor_size) {
  std::vector<nn::MlpLayout> agents;
  for (const auto& a : plain.agents()) {
    auto sizes = a.sizes();
    sizes.front() += descriptor_size;
    agents.emplace_back(std::move(sizes), a.activations());
  }
  return nn::TeamLayout(std::move(agents));
}

/**
 * @brief The conditioned team's inputs: for every column, agent by agent, the agent's
 * observation rows of `observations` followed by that column of `descriptors`.
 * @param plain the unconditioned team (gives each agent's observation size).
 * @param observations all agents' observations, concatenated, sum_a O_a x n.
 * @param descriptors d per column, F x n.
 * @param out sum_a (O_a + F) x n.
 */
template <class T>
void conditioned_inputs(const nn::TeamLayout& plain, const Eigen::Ref<const MatrixX<T>>& observations,
                        const Eigen::Ref<const MatrixX<T>>& descriptors, MatrixX<T>& out) {
  const auto n = observations.cols();
  const auto f = descriptors.rows();
  if (descriptors.cols() != n) {
    throw DimensionError("conditioned_inputs: " + std::to_string(descriptors.cols()) +
                         " descriptors for " + std::to_string(n) + " observations");
  }
  out.resize(observations.rows() + static_cast<Eigen::Index>(plain.num_agents()) * f, n);
  Eigen::Index in = 0, at = 0;
  for (const auto& a : plain.agents()) {
    const auto o = static_cast<Eigen::Index>(a.input_size());
    out.middleRows(at, o) = observations.middleRows(in, o);
    out.middleRows(at + o, f) = descriptors;
    in += o;
    at += o + f;
  }
  if (in != observations.rows()) {
    throw DimensionError("conditioned_inputs: observations have " +
                         std::to_string(observations.rows()) + " rows, the team reads " +
                         std::to_string(in));
  }
}

/**
 * @brief Folds a descriptor into a conditioned team: the plain team whose actions on o
 * equal the conditioned team's on [o; d], for every o.
 *
 * Only the first layer sees d: with W = [W_o W_d] (out x (O + F), column-major) and bias
 * b, W_o o + W_d d + b = W_o o + b', b' = b + W_d d. The other layers are copied. This is
 * how DCG-MAP-Elites injects its conditioned actor into a batch of the archive's teams.
 *
 * @param plain the plain team's layout. @param conditioned conditioned_layout(plain, F).
 * @param team the conditioned team's parameters. @param d the descriptor, F values.
 * @param out the plain team's parameters, plain.num_parameters() values.
 * @throws DimensionError on a size mismatch.
 */
template <class T>
void fold_descriptor(const nn::TeamLayout& plain, const nn::TeamLayout& conditioned,
                     std::span<const T> team, std::span<const T> d, std::span<T> out) {
  miqd::detail::check_size("fold_descriptor: team", team.size(), conditioned.num_parameters());
  miqd::detail::check_size("fold_descriptor: out", out.size(), plain.num_parameters());
  if (plain.num_agents() != conditioned.num_agents()) {
    throw DimensionError("fold_descriptor: the layouts have different numbers of agents");
  }
  for (std::size_t a = 0; a < plain.num_agents(); ++a) {
    const auto& p = plain.agent(a);
    const auto& c = conditioned.agent(a);
    miqd::detail::check_size("fold_descriptor: descriptor", d.size(), c.input_size() - p.input_size());
    const T* src = team.data() + conditioned.agent_offset(a);
    T* dst = out.data() + plain.agent_offset(a);
    const auto rows = static_cast<Eigen::Index>(p.fan_out(0));
    const auto o = static_cast<Eigen::Index>(p.input_size());
    const auto f = static_cast<Eigen::Index>(d.size());
    const ConstMatrixMap<T> w(src + c.weight_offset(0), rows, o + f);
    MatrixMap<T>(dst + p.weight_offset(0), rows, o) = w.leftCols(o);
    VectorMap<T>(dst + p.bias_offset(0), rows) =
        ConstVectorMap<T>(src + c.bias_offset(0), rows) +
        w.rightCols(f) * ConstVectorMap<T>(d.data(), f);
    for (std::size_t l = 1; l < p.num_layers(); ++l) {
      const std::size_t size = p.layer_size(l);
      std::copy(src + c.weight_offset(l), src + c.weight_offset(l) + size, dst + p.weight_offset(l));
    }
  }
}

}  // namespace miqd::rl
