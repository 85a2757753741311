// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief rl::GreedyTeamActor: the team of per-agent actors trained with the critic by
 * MATD3's delayed actor step, with Polyak-averaged target actors (PGA-ME's greedy actor).
 */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/serialize.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/detail/team_actor.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace miqd::rl {

/// @brief Hyper-parameters of a GreedyTeamActor (defaults: PGA-ME's greedy actor in QDax).
struct GreedyActorParams {
  double learning_rate = 3e-4;  ///< Adam learning rate (PGA-ME greedy actor, TD3: 3e-4)
  double adam_beta1 = 0.9;      ///< Adam first-moment decay
  double adam_beta2 = 0.999;    ///< Adam second-moment decay
  double adam_epsilon = 1e-8;   ///< Adam denominator offset
  double tau = 0.005;           ///< Polyak rate of the target actors
};

/**
 * @brief A team of deterministic actors, one per agent, in one flat vector, climbing a
 * centralised critic (MATD3: Ackermann et al., 2019; TD3 actor step: Fujimoto et al.,
 * 2018).
 *
 * @code{.cpp}
 * miqd::rl::GreedyTeamActor<> greedy(team_layout, {}, rng);
 * greedy.update(critic, batch);          // one actor step on -mean Q_1(s, pi(o))
 * greedy.soft_update_target();           // theta' <- tau theta + (1 - tau) theta'
 * archive_candidate = greedy.parameters();  // PGA-ME injects it as an offspring
 * @endcode
 *
 * Agent a's actor maps its own observation (its rows of the concatenated observation) to
 * its own action. The parameters of all agents are one flat vector, agents concatenated
 * in agent order, each laid out as its nn::MlpLayout says: the same layout as a team in the
 * archive, so the greedy team can be inserted or used as a parent without conversion.
 *
 * @tparam T scalar type.
 */
template <class T = Scalar>
class GreedyTeamActor {
 public:
  /**
   * @brief Random actors (uniform fan-in initialisation, as PyTorch's default) with equal
   * targets.
   * @param layout each agent's actor, in agent order (input = its observation, output = its
   *        action).
   * @param params hyper-parameters.
   * @param rng stream for the initial weights.
   * @throws ConfigError when no agent is given or a parameter is invalid.
   */
  GreedyTeamActor(const nn::TeamLayout& layout, GreedyActorParams params, Rng& rng)
      : GreedyTeamActor(layout, params) {
    for (std::size_t a = 0; a < shape_->num_agents(); ++a) {
      nn::MlpView<T> view(shape_->agents[a], agent_span(params_vec_, a));
      nn::init_uniform_fan_in(view, rng);
    }
    target_ = params_vec_;
  }

  /**
   * @brief Actors (and targets) starting from a given flat team vector.
   * @param layout each agent's actor, in agent order.
   * @param initial the flat team vector.
   * @param params hyper-parameters.
   * @throws DimensionError when `initial` has the wrong size.
   */
  GreedyTeamActor(const nn::TeamLayout& layout, std::span<const T> initial,
                  GreedyActorParams params)
      : GreedyTeamActor(layout, params) {
    miqd::detail::check_size("GreedyTeamActor: initial parameters", initial.size(),
                             shape_->num_parameters());
    params_vec_ = ConstVectorMap<T>(initial.data(), static_cast<Eigen::Index>(initial.size()));
    target_ = params_vec_;
  }

  GreedyTeamActor(const GreedyTeamActor&) = delete;             ///< views into own storage
  GreedyTeamActor& operator=(const GreedyTeamActor&) = delete;  ///< views into own storage
  GreedyTeamActor(GreedyTeamActor&&) noexcept = default;        ///< storage moves with it
  GreedyTeamActor& operator=(GreedyTeamActor&&) noexcept = default;  ///< storage moves with it
  ~GreedyTeamActor() = default;

  /// Number of agents.
  [[nodiscard]] std::size_t num_agents() const noexcept { return shape_->num_agents(); }
  /// Size of the flat team vector.
  [[nodiscard]] std::size_t num_parameters() const noexcept { return shape_->num_parameters(); }
  /// Size of all agents' observations concatenated.
  [[nodiscard]] std::size_t observation_size() const noexcept {
    return shape_->observation_size();
  }
  /// Size of the joint action.
  [[nodiscard]] std::size_t action_size() const noexcept { return shape_->action_size(); }
  /// The team layout (each agent's actor and its slice of the flat vector).
  [[nodiscard]] const nn::TeamLayout& layout() const noexcept { return shape_->layout; }
  /// The hyper-parameters.
  [[nodiscard]] const GreedyActorParams& params() const noexcept { return params_; }

  /// The current team (agents concatenated).
  [[nodiscard]] std::span<const T> parameters() const noexcept { return span(params_vec_); }
  /// The current team, writable.
  [[nodiscard]] std::span<T> parameters() noexcept { return mspan(params_vec_); }
  /// The target team.
  [[nodiscard]] std::span<const T> target_parameters() const noexcept { return span(target_); }
  /// Number of actor steps taken.
  [[nodiscard]] std::uint64_t updates() const noexcept { return adam_.steps(); }

  /**
   * @brief The current team's joint actions for a batch of observations.
   * @param observations all agents' observations, observation_size x n.
   * @param actions output, action_size x n.
   */
  void act_batch(const Eigen::Ref<const MatrixX<T>>& observations, Eigen::Ref<MatrixX<T>> actions) {
    actor_.forward(observations, actions);
  }

  /**
   * @brief One MATD3 actor step: every agent's actor descends -mean_i Q_1(s_i, u_i, d_i)
   * with u = [pi_1(o_1); ...; pi_N(o_N)] from the current actors (paper eq. 9 without the
   * descriptor for PGA-ME).
   * @param critic the critic (its head Q_1 is differentiated, not trained).
   * @param batch the batch (states and observations are read).
   * @param d conditioning for a conditioned critic, conditioning_size x n (empty otherwise).
   * @param pool runs Q_1's forward and action gradient on the two halves of the batch's
   *        columns as two tasks, or nullptr to run them in turn on the calling thread.
   *        The halves are the same either way, and so are the results.
   * @return the batch mean of Q_1 before the step.
   */
  double update(const TwinCritic<T>& critic, const Batch<T>& batch,
                const Eigen::Ref<const MatrixX<T>>& d = MatrixX<T>(), parallel::ThreadPool* pool = nullptr) {
    if (bound_critic_ != &critic) {
      for (auto& q : qgrad_) q = std::make_unique<CriticActionGradient<T>>(critic);
      bound_critic_ = &critic;
    }
    CriticActionGradient<T>* const parts[kCriticParts] = {qgrad_[0].get(), qgrad_[1].get()};
    return detail::team_actor_step(actor_, std::span<CriticActionGradient<T>* const>(parts), pool, batch, d,
                                   mspan(params_vec_), adam_, ws_, shape_->action_size());
  }

  /**
   * @brief Writes the current and target teams (an `rl.greedy_team_actor` record) and the
   * Adam state.
   * @param os binary output stream.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    io::RecordWriter w("rl.greedy_team_actor", 1);
    w.put<std::uint64_t>(num_parameters());
    w.put_array(std::span<const T>(params_vec_.data(), num_parameters()));
    w.put_array(std::span<const T>(target_.data(), num_parameters()));
    w.write(os);
    nn::save(os, adam_);
  }

  /**
   * @brief Restores a team written by save() into this one (same layout).
   * @param is binary input stream.
   * @throws FormatError on a foreign, truncated or corrupted stream.
   * @throws DimensionError when the stored team has another size.
   */
  void load(std::istream& is) {
    io::RecordReader r = io::read_record(is, "rl.greedy_team_actor", 1);
    const auto n = r.get<std::uint64_t>();
    if (n != num_parameters()) {
      throw DimensionError("record 'rl.greedy_team_actor': stored team has " + std::to_string(n) +
                           " parameters, this one " + std::to_string(num_parameters()));
    }
    VectorX<T> current(static_cast<Eigen::Index>(n)), target(static_cast<Eigen::Index>(n));
    r.get_array(std::span<T>(current.data(), n));
    r.get_array(std::span<T>(target.data(), n));
    r.expect_end();
    nn::Adam<T> adam = adam_;
    nn::load(is, adam);
    // Copy into the existing buffers: the actor views keep pointing at them.
    params_vec_ = current;
    target_ = target;
    adam_ = std::move(adam);
  }

  /**
   * @brief Polyak averaging of the target actors: theta' <- tau theta + (1 - tau) theta'.
   * @param tau the rate; params().tau when negative (the default).
   */
  void soft_update_target(double tau = -1.0) {
    const T t = static_cast<T>(tau < 0 ? params_.tau : tau);
    target_ = t * params_vec_ + (T(1) - t) * target_;
  }

 private:
  GreedyTeamActor(const nn::TeamLayout& layout, GreedyActorParams params)
      : shape_(std::make_shared<const detail::TeamShape>(layout)),
        params_(params),
        params_vec_(VectorX<T>::Zero(static_cast<Eigen::Index>(shape_->num_parameters()))),
        target_(params_vec_),
        actor_(shape_, span(params_vec_)),
        adam_(shape_->num_parameters(), nn::AdamParams{params.learning_rate, params.adam_beta1,
                                                       params.adam_beta2, params.adam_epsilon}) {
    if (!(params.learning_rate > 0.0) || !(params.tau > 0.0 && params.tau <= 1.0)) {
      throw ConfigError("GreedyTeamActor: need learning_rate > 0 and tau in (0, 1], got " +
                        std::to_string(params.learning_rate) + " and " +
                        std::to_string(params.tau));
    }
  }

  static std::span<const T> span(const VectorX<T>& v) {
    return {v.data(), static_cast<std::size_t>(v.size())};
  }
  static std::span<T> mspan(VectorX<T>& v) { return {v.data(), static_cast<std::size_t>(v.size())}; }
  std::span<T> agent_span(VectorX<T>& v, std::size_t a) const {
    return mspan(v).subspan(shape_->param_offset[a], shape_->agents[a].num_parameters());
  }


  std::shared_ptr<const detail::TeamShape> shape_;
  GreedyActorParams params_;
  VectorX<T> params_vec_;  // current team
  VectorX<T> target_;      // target team
  detail::TeamBatchActor<T> actor_;  // views params_vec_ (heap storage: survives moves)
  nn::Adam<T> adam_;
  detail::ActorStepWorkspace<T> ws_;
  // Q_1's part of the step is split into this many fixed column blocks (see update()).
  static constexpr std::size_t kCriticParts = 2;
  std::array<std::unique_ptr<CriticActionGradient<T>>, kCriticParts> qgrad_;  // one workspace per block
  const TwinCritic<T>* bound_critic_ = nullptr;
};

}  // namespace miqd::rl
