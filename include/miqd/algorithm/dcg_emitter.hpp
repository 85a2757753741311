/**
 * @file
 * @brief algorithm::DcgEmitter: DCG-MAP-Elites' descriptor-conditioned policy-gradient
 * offspring and injected descriptor-conditioned actors, for teams with a MATD3 critic.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <miqd/algorithm/apportion.hpp>
#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/record.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/rl/conditioned_actor.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::DcgEmitter; defaults follow QDax's DCRL-ME where
/// they do not depend on the batch, and PGA-ME's training budget per iteration otherwise.
struct DcgEmitterParams {
  double share = 0.5;             ///< fraction of each batch (PG offspring + injected actors; QDax: 64 + 64 of 256)
  double injection_share = 0.5;   ///< fraction of this emitter's offspring that are the injected conditioned actor (QDax: 64 of 128)
  std::size_t critic_steps = 300; ///< critic steps per iteration (PGA-ME's budget; QDax's 3000 go with 256 episodes per iteration)
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< transitions kept (1e6)
  /// l of the relabelled reward exp(-||d - d'|| / l) r on descriptors normalised to
  /// [-1, 1] (QDax DCRL-ME: 0.1).
  double lengthscale = 0.1;
  /// Added to every stored reward before the clip at 0, so that the relabelled reward
  /// (a similarity times r) keeps its meaning: the task's lowest per-step reward, negated
  /// (QDax wraps the environment in OffsetRewardWrapper then ClipRewardWrapper(0)).
  double reward_offset = 0.0;
  std::vector<double> descriptor_lower{};  ///< lower corner of the descriptor box, mapped to -1; empty: 0 in every dimension
  std::vector<double> descriptor_upper{};  ///< upper corner, mapped to +1; empty: 1 in every dimension
  rl::Matd3Params matd3{};        ///< conditioned twin critic, conditioned actor, smoothing, batch 256, delay 2
  variation::PolicyGradientParams policy_gradient{.steps = 150};  ///< 150 Adam steps per offspring (QDax DCRL-ME), lr 1e-3, batch 256
};

/**
 * @brief The gradient half of DCG-MAP-Elites for teams (Faldor, Chalumeau, Flageat &
 * Cully, 2023, "MAP-Elites with Descriptor-Conditioned Gradients and Archive Distillation
 * into a Single Policy", GECCO), on a MATD3 critic conditioned on a target descriptor,
 * Q(s, u | d').
 *
 * **Data.** Every valid episode of the batch enters the replay buffer with its observed
 * descriptor d (the episode descriptor) and a target d' on every step: the parent's
 * descriptor for a policy-gradient offspring, the descriptor the conditioned actor was
 * injected with, and the episode's own d for any other offspring (genetic ones). Both are
 * normalised to [-1, 1] over the descriptor box.
 *
 * **Training (prepare).** Each of `critic_steps` steps samples a batch and relabels its
 * rewards, r' = exp(-||d - d'||_2 / l) max(r + offset, 0): a transition earns its reward
 * as far as its episode realised the target (intrinsic::BdDistance). The critic regresses
 * y = r' + gamma (1 - done) min_j Q'_j(s', pi'(o' | d'), d') at the smoothed actions of the
 * conditioned target actor; every `policy_delay` steps the conditioned actor
 * pi_a(o_a | d') of each agent climbs Q_1(s, pi(o | d'), d'), and the targets follow by
 * Polyak averaging. The critic's two heads are two tasks on the loop's thread pool
 * (rl::Matd3::critic_step on a pool; relabelling, sampling and the actor step stay on the
 * caller, in the same order), so the networks do not depend on the thread count.
 *
 * **Offspring (emit).** Parents drawn uniformly from the archive climb
 * dQ_1(s, u | d_parent)/du (variation::PolicyGradient with d* = the parent's own
 * descriptor); the injected offspring are the conditioned actor with a descriptor d'
 * drawn from the archive folded into its first layer (rl::fold_descriptor), teams of the
 * archive's shape.
 *
 * The GECCO version also rolls the conditioned actor out on archive descriptors plus
 * noise ("negative samples") outside the batch; here every rollout is one of the batch's,
 * so the loop's evaluation budget is that of the other algorithms.
 *
 * Models algorithm::Emitter; buffer, critic and conditioned actor are checkpointed.
 */
class DcgEmitter {
 public:
  /// @param params shares, budgets and the relabelling.
  explicit DcgEmitter(DcgEmitterParams params = {})
      : p_(std::move(params)), similarity_({.lengthscale = p_.lengthscale}) {
    if (!(p_.share >= 0.0 && p_.share <= 1.0)) {
      throw ConfigError("DcgEmitter: share must be in [0, 1], got " + std::to_string(p_.share));
    }
    if (!(p_.injection_share >= 0.0 && p_.injection_share <= 1.0)) {
      throw ConfigError("DcgEmitter: injection_share must be in [0, 1], got " +
                        std::to_string(p_.injection_share));
    }
    if (!std::isfinite(p_.reward_offset)) throw ConfigError("DcgEmitter: reward_offset must be finite");
  }

  /// The parameters.
  [[nodiscard]] const DcgEmitterParams& params() const noexcept { return p_; }
  /// This emitter's share of each batch (the loop apportions the batch, see apportion()).
  [[nodiscard]] double share() const noexcept { return p_.share; }
  /// The buffer needs every offspring's transitions.
  [[nodiscard]] bool needs_transitions() const noexcept { return true; }

  /**
   * @brief Builds the buffer, the conditioned critic and actor, and the PG operator.
   * @param ctx the loop context. @param rng initial weights (critic, then actors).
   */
  template <class Ctx>
  void setup(Ctx& ctx, Rng& rng) {
    const auto& env = ctx.environment;
    const std::size_t f = env.feature_size();
    rl::ReplayBufferLayout layout = detail::buffer_layout(env, f);  // d' per step
    layout.episode_descriptor_size = f;                             // d
    buffer_ = std::make_unique<rl::ReplayBuffer<float>>(layout, p_.buffer_capacity);
    plain_ = std::make_unique<nn::TeamLayout>(ctx.layout);
    conditioned_ = std::make_unique<nn::TeamLayout>(rl::conditioned_layout(ctx.layout, f));
    rl::Matd3Params m = p_.matd3;
    m.critic.conditioning_size = f;
    learner_ = std::make_unique<rl::Matd3<float>>(env.state_size(), *conditioned_, m, rng);
    targets_ = std::make_unique<rl::TargetActorValues<float>>(
        *conditioned_, learner_->actor().target_parameters(), m.smoothing);
    pg_ = std::make_unique<variation::PolicyGradient<float>>(ctx.layout, p_.policy_gradient);
    lower_.assign(f, 0.0);
    upper_.assign(f, 1.0);
    if (!p_.descriptor_lower.empty()) lower_ = p_.descriptor_lower;
    if (!p_.descriptor_upper.empty()) upper_ = p_.descriptor_upper;
    if (lower_.size() != f || upper_.size() != f) {
      throw ConfigError("DcgEmitter: descriptor_lower and descriptor_upper need " +
                        std::to_string(f) + " values each");
    }
    for (std::size_t k = 0; k < f; ++k) {
      if (!(upper_[k] > lower_[k])) {
        throw ConfigError("DcgEmitter: descriptor box dimension " + std::to_string(k) + " is empty");
      }
    }
  }

  /**
   * @brief `critic_steps` steps of the conditioned critic, the conditioned actor every
   * `policy_delay` steps (see the class).
   * @param ctx the loop context (its thread pool runs the critic's heads).
   * @param rng batches and smoothing noise.
   */
  template <class Ctx>
  void prepare(Ctx& ctx, Rng& rng) {
    require_setup();
    targets_->rebind(learner_->actor().target_parameters());
    if (!trainable()) return;
    const auto& mp = p_.matd3;
    stats_ = {};
    for (std::size_t k = 0; k < p_.critic_steps; ++k) {
      buffer_->sample(batch_, mp.batch_size, rng);
      relabelled_rewards(batch_, rewards_);
      // The conditioned actors read [o_a; d'], the critic d'; only the fields the critic and
      // actor steps read are copied.
      conditioned_batch_.states = batch_.states;
      conditioned_batch_.actions = batch_.actions;
      conditioned_batch_.dones = batch_.dones;
      conditioned_batch_.next_states = batch_.next_states;
      conditioned_batch_.slots = batch_.slots;
      rl::conditioned_inputs<float>(*plain_, batch_.observations, batch_.fragment_descriptors,
                                    conditioned_batch_.observations);
      rl::conditioned_inputs<float>(*plain_, batch_.next_observations, batch_.fragment_descriptors,
                                    conditioned_batch_.next_observations);
      const bool actor_turn = ((steps_ + 1) % mp.policy_delay) == 0;
      const rl::AfterUpdate after = mp.critic_target_every_step || actor_turn
                                        ? rl::AfterUpdate::soft_update_targets
                                        : rl::AfterUpdate::nothing;
      stats_.critic_loss += learner_->critic_step(conditioned_batch_, batch_.fragment_descriptors,
                                                  rewards_, *targets_, rng, ctx.pool, after);
      ++stats_.critic_steps;
      ++steps_;
      if (actor_turn) {
        stats_.actor_q +=
            learner_->actor().update(learner_->critic(), conditioned_batch_, batch_.fragment_descriptors);
        learner_->actor().soft_update_target();
        ++stats_.actor_steps;
      }
    }
    stats_.critic_loss /= static_cast<double>(stats_.critic_steps);
    if (stats_.actor_steps > 0) stats_.actor_q /= static_cast<double>(stats_.actor_steps);
  }

  /**
   * @brief PG offspring, then injected conditioned actors, into [first, first + count).
   * @param ctx the loop context (archive, thread pool).
   * @param rng parents, injected descriptors and PG batches.
   * @param out the batch. @param first first column. @param count number of offspring.
   */
  template <class Ctx>
  void emit(Ctx& ctx, Rng& rng, MatrixX<float>& out, std::size_t first, std::size_t count) {
    require_setup();
    targets_by_column_.clear();
    if (count == 0) return;
    const double parts[2] = {1.0 - p_.injection_share, p_.injection_share};
    const auto split = apportion(count, parts);
    const std::size_t n_pg = split[0], n_ai = split[1];
    const auto& archive = ctx.archive;
    const auto size = static_cast<Eigen::Index>(archive.solution_size());
    const auto f = static_cast<Eigen::Index>(archive.descriptor_size());
    if (n_pg > 0) {
      MatrixX<float> parents(size, static_cast<Eigen::Index>(n_pg));
      MatrixX<float> targets(f, static_cast<Eigen::Index>(n_pg));
      const auto cells = archive.sample(rng, n_pg);
      for (std::size_t c = 0; c < n_pg; ++c) {
        const auto col = static_cast<Eigen::Index>(c);
        parents.col(col) = ConstVectorMap<float>(archive.solution(cells[c]).data(), size);
        normalise(archive.descriptor(cells[c]), targets.col(col));
        targets_by_column_[first + c] = targets.col(col);
      }
      auto children = out.middleCols(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(n_pg));
      if (trainable()) {
        const Rng pg_rng = rng.split(0);
        pg_->apply_batch(pg_rng, parents, children, learner_->critic(), *buffer_, ctx.pool, targets);
      } else {
        children = parents;
      }
    }
    for (std::size_t c = 0; c < n_ai; ++c) {
      VectorX<float> d(f);
      normalise(archive.descriptor(archive.sample(rng, 1)[0]), d);
      const std::size_t column = first + n_pg + c;
      rl::fold_descriptor<float>(*plain_, *conditioned_, learner_->actor().parameters(),
                                 std::span<const float>(d.data(), static_cast<std::size_t>(f)),
                                 std::span<float>(out.col(static_cast<Eigen::Index>(column)).data(),
                                                  static_cast<std::size_t>(size)));
      targets_by_column_[column] = std::move(d);
    }
  }

  /**
   * @brief Adds every valid episode with its normalised d and its target d'.
   * @param ctx the loop context (unused). @param batch the teams (unused).
   * @param results their results, with transitions.
   */
  template <class Ctx, class Batch, class Results>
  void observe(Ctx& ctx, const Batch& batch, const Results& results) {
    (void)ctx;
    (void)batch;
    require_setup();
    for (std::size_t j = 0; j < results.size(); ++j) {
      const auto& r = results[j];
      if (!r.valid || r.transitions.steps == 0) continue;
      const auto& tr = r.transitions;
      VectorX<float> d(static_cast<Eigen::Index>(tr.feature_size));
      normalise(r.descriptor, d);
      const auto it = targets_by_column_.find(j);
      const VectorX<float>& target = it != targets_by_column_.end() ? it->second : d;
      buffer_->add_episode(tr, target.replicate(1, static_cast<Eigen::Index>(tr.steps)), d);
    }
    targets_by_column_.clear();
  }

  /**
   * @brief DCG-ME's relabelled rewards of a batch: exp(-||d - d'|| / l) max(r + offset, 0)
   * with d the batch's episode descriptors and d' its targets.
   * @param batch a batch of buffer(). @param out 1 x batch.size().
   */
  void relabelled_rewards(const rl::Batch<float>& batch, MatrixX<float>& out) const {
    out.resize(1, static_cast<Eigen::Index>(batch.size()));
    similarity_.similarity(batch.episode_descriptors, batch.fragment_descriptors, out);
    out.array() *= (batch.rewards.array() + static_cast<float>(p_.reward_offset)).cwiseMax(0.0f);
  }

  /// Maps a descriptor of the archive's box to [-1, 1] (after setup()).
  template <class Out>
  void normalise(std::span<const float> d, Out&& out) const {
    for (std::size_t k = 0; k < d.size(); ++k) {
      out(static_cast<Eigen::Index>(k)) =
          static_cast<float>(2.0 * (d[k] - lower_[k]) / (upper_[k] - lower_[k]) - 1.0);
    }
  }

  /// The replay buffer (after setup()).
  [[nodiscard]] const rl::ReplayBuffer<float>& buffer() const { require_setup(); return *buffer_; }
  /// The conditioned critic and actor (after setup()).
  [[nodiscard]] const rl::Matd3<float>& learner() const { require_setup(); return *learner_; }
  /// The plain (archive) and conditioned team layouts (after setup()).
  [[nodiscard]] const nn::TeamLayout& conditioned_layout() const { require_setup(); return *conditioned_; }
  /// Losses of the last prepare().
  [[nodiscard]] const rl::Matd3Stats& last_stats() const noexcept { return stats_; }

  /// Writes the buffer, the critic and conditioned actor, and the step counter.
  void save(std::ostream& os) const {
    require_setup();
    buffer_->save(os);
    learner_->save(os);
    io::RecordWriter w("emitter.dcg", 1);
    w.put<std::uint64_t>(steps_);
    w.write(os);
  }

  /// Restores what save() wrote. @throws miqd::FormatError on a truncated or foreign stream.
  void load(std::istream& is) {
    require_setup();
    auto buffer = rl::ReplayBuffer<float>::load(is);
    if (!(buffer.layout() == buffer_->layout())) {
      throw FormatError("DcgEmitter::load: the saved replay buffer has another layout");
    }
    learner_->load(is);
    io::RecordReader r = io::read_record(is, "emitter.dcg", 1);
    const auto steps = r.get<std::uint64_t>();
    r.expect_end();
    *buffer_ = std::move(buffer);
    steps_ = steps;
  }

 private:
  bool trainable() const {
    return buffer_->size() >= p_.matd3.batch_size && buffer_->size() >= p_.policy_gradient.batch_size;
  }
  void require_setup() const {
    if (!buffer_) throw Error("DcgEmitter: used before setup() (it is called by QdLoop's constructor)");
  }

  DcgEmitterParams p_;
  intrinsic::BdDistance<float> similarity_;
  std::unique_ptr<rl::ReplayBuffer<float>> buffer_;
  std::unique_ptr<nn::TeamLayout> plain_, conditioned_;
  std::unique_ptr<rl::Matd3<float>> learner_;
  std::unique_ptr<rl::TargetActorValues<float>> targets_;
  std::unique_ptr<variation::PolicyGradient<float>> pg_;
  std::vector<double> lower_, upper_;
  std::unordered_map<std::size_t, VectorX<float>> targets_by_column_;
  rl::Batch<float> batch_, conditioned_batch_;
  MatrixX<float> rewards_;
  rl::Matd3Stats stats_{};
  std::uint64_t steps_ = 0;
};

}  // namespace miqd::algorithm
