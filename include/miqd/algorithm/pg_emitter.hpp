/**
 * @file
 * @brief algorithm::PgEmitter: PGA-MAP-Elites' policy-gradient offspring and greedy team
 * actor, on a MATD3 critic trained from every evaluated transition.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <type_traits>

#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::PgEmitter; defaults follow PGA-ME as QDax ships it.
struct PgEmitterParams {
  double share = 0.5;                ///< fraction of each batch filled, greedy actor included (PGA-ME: 50 of 100)
  bool inject_greedy_actor = true;   ///< offer the greedy team actor as one offspring per iteration
  std::size_t critic_steps = 300;    ///< MATD3 critic steps per iteration (PGA-ME: 300, one actor step every policy_delay)
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< replay buffer size in transitions (1e6)
  rl::Matd3Params matd3{};           ///< critic, greedy actor, smoothing, batch 256, delay 2
  variation::PolicyGradientParams policy_gradient{};  ///< PG steps (100), lr 1e-3, batch 256
  /// The novelty reward when the emitter's Reward is intrinsic::Novelty: k = 5 nearest, a
  /// FIFO of 10000 state descriptors, threshold 0.1 (QDax QD-PG); scored on the fragment
  /// descriptors fd_t, a continuous per-step descriptor (on binary feet contacts the
  /// archive would saturate at 2^F entries and the reward become a constant).
  intrinsic::NoveltyParams novelty{.source = intrinsic::DescriptorSource::fragment};
  descriptor::FragmentParams fragments{};  ///< K of the fd_t stored when the Reward reads them
};

/**
 * @brief The gradient half of PGA-MAP-Elites for teams (Nilsson & Cully, 2021, "Policy
 * gradient assisted MAP-Elites", GECCO), with MATD3 critics (Ackermann et al., 2019,
 * "Reducing overestimation bias in multi-agent domains using double centralized critics").
 *
 * Each iteration:
 * - prepare: `critic_steps` MATD3 steps (twin centralised critic, target policy smoothing,
 *   clipped double-Q, delayed greedy-actor updates) on batches of the replay buffer, the
 *   critic's two heads as two tasks on the loop's thread pool (rl::Matd3 on a pool: the
 *   same networks for any thread count);
 * - emit: parents drawn uniformly from the archive climb dQ_1/du (variation::PolicyGradient,
 *   MIQD paper eq. 9 without a descriptor), concurrently on the loop's thread pool; the last
 *   slot holds a copy of the greedy team actor when `inject_greedy_actor`;
 * - observe: the transitions of every valid offspring of the batch (genetic ones included,
 *   as PGA-ME does) enter the replay buffer.
 *
 * @tparam Reward what the critic learns from: intrinsic::None (the environment's reward r:
 *         PGA-ME, QD-PG's quality critic) or an IntrinsicReward that *replaces* r, such as
 *         intrinsic::Novelty, QD-PG's diversity reward (Pierrot et al., 2022, "Diversity
 *         policy gradient for sample efficient quality-diversity optimization", GECCO): the
 *         novelty of each transition's state descriptor against a FIFO archive of those seen
 *         so far (mean squared distance to the k nearest), so its offspring climb towards
 *         unvisited behaviours. A Reward with `add(descriptors)` is fed every valid
 *         episode's per-step descriptors (the ones its `source` names); one constructible as
 *         `Reward(F, params.novelty)` is built so, any other default-constructed.
 *
 * Until the buffer holds one training batch, emit() copies the parents unchanged (this
 * happens only if the initial teams produced fewer than `matd3.batch_size` valid steps).
 *
 * @code{.cpp}
 * miqd::algorithm::PgEmitter pg({.share = 0.5, .critic_steps = 300});
 * @endcode
 *
 * Models algorithm::Emitter; its buffer and critic are checkpointed with save()/load().
 */
template <intrinsic::IntrinsicReward Reward = intrinsic::None<float>>
class PgEmitter {
 public:
  using reward_type = Reward;  ///< what the critic learns from (None: the environment's r)

  /// @param params share, training budget and MATD3 / PG hyper-parameters.
  explicit PgEmitter(PgEmitterParams params = {}) : p_(std::move(params)), fragments_(p_.fragments) {
    if (!(p_.share >= 0.0 && p_.share <= 1.0)) {
      throw ConfigError("PgEmitter: share must be in [0, 1], got " + std::to_string(p_.share));
    }
  }

  /// The parameters.
  [[nodiscard]] const PgEmitterParams& params() const noexcept { return p_; }

  /// This emitter's share of each batch (the loop apportions the batch, see apportion()).
  [[nodiscard]] double share() const noexcept { return p_.share; }

  /// The replay buffer needs every offspring's transitions.
  [[nodiscard]] bool needs_transitions() const noexcept { return true; }

  /**
   * @brief Builds the buffer, the MATD3 learner and the PG operator for the loop's teams.
   * @param ctx the loop context (environment sizes and team layout).
   * @param rng the stream that draws the critic's and greedy actor's initial weights.
   */
  template <class Ctx>
  void setup(Ctx& ctx, Rng& rng) {
    const auto& env = ctx.environment;
    const rl::ReplayBufferLayout layout =
        detail::buffer_layout(env, stores_fragments() ? env.feature_size() : 0);
    buffer_ = std::make_unique<rl::ReplayBuffer<float>>(layout, p_.buffer_capacity);
    matd3_ = std::make_unique<rl::Matd3<float>>(env.state_size(), ctx.layout, p_.matd3, rng);
    pg_ = std::make_unique<variation::PolicyGradient<float>>(ctx.layout, p_.policy_gradient);
    if constexpr (std::is_constructible_v<Reward, std::size_t, const intrinsic::NoveltyParams&>) {
      reward_ = std::make_unique<Reward>(layout.feature_size, p_.novelty);
    } else {
      reward_ = std::make_unique<Reward>();
    }
  }

  /**
   * @brief Trains the critic and greedy actor for `critic_steps` steps.
   * @param ctx the loop context (its thread pool runs the critic's heads).
   * @param rng batch sampling and smoothing noise.
   */
  template <class Ctx>
  void prepare(Ctx& ctx, Rng& rng) {
    require_setup();
    if (!trainable()) return;
    if constexpr (std::is_same_v<Reward, intrinsic::None<float>>) {
      last_stats_ = matd3_->train(*buffer_, p_.critic_steps, rng, ctx.pool);
    } else {
      // The Reward's value replaces the environment's (QD-PG's diversity critic).
      last_stats_ = matd3_->train(*buffer_, p_.critic_steps, rng, ctx.pool,
                                  [&](const rl::Batch<float>& b, MatrixX<float>& r) {
                                    reward_->rewards(b, MatrixX<float>(), r);
                                  });
    }
  }

  /**
   * @brief Writes PG children (and the greedy actor) into columns [first, first + count).
   * @param ctx the loop context (archive, thread pool).
   * @param rng parent selection and PG batches.
   * @param out the batch, one team per column.
   * @param first first column. @param count number of offspring.
   */
  template <class Ctx>
  void emit(Ctx& ctx, Rng& rng, MatrixX<float>& out, std::size_t first, std::size_t count) {
    require_setup();
    if (count == 0) return;
    const std::size_t greedy = p_.inject_greedy_actor ? 1 : 0;
    const std::size_t n_pg = count - greedy;
    const auto size = static_cast<Eigen::Index>(ctx.archive.solution_size());
    if (n_pg > 0) {
      MatrixX<float> parents(size, static_cast<Eigen::Index>(n_pg));
      const auto cells = ctx.archive.sample(rng, n_pg);
      for (std::size_t c = 0; c < n_pg; ++c) {
        const auto sol = ctx.archive.solution(cells[c]);
        parents.col(static_cast<Eigen::Index>(c)) = ConstVectorMap<float>(sol.data(), size);
      }
      auto children = out.middleCols(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(n_pg));
      if (trainable()) {
        const Rng pg_rng = rng.split(0);
        pg_->apply_batch(pg_rng, parents, children, matd3_->critic(), *buffer_, ctx.pool);
      } else {
        children = parents;
      }
    }
    if (greedy) {
      const auto actor = matd3_->actor().parameters();
      out.col(static_cast<Eigen::Index>(first + n_pg)) = ConstVectorMap<float>(actor.data(), size);
    }
  }

  /**
   * @brief Adds the transitions of every valid offspring to the replay buffer.
   * @param ctx the loop context (unused).
   * @param batch the evaluated teams (unused).
   * @param results their results, with transitions recorded.
   */
  template <class Ctx, class Batch, class Results>
  void observe(Ctx& ctx, const Batch& batch, const Results& results) {
    (void)ctx;
    (void)batch;
    require_setup();
    const VectorX<float> no_descriptor;
    for (const auto& r : results) {
      if (!r.valid || r.transitions.steps == 0) continue;
      const auto& tr = r.transitions;
      const auto f = static_cast<Eigen::Index>(tr.feature_size);
      const auto steps = static_cast<Eigen::Index>(tr.steps);
      fd_.resize(stores_fragments() ? f : 0, steps);
      if (stores_fragments()) {
        fragments_.compute(tr.features, tr.feature_size,
                           std::span<float>(fd_.data(), static_cast<std::size_t>(fd_.size())));
      }
      buffer_->add_episode(tr, fd_, no_descriptor);
      if constexpr (requires { reward_->add(fd_); }) {
        if (stores_fragments()) {
          reward_->add(fd_);
        } else {
          reward_->add(ConstMatrixMap<float>(tr.features.data(), f, steps));
        }
      }
    }
  }

  /// The replay buffer (after setup()).
  [[nodiscard]] const rl::ReplayBuffer<float>& buffer() const { require_setup(); return *buffer_; }
  /// The MATD3 learner: critic and greedy actor (after setup()).
  [[nodiscard]] const rl::Matd3<float>& learner() const { require_setup(); return *matd3_; }
  /// The critic's reward part (after setup()).
  [[nodiscard]] const Reward& reward() const { require_setup(); return *reward_; }
  /// Losses of the last prepare().
  [[nodiscard]] const rl::Matd3Stats& last_stats() const noexcept { return last_stats_; }

  /// Writes the replay buffer and the MATD3 state.
  void save(std::ostream& os) const {
    require_setup();
    buffer_->save(os);
    matd3_->save(os);
    if constexpr (requires { reward_->save(os); }) reward_->save(os);
  }

  /// Restores what save() wrote. @throws miqd::FormatError on a truncated or foreign stream.
  void load(std::istream& is) {
    require_setup();
    auto buffer = rl::ReplayBuffer<float>::load(is);
    if (!(buffer.layout() == buffer_->layout())) {
      throw FormatError("PgEmitter::load: the saved replay buffer has another layout");
    }
    matd3_->load(is);
    if constexpr (requires { reward_->load(is); }) reward_->load(is);
    *buffer_ = std::move(buffer);
  }

 private:
  // Whether transitions carry fd_t: when the Reward scores fragment descriptors.
  [[nodiscard]] bool stores_fragments() const noexcept {
    if constexpr (std::is_constructible_v<Reward, std::size_t, const intrinsic::NoveltyParams&>) {
      return p_.novelty.source == intrinsic::DescriptorSource::fragment;
    } else {
      return false;
    }
  }
  bool trainable() const {
    return buffer_->size() >= p_.matd3.batch_size && buffer_->size() >= p_.policy_gradient.batch_size;
  }
  void require_setup() const {
    if (!buffer_) throw Error("PgEmitter: used before setup() (it is called by QdLoop's constructor)");
  }

  PgEmitterParams p_;
  std::unique_ptr<rl::ReplayBuffer<float>> buffer_;
  std::unique_ptr<rl::Matd3<float>> matd3_;
  std::unique_ptr<variation::PolicyGradient<float>> pg_;
  std::unique_ptr<Reward> reward_;
  descriptor::FragmentDescriptor fragments_;
  MatrixX<float> fd_;
  rl::Matd3Stats last_stats_{};
};

}  // namespace miqd::algorithm
