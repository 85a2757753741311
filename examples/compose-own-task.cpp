// compose-own-task: a task of your own, run by PGA-ME (MA).
//
// A planar arm of two links, one agent per joint, reaches for a goal; the behaviour is
// where the fingertip spends the episode (the mean of its position, eq. 15's episode
// descriptor). The task declares its descriptor box, [-2, 2]^2 (the fingertip's reach), and
// its lowest per-step reward, so that the archive's grid covers that box and the QD-score's
// offset follows from the task: neither is written again where the algorithm is built.
//
//   build/release/examples/compose-own-task
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include <miqd/algorithm/pga_map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>

/// Two agents, each the torque of one joint of a planar two-link arm (links of length 1).
class TwoLinkReach {
 public:
  std::size_t num_agents() const { return 2; }
  /// Agent i sees its joint's angle and velocity and the fingertip (x, y).
  std::size_t observation_size(std::size_t) const { return 4; }
  std::size_t action_size(std::size_t) const { return 1; }
  /// Both angles, both velocities, the fingertip.
  std::size_t state_size() const { return 6; }
  /// phi(s_t): the fingertip (x, y), in the box below.
  std::size_t feature_size() const { return 2; }
  std::size_t max_episode_steps() const { return 100; }
  std::vector<double> descriptor_lower() const { return {-2.0, -2.0}; }
  std::vector<double> descriptor_upper() const { return {2.0, 2.0}; }
  /// -(distance weight x the largest distance, 4, + control weight x the largest |u|^2, 2).
  double lowest_step_reward() const { return -(kDistance * 4.0 + kControl * 2.0); }

  void reset(miqd::Rng& rng) {
    for (double& a : angle_) a = 0.2 * (rng.uniform() - 0.5);
    velocity_ = {0.0, 0.0};
    observe();
  }

  miqd::env::StepResult step(std::span<const float> u) {
    if (u.size() != 2) throw miqd::DimensionError("TwoLinkReach::step: 2 actions, got " + std::to_string(u.size()));
    miqd::env::StepResult r;
    double control = 0.0;
    for (std::size_t i = 0; i < 2; ++i) {
      if (!std::isfinite(u[i])) {
        r.valid = false;
        r.problem = "TwoLinkReach: action " + std::to_string(i) + " is not finite";
        return r;
      }
      const double torque = std::clamp(static_cast<double>(u[i]), -1.0, 1.0);
      control += torque * torque;
      velocity_[i] = 0.95 * velocity_[i] + kDt * 10.0 * torque;
      angle_[i] += kDt * velocity_[i];
    }
    observe();
    r.reward = -kDistance * std::hypot(tip_[0] - kGoal[0], tip_[1] - kGoal[1]) - kControl * control;
    return r;
  }

  std::span<const float> observation(std::size_t i) const { return {observations_[i].data(), 4}; }
  std::span<const float> state() const { return state_; }
  std::span<const float> features() const { return {state_.data() + 4, 2}; }

 private:
  static constexpr double kDt = 0.05, kDistance = 0.1, kControl = 0.01;
  static constexpr std::array<double, 2> kGoal = {0.0, 1.5};

  void observe() {
    const double x = std::cos(angle_[0]) + std::cos(angle_[0] + angle_[1]);
    const double y = std::sin(angle_[0]) + std::sin(angle_[0] + angle_[1]);
    tip_ = {x, y};
    state_ = {float(angle_[0]), float(angle_[1]), float(velocity_[0]), float(velocity_[1]), float(x), float(y)};
    for (std::size_t i = 0; i < 2; ++i) observations_[i] = {float(angle_[i]), float(velocity_[i]), float(x), float(y)};
  }

  std::array<double, 2> angle_{}, velocity_{}, tip_{};
  std::vector<float> state_ = std::vector<float>(6, 0.0f);
  std::array<std::array<float, 4>, 2> observations_{};
};
static_assert(miqd::env::Environment<TwoLinkReach>);

int main() {
  namespace alg = miqd::algorithm;
  using Algo = alg::PgaMapElitesMA<TwoLinkReach>;
  // No bounds given: the grid covers the task's box. The offset of the QD-score is left to
  // the task too: its lowest per-step reward times the episode length.
  Algo algo(alg::LoopParams::small(), TwoLinkReach{}, miqd::archive::Grid({.cells_per_dim = {16, 16}}),
            alg::pga_me_emitters(alg::PgEmitterParams::small()));
  const auto& grid = algo.archive().tessellation().params();
  std::printf("grid [%g, %g] x [%g, %g], QD-score offset %g\n", grid.lower[0], grid.upper[0], grid.lower[1],
              grid.upper[1], algo.fitness_offset());
  algo.initialise();
  for (int i = 1; i <= 10; ++i) {
    const auto s = algo.step();
    std::printf("iteration %2d: QD-score %8.3f, coverage %.3f, max fitness %7.3f\n", i, s.metrics.qd_score,
                s.metrics.coverage, s.metrics.max_fitness);
  }
  return grid.lower[0] == -2.0 && std::abs(algo.fitness_offset() + 42.0) < 1e-9 ? 0 : 1;
}
