/**
 * @file
 * @brief env::CoopPoint, a cheap analytic cooperative multi-agent task with a known optimum.
 *
 * No physics engine: one step is a handful of multiply-adds, so a whole quality-diversity
 * run (thousands of episodes) fits in a unit test. The optimal return has a closed form
 * (see CoopPoint), which lets tests check learning and rollout code against the truth.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>

namespace miqd::env {

/// @brief Which per-step feature phi(s_t) a CoopPoint reports.
enum class CoopPointFeature {
  /// phi_j = (x_j + bound) / (2 bound), clamped to [0, 1]: the position mapped to the unit
  /// box. The episode descriptor is then the mean position of the point (a smooth feature).
  position,
  /// phi_j = 1 when x_j > 0 (the coordinate is in the upper half of the box), else 0. The
  /// descriptor is then the fraction of steps spent there, a binary feature like the feet
  /// contacts of the MaMuJoCo tasks (paper eq. 15).
  upper_half,
};

/// @brief Parameters of env::CoopPoint; every field has a default that gives a 2-agent task.
struct CoopPointParams {
  std::size_t num_agents = 2;      ///< number of agents n (>= 1)
  std::size_t dims_per_agent = 1;  ///< coordinates d each agent controls (>= 1)
  std::size_t episode_length = 50; ///< max_episode_steps(), the truncation length T (>= 1)
  double step_size = 0.05;   ///< s > 0: a coordinate moves by s * u per step, u in [-1, 1]
  double action_cost = 0.01; ///< c >= 0: the reward pays c * |u|^2 per step
  double goal = 0.5;         ///< g: every coordinate's goal, inside (-bound, bound)
  double start = 0.0;        ///< centre of the initial position of every coordinate
  double reset_noise = 0.05; ///< half-width of the uniform noise added to `start` on reset
  double bound = 1.0;        ///< the box [-bound, bound]^(n d) (features and termination)
  bool terminate_outside = true;  ///< leaving the box is a true terminal state
  CoopPointFeature feature = CoopPointFeature::position;  ///< which phi(s_t) is reported
};

/**
 * @brief n agents push a point in R^(n d) towards a goal; agent a moves coordinates
 * [a d, (a + 1) d).
 *
 * @code{.cpp}
 * miqd::env::CoopPoint env({.num_agents = 2, .episode_length = 50});
 * miqd::Rng rng(7);
 * env.reset(rng);
 * std::vector<float> u = {0.2f, 0.2f};             // both agents towards the goal
 * miqd::env::StepResult r = env.step(u);
 * double best = env.optimal_return(env.max_episode_steps());
 * @endcode
 *
 * **Dynamics.** With N = n d coordinates, each action u_j is clipped to [-1, 1] and
 * x_j <- x_j + s u_j. The velocity v_j = s u_j is the last displacement (0 after reset).
 * On reset, x_j = start + U(-reset_noise, reset_noise), drawn in coordinate order.
 *
 * **Reward** (shared by the team): progress towards the goal in L1 distance minus a
 * quadratic action cost,
 *   r_t = sum_j ( |x_j(t-1) - g| - |x_j(t) - g| ) - c sum_j u_j(t)^2.
 *
 * **Optimal return.** Write D_j = |x_j(0) - g| and T the number of steps. Coordinates are
 * independent, and for one of them the return is D_j - |x_j(T) - g| - c sum_t u_t^2
 * <= min(D_j, s sum_t |u_t|) - c sum_t u_t^2 (triangle inequality). With m the mean of
 * |u_t|, sum_t u_t^2 >= T m^2 (Jensen), so the return is at most
 * max over m in [0, 1] of min(D_j, s T m) - c T m^2, a concave problem whose maximiser is
 *   m_j* = min(1, s / (2 c), D_j / (s T))      (s / (2 c) = +inf when c = 0),
 * reached by the constant action u_t = m_j* sign(g - x_j(0)). Hence
 *   R* = sum_j T ( s m_j* - c m_j*^2 ),
 * which optimal_return() computes. Leaving the box never helps: the bound holds for every
 * trajectory of at most T steps (padding with zero actions adds zero reward), and the
 * optimal trajectory moves straight from x(0) to g inside the box.
 *
 * **Observations.** Agent a sees [x of its d coordinates, v of its d coordinates, t / T]
 * (size 2 d + 1), with t the steps since reset and T = episode_length (t / T exceeds 1
 * only if a rollout runs longer than episode_length). The global state is
 * [x (N), v (N), t / T] (size 2 N + 1).
 *
 * **Features** (size N): see CoopPointFeature. features() after reset() is phi of the
 * initial state; after step() it is phi of the state the step reached.
 *
 * **Termination.** With terminate_outside, a step that ends with some |x_j| > bound reports
 * `terminated`. A non-finite action makes step() return `valid == false` without moving.
 *
 * Models miqd::env::Environment. Copies are independent (all state is held by value).
 */
class CoopPoint {
 public:
  /// @brief Type of the parameters.
  using params_type = CoopPointParams;

  /**
   * @brief Builds the task and puts it in the state `start` (no noise) until reset().
   * @param params the task parameters; checked, miqd::ConfigError names the bad field.
   */
  explicit CoopPoint(const CoopPointParams& params = {}) : params_(params) {
    validate(params_);
    const std::size_t n = coordinates();
    position_.assign(n, params_.start);
    initial_position_ = position_;
    velocity_.assign(n, 0.0);
    state_.assign(2 * n + 1, 0.0f);
    observations_.assign(params_.num_agents * observation_size(0), 0.0f);
    features_.assign(n, 0.0f);
    publish();
  }

  /// @brief The parameters the task was built with.
  [[nodiscard]] const CoopPointParams& params() const noexcept { return params_; }

  /// @brief Number of agents n.
  [[nodiscard]] std::size_t num_agents() const noexcept { return params_.num_agents; }
  /// @brief Size of an agent's observation, 2 d + 1 (the same for every agent).
  /// @param agent agent index (unused: all agents look alike).
  [[nodiscard]] std::size_t observation_size(std::size_t agent) const noexcept {
    (void)agent;
    return 2 * params_.dims_per_agent + 1;
  }
  /// @brief Size of an agent's action, d.
  /// @param agent agent index (unused: all agents look alike).
  [[nodiscard]] std::size_t action_size(std::size_t agent) const noexcept {
    (void)agent;
    return params_.dims_per_agent;
  }
  /// @brief Size of the global state, 2 N + 1 with N = n d.
  [[nodiscard]] std::size_t state_size() const noexcept { return 2 * coordinates() + 1; }
  /// @brief Size of phi(s_t): one component per coordinate, N = n d.
  [[nodiscard]] std::size_t feature_size() const noexcept { return coordinates(); }
  /// @brief The episode length T (truncation).
  [[nodiscard]] std::size_t max_episode_steps() const noexcept { return params_.episode_length; }
  /// The exact lowest per-step reward, -(s + c) per coordinate: each coordinate moves at
  /// most s away from the goal and pays at most c (env::lowest_step_reward; the QD-score's
  /// offset of a QdLoop on this task is this times the episode length).
  [[nodiscard]] double lowest_step_reward() const noexcept {
    return -(params_.step_size + params_.action_cost) * static_cast<double>(params_.num_agents * params_.dims_per_agent);
  }
  /// @brief Total number of coordinates N = n d.
  [[nodiscard]] std::size_t coordinates() const noexcept {
    return params_.num_agents * params_.dims_per_agent;
  }

  /**
   * @brief Starts an episode: x_j = start + U(-reset_noise, reset_noise), v = 0, t = 0.
   * @param rng the only source of randomness; draws exactly N uniforms, in coordinate order.
   */
  void reset(Rng& rng) {
    for (std::size_t j = 0; j < position_.size(); ++j) {
      position_[j] = params_.start + rng.uniform(-params_.reset_noise, params_.reset_noise);
      velocity_[j] = 0.0;
    }
    initial_position_ = position_;
    t_ = 0;
    publish();
  }

  /**
   * @brief Applies the joint action (clipped to [-1, 1]) for one step.
   * @param u the agents' actions concatenated in agent order, size N.
   * @return the shared reward (see the class comment), whether the point left the box
   *         (when terminate_outside), and valid == false when u holds NaN or inf.
   * @throws miqd::DimensionError when u.size() != N.
   */
  StepResult step(std::span<const float> u) {
    miqd::detail::check_size("CoopPoint::step: joint action", u.size(), coordinates());
    StepResult result;
    for (std::size_t j = 0; j < u.size(); ++j) {
      if (!std::isfinite(u[j])) {
        result.valid = false;
        result.problem = "CoopPoint::step: action of agent " +
                         std::to_string(j / params_.dims_per_agent) + ", component " +
                         std::to_string(j % params_.dims_per_agent) + " is " +
                         std::to_string(u[j]);
        return result;
      }
    }
    double reward = 0.0;
    bool outside = false;
    for (std::size_t j = 0; j < u.size(); ++j) {
      const double a = std::clamp(static_cast<double>(u[j]), -1.0, 1.0);
      const double before = std::abs(position_[j] - params_.goal);
      velocity_[j] = params_.step_size * a;
      position_[j] += velocity_[j];
      reward += before - std::abs(position_[j] - params_.goal) - params_.action_cost * a * a;
      outside = outside || std::abs(position_[j]) > params_.bound;
    }
    ++t_;
    publish();
    result.reward = reward;
    result.terminated = params_.terminate_outside && outside;
    return result;
  }

  /// @brief Agent i's observation [x (d), v (d), t / T]; valid until the next reset/step.
  /// @param agent agent index in [0, n).
  [[nodiscard]] std::span<const float> observation(std::size_t agent) const {
    const std::size_t size = observation_size(agent);
    return std::span<const float>(observations_).subspan(agent * size, size);
  }
  /// @brief The global state [x (N), v (N), t / T]; valid until the next reset/step.
  [[nodiscard]] std::span<const float> state() const noexcept { return state_; }
  /// @brief phi of the current state (see CoopPointFeature), each component in [0, 1].
  [[nodiscard]] std::span<const float> features() const noexcept { return features_; }

  /// @brief Exact current position (double precision; the spans hold it rounded to float).
  [[nodiscard]] std::span<const double> position() const noexcept { return position_; }
  /// @brief Position at the last reset (what the optimal return depends on).
  [[nodiscard]] std::span<const double> initial_position() const noexcept {
    return initial_position_;
  }
  /// @brief Number of steps taken since the last reset.
  [[nodiscard]] std::size_t time() const noexcept { return t_; }

  /**
   * @brief The closed-form optimal action magnitude m_j* of coordinate j for this episode.
   * @param j coordinate index in [0, N).
   * @param steps the episode length T the optimum is taken over.
   * @return min(1, s / (2 c), D_j / (s T)), D_j = |x_j(0) - g|; 0 when steps == 0.
   */
  [[nodiscard]] double optimal_speed(std::size_t j, std::size_t steps) const {
    if (steps == 0) return 0.0;
    const double s = params_.step_size;
    const double c = params_.action_cost;
    const double distance = std::abs(initial_position_.at(j) - params_.goal);
    const double unconstrained =
        c > 0.0 ? s / (2.0 * c) : std::numeric_limits<double>::infinity();
    return std::min({1.0, unconstrained, distance / (s * static_cast<double>(steps))});
  }

  /**
   * @brief The optimal action of coordinate j: optimal_speed(j, steps) towards the goal.
   * @param j coordinate index in [0, N).
   * @param steps the episode length T the optimum is taken over.
   */
  [[nodiscard]] double optimal_action(std::size_t j, std::size_t steps) const {
    const double m = optimal_speed(j, steps);
    return initial_position_.at(j) <= params_.goal ? m : -m;
  }

  /**
   * @brief The maximal return over `steps` steps from this episode's initial position.
   * @param steps the episode length T.
   * @return R* = sum_j T (s m_j* - c m_j*^2) (derivation in the class comment).
   */
  [[nodiscard]] double optimal_return(std::size_t steps) const {
    double total = 0.0;
    for (std::size_t j = 0; j < coordinates(); ++j) {
      const double m = optimal_speed(j, steps);
      total += static_cast<double>(steps) *
               (params_.step_size * m - params_.action_cost * m * m);
    }
    return total;
  }

 private:
  static void validate(const CoopPointParams& p) {
    auto fail = [](const std::string& what) {
      throw ConfigError("CoopPointParams: " + what);
    };
    if (p.num_agents == 0) fail("num_agents must be >= 1, got 0");
    if (p.dims_per_agent == 0) fail("dims_per_agent must be >= 1, got 0");
    if (p.episode_length == 0) fail("episode_length must be >= 1, got 0");
    if (!(std::isfinite(p.step_size) && p.step_size > 0.0))
      fail("step_size must be finite and > 0, got " + std::to_string(p.step_size));
    if (!(std::isfinite(p.action_cost) && p.action_cost >= 0.0))
      fail("action_cost must be finite and >= 0, got " + std::to_string(p.action_cost));
    if (!(std::isfinite(p.bound) && p.bound > 0.0))
      fail("bound must be finite and > 0, got " + std::to_string(p.bound));
    if (!(std::isfinite(p.goal) && std::abs(p.goal) < p.bound))
      fail("goal must lie inside (-bound, bound), got " + std::to_string(p.goal));
    if (!(std::isfinite(p.reset_noise) && p.reset_noise >= 0.0))
      fail("reset_noise must be finite and >= 0, got " + std::to_string(p.reset_noise));
    if (!(std::isfinite(p.start) && std::abs(p.start) + p.reset_noise < p.bound))
      fail("start +- reset_noise must lie inside (-bound, bound), got start " +
           std::to_string(p.start) + ", reset_noise " + std::to_string(p.reset_noise));
  }

  // Rounds the double-precision state into the float spans the concept hands out.
  void publish() {
    const std::size_t n = coordinates();
    const std::size_t d = params_.dims_per_agent;
    const auto time_fraction =
        static_cast<float>(static_cast<double>(t_) / static_cast<double>(params_.episode_length));
    for (std::size_t j = 0; j < n; ++j) {
      state_[j] = static_cast<float>(position_[j]);
      state_[n + j] = static_cast<float>(velocity_[j]);
      if (params_.feature == CoopPointFeature::position) {
        const double phi = (position_[j] + params_.bound) / (2.0 * params_.bound);
        features_[j] = static_cast<float>(std::clamp(phi, 0.0, 1.0));
      } else {
        features_[j] = position_[j] > 0.0 ? 1.0f : 0.0f;
      }
    }
    state_[2 * n] = time_fraction;
    const std::size_t obs = observation_size(0);
    for (std::size_t a = 0; a < params_.num_agents; ++a) {
      float* o = observations_.data() + a * obs;
      for (std::size_t k = 0; k < d; ++k) {
        o[k] = state_[a * d + k];
        o[d + k] = state_[n + a * d + k];
      }
      o[2 * d] = time_fraction;
    }
  }

  CoopPointParams params_;
  std::vector<double> position_;
  std::vector<double> initial_position_;
  std::vector<double> velocity_;
  std::vector<float> state_;
  std::vector<float> observations_;  // agent a's observation at [a * obs, (a + 1) * obs)
  std::vector<float> features_;
  std::size_t t_ = 0;
};

static_assert(Environment<CoopPoint>, "CoopPoint must model miqd::env::Environment");

}  // namespace miqd::env
