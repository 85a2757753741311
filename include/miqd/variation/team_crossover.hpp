/**
 * @file
 * @brief miqd::variation::TeamCrossover, crossover that exchanges whole agents between two
 * teams (paper eq. 16).
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::variation {

/**
 * @brief Parameters of variation::TeamCrossover.
 */
struct TeamCrossoverParams {
  double swap_probability = 0.5;  ///< probability that an agent's slice is exchanged, independently per agent; in [0, 1]
  bool ensure_mixed = true;       ///< with >= 2 agents, never return a copy of a parent: when the draw exchanges no agent or every agent, one uniformly chosen agent's choice is flipped
};

/**
 * @brief Team crossover (MIQD paper, eq. 16): each child takes every agent's parameters
 * whole from one parent or the other, never mixing within an agent.
 *
 * Eq. 16 writes W'_i = (W_i - W_i^{d_i}) U W_j^{d_j} and W'_j = (W_j - W_j^{d_j}) U
 * W_i^{d_i} for random subsets d_i, d_j of agent indices. In Multi-Agent MuJoCo the agents
 * of a team control different joints and have different observation and action sizes, so
 * an agent slot can only receive the same agent from the other team: here d_i = d_j = d,
 * drawn by including each agent independently with `swap_probability`. Child 1 is parent x
 * with the agents of d taken from y; child 2 is the complement (y with the agents of d
 * taken from x), so the two children hold every parent slice exactly once. Crossover
 * between teams rather than within networks follows the paper's adaptation of [15].
 *
 * A team is one flat vector; agent a owns [agent_offsets[a], agent_offsets[a+1]).
 *
 * @code{.cpp}
 * std::vector<std::size_t> offsets{0, 120, 240};          // two agents of 120 parameters
 * miqd::variation::TeamCrossover crossover(offsets);
 * crossover.cross(rng, parent_a, parent_b, child1, child2);
 * @endcode
 *
 * Models variation::Variation (vary() returns child 1).
 */
class TeamCrossover {
 public:
  /**
   * @brief A crossover for teams laid out by `agent_offsets`.
   * @param agent_offsets N+1 strictly increasing offsets from 0 to the team size.
   * @param params swap probability and mixing rule.
   * @throws miqd::ConfigError on fewer than 2 offsets, offsets[0] != 0, offsets that do not
   *         increase, or a swap probability outside [0, 1].
   */
  explicit TeamCrossover(std::span<const std::size_t> agent_offsets,
                         TeamCrossoverParams params = {})
      : offsets_(agent_offsets.begin(), agent_offsets.end()), params_(params) {
    if (offsets_.size() < 2) {
      throw ConfigError("team crossover: agent_offsets needs N+1 >= 2 entries, got " +
                        std::to_string(offsets_.size()));
    }
    if (offsets_[0] != 0) throw ConfigError("team crossover: agent_offsets[0] must be 0");
    for (std::size_t a = 0; a + 1 < offsets_.size(); ++a) {
      if (offsets_[a + 1] <= offsets_[a]) {
        throw ConfigError("team crossover: agent_offsets must increase strictly (agent " +
                          std::to_string(a) + " is empty or negative)");
      }
    }
    if (!(params_.swap_probability >= 0.0 && params_.swap_probability <= 1.0)) {
      throw ConfigError("team crossover: swap_probability must be in [0, 1], got " +
                        std::to_string(params_.swap_probability));
    }
  }

  /// Number of agents N.
  [[nodiscard]] std::size_t num_agents() const noexcept { return offsets_.size() - 1; }
  /// Size of a team vector.
  [[nodiscard]] std::size_t team_size() const noexcept { return offsets_.back(); }
  /// The agent offsets (N+1 entries).
  [[nodiscard]] std::span<const std::size_t> agent_offsets() const noexcept { return offsets_; }

  /**
   * @brief Draws the exchanged agents d: swaps[a] = 1 when agent a is exchanged.
   * @param rng the random stream.
   * @param swaps receives num_agents() flags.
   */
  void draw_swaps(Rng& rng, std::span<std::uint8_t> swaps) const {
    miqd::detail::check_size("team crossover: swaps", swaps.size(), num_agents());
    std::size_t count = 0;
    for (auto& s : swaps) {
      s = rng.bernoulli(params_.swap_probability) ? 1 : 0;
      count += s;
    }
    if (params_.ensure_mixed && swaps.size() >= 2 && (count == 0 || count == swaps.size())) {
      auto& s = swaps[rng.uniform_int(swaps.size())];
      s = static_cast<std::uint8_t>(1 - s);
    }
  }

  /**
   * @brief Both children for a given exchange set (deterministic).
   * @param x parent 1. @param y parent 2.
   * @param swaps num_agents() flags, 1 = exchange that agent.
   * @param child1 receives x with the exchanged agents from y.
   * @param child2 receives y with the exchanged agents from x.
   * @throws miqd::DimensionError on a size other than team_size().
   */
  void cross(std::span<const float> x, std::span<const float> y, std::span<const std::uint8_t> swaps,
             std::span<float> child1, std::span<float> child2) const {
    check(x, y, child1);
    miqd::detail::check_size("team crossover: child2", child2.size(), team_size());
    miqd::detail::check_size("team crossover: swaps", swaps.size(), num_agents());
    for (std::size_t a = 0; a < num_agents(); ++a) {
      const auto first = static_cast<std::ptrdiff_t>(offsets_[a]);
      const auto last = static_cast<std::ptrdiff_t>(offsets_[a + 1]);
      const auto& from1 = swaps[a] ? y : x;
      const auto& from2 = swaps[a] ? x : y;
      std::copy(from1.begin() + first, from1.begin() + last, child1.begin() + first);
      std::copy(from2.begin() + first, from2.begin() + last, child2.begin() + first);
    }
  }

  /**
   * @brief Both children, with a random exchange set (draw_swaps()).
   * @param rng the random stream.
   * @param x parent 1. @param y parent 2.
   * @param child1 receives x with the exchanged agents from y.
   * @param child2 receives the complement.
   */
  void cross(Rng& rng, std::span<const float> x, std::span<const float> y, std::span<float> child1,
             std::span<float> child2) const {
    std::vector<std::uint8_t> swaps(num_agents());
    draw_swaps(rng, swaps);
    cross(x, y, swaps, child1, child2);
  }

  /**
   * @brief Child 1 only (the same draw as cross()); `child` may be `x` itself.
   * @param rng the random stream.
   * @param x parent 1. @param y parent 2.
   * @param child receives x with the exchanged agents from y.
   */
  void vary(Rng& rng, std::span<const float> x, std::span<const float> y,
            std::span<float> child) const {
    check(x, y, child);
    std::vector<std::uint8_t> swaps(num_agents());
    draw_swaps(rng, swaps);
    for (std::size_t a = 0; a < num_agents(); ++a) {
      const auto& from = swaps[a] ? y : x;
      if (from.data() == child.data()) continue;
      std::copy(from.begin() + static_cast<std::ptrdiff_t>(offsets_[a]),
                from.begin() + static_cast<std::ptrdiff_t>(offsets_[a + 1]),
                child.begin() + static_cast<std::ptrdiff_t>(offsets_[a]));
    }
  }

 private:
  void check(std::span<const float> x, std::span<const float> y, std::span<float> child) const {
    miqd::detail::check_size("team crossover: parent x", x.size(), team_size());
    miqd::detail::check_size("team crossover: parent y", y.size(), team_size());
    miqd::detail::check_size("team crossover: child", child.size(), team_size());
  }

  std::vector<std::size_t> offsets_;
  TeamCrossoverParams params_;
};

}  // namespace miqd::variation
