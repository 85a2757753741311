/**
 * @file
 * @brief algorithm::MiqdEmitter: MIQD's descriptor-conditioned policy-gradient offspring,
 * with the mutual-information intrinsic reward and population-based target values.
 */
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <type_traits>
#include <vector>

#include <miqd/algorithm/candidate_teams.hpp>
#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

namespace detail {
// An intrinsic reward whose training step splits into its random draws and the rest
// (intrinsic::Mine::draw_marginals and train(batch, perm)).
template <class I>
concept SplitTrainableReward =
    requires(I& r, const I& cr, const rl::Batch<float>& b, std::vector<std::size_t>& perm,
             Rng& rng) {
      cr.draw_marginals(std::size_t{}, rng, perm);
      r.train(b, std::span<const std::size_t>(perm));
    };
}  // namespace detail

/// @brief How the PG offspring's target descriptor fd* is drawn (the paper: "randomly").
enum class TargetDescriptor {
  archive_elite,  ///< the descriptor of an elite drawn uniformly from the archive
  uniform_box,    ///< uniform in the descriptor box [0, 1]^F
};

/// @brief Hyper-parameters of algorithm::MiqdEmitter; each choice the paper leaves open
/// is a field with a documented default.
struct MiqdEmitterParams {
  double share = 0.5;                 ///< fraction of each batch filled with PG offspring (apportioned by the loop)
  std::size_t critic_steps = 300;     ///< critic (and MINE) steps per iteration, as PGA-ME's budget
  std::size_t batch_size = 256;       ///< transitions per critic / MINE step
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< replay buffer size (1e6)
  double mi_weight = 1.0;             ///< lambda of y = r + lambda I(s,u;fd*) + ...: 1 as in the paper's eq. 8
  TargetDescriptor target = TargetDescriptor::archive_elite;  ///< how fd* of an offspring is drawn
  rl::TwinCriticParams critic{};      ///< twin conditioned critic Q(s, u, fd) (256-256, lr 3e-4, gamma 0.99, tau 0.005)
  rl::TargetSmoothingParams smoothing{};  ///< MATD3 target policy smoothing on neighbours' actions (0.2 / 0.5)
  intrinsic::MineParams mine{};       ///< statistics network T(s, u, fd) when the intrinsic reward is intrinsic::Mine (256-256, lr 1e-4, alpha 0.01)
  variation::PolicyGradientParams policy_gradient{};  ///< 100 Adam steps, lr 1e-3, batch 256 (eq. 9 with fd*)
};

/**
 * @brief MIQD's gradient emitter (MIQD paper, section 4): parents from the archive climb a
 * critic conditioned on a target fragment descriptor, Q(s, u, fd*).
 *
 * @tparam Descriptor a descriptor::StepDescriptor: what each stored transition is
 *         conditioned on. descriptor::FragmentDescriptor (the paper, eqs. 6-7) or
 *         descriptor::EpisodeDescriptor (the full-episode ablation, Figure 3).
 * @tparam Intrinsic an intrinsic::IntrinsicReward I(s, u; fd*) added to r with weight
 *         `mi_weight`: intrinsic::Mine (the paper, eqs. 8 and 10-11) or intrinsic::None
 *         (the ablation without behavioural reward, Figure 5). A type constructible as
 *         `Intrinsic(x_size, z_size, rng, params.mine)` is built so; any other is
 *         default-constructed. A TrainableIntrinsicReward takes one step per critic step;
 *         one that does not exist is not trained.
 * @tparam Candidates an algorithm::CandidateTeams: whose target actions give the max in
 *         the target. NearestArchiveTeams (the N_K elites nearest fd*, eq. 13) or
 *         RandomArchiveTeams (N-hat uniform elites, eq. 12; Figure 6's ablation).
 *
 * **Data.** Every valid episode of the batch enters the replay buffer with, for each step,
 * the descriptor `Descriptor` gives it: by default the fragment descriptor fd_t (eqs. 6-7:
 * features averaged over a centred window of 2K + 1 steps, twice, truncated at the episode
 * edges).
 *
 * **Critic and MINE (prepare).** Each of `critic_steps` steps draws a batch and one target
 * descriptor fd* (the fd_t of a uniformly chosen transition of the batch, so that targets
 * follow the behaviours that occur). Then:
 * 1. MINE's statistics network T takes one step on the joint pairs ((s, u), fd_t) of the
 *    batch against shuffled marginals (Belghazi et al., 2018, with the moving-average
 *    correction); its per-step reward I(s, u; fd*) = T(s, u, fd*) - log m is the paper's
 *    step-level decomposition of the fragment mutual information;
 * 2. the target y = r + lambda I(s, u; fd*) + gamma (1 - done) max_{i in N_K(fd*)} min_j
 *    Q'_j(s', pi_i(o'), fd*), where N_K(fd*) are the teams `Candidates` picks (by default
 *    the N_K = 3 archive elites nearest fd*, population-based target values, eq. 13) and
 *    the actions get MATD3 smoothing;
 * 3. both critic heads take one Adam step on (Q_j(s, u, fd*) - y)^2; targets are Polyak
 *    averaged.
 *
 * **What runs in parallel (prepare).** The steps form one chain, and everything drawn
 * from the stream (batches, shuffles, fd*, random candidates, smoothing noise) is drawn
 * on the caller in the order above. On the loop's thread pool:
 * - the two target heads score the candidates' actions as two tasks (rl::TeamSetMaxValues
 *   on a pool), and the two online heads take their Adam and Polyak steps as two tasks
 *   (rl::TwinCritic);
 * - when the intrinsic reward's step splits into its draws and its computation (MINE:
 *   draw_marginals() and train(batch, perm)), MINE's step k + 1 is a third task beside
 *   the critic's step k. It reads only batch k + 1 and writes only MINE, while critic step
 *   k reads batch k and targets y_k computed before (with MINE after its step k), so the
 *   overlap changes no value: batch k + 1 and its shuffle are drawn right after y_k, which
 *   is where the serial order draws them.
 * Each task is one network's own computation, and results are combined on the caller in
 * a fixed order (loss of head 1, then head 2; MINE estimates step by step), so the critic,
 * MINE and the statistics are bit for bit the same for any thread count.
 *
 * **Offspring (emit).** Each parent drawn uniformly from the archive gets its own fd*
 * (`target`), and every agent's actor climbs dQ_1(s, u, fd*)/du_a (eq. 9) on buffer
 * batches, concurrently on the loop's thread pool.
 *
 * The paper's ablations are this emitter with one part swapped (algorithm::MiqdEpisodeDescriptor,
 * algorithm::MiqdNoMutualInformation, algorithm::MiqdRandomPolicies).
 *
 * Models algorithm::Emitter; buffer, critic and a learned intrinsic reward are
 * checkpointed by save()/load().
 */
template <descriptor::StepDescriptor Descriptor = descriptor::FragmentDescriptor,
          intrinsic::IntrinsicReward Intrinsic = intrinsic::Mine<float>,
          class Candidates = NearestArchiveTeams>
class MiqdEmitter {
 public:
  using descriptor_type = Descriptor;  ///< per-step conditioning of the stored transitions
  using intrinsic_type = Intrinsic;    ///< I(s, u; fd*) of the target
  using candidates_type = Candidates;  ///< teams whose actions bootstrap the target

  /**
   * @param params share, budgets and every open choice of the method.
   * @param descriptor the per-step descriptor (e.g. FragmentDescriptor({.half_window = 25})).
   * @param candidates the target's candidate teams (e.g. NearestArchiveTeams(3)).
   */
  explicit MiqdEmitter(MiqdEmitterParams params = {}, Descriptor descriptor = Descriptor(),
                       Candidates candidates = Candidates())
      : p_(std::move(params)), descriptor_(std::move(descriptor)), candidates_(std::move(candidates)) {
    if (!(p_.share >= 0.0 && p_.share <= 1.0)) {
      throw ConfigError("MiqdEmitter: share must be in [0, 1], got " + std::to_string(p_.share));
    }
    if (!(p_.mi_weight >= 0.0) || !std::isfinite(p_.mi_weight)) {
      throw ConfigError("MiqdEmitter: mi_weight (lambda) must be finite and >= 0");
    }
  }

  /// The parameters.
  [[nodiscard]] const MiqdEmitterParams& params() const noexcept { return p_; }
  /// The per-step descriptor part.
  [[nodiscard]] const Descriptor& descriptor() const noexcept { return descriptor_; }
  /// The candidate-teams part.
  [[nodiscard]] const Candidates& candidates() const noexcept { return candidates_; }

  /// This emitter's share of each batch (the loop apportions the batch, see apportion()).
  [[nodiscard]] double share() const noexcept { return p_.share; }

  /// The buffer needs every offspring's transitions.
  [[nodiscard]] bool needs_transitions() const noexcept { return true; }

  /**
   * @brief Builds buffer, conditioned critic, MINE and PG operator for the loop's teams.
   * @param ctx the loop context. @param rng initial weights of critic and MINE.
   */
  template <class Ctx>
  void setup(Ctx& ctx, Rng& rng) {
    const auto& env = ctx.environment;
    const rl::ReplayBufferLayout layout = detail::buffer_layout(env, env.feature_size());
    buffer_ = std::make_unique<rl::ReplayBuffer<float>>(layout, p_.buffer_capacity);
    rl::TwinCriticParams critic = p_.critic;
    critic.conditioning_size = env.feature_size();
    critic_ = std::make_unique<rl::TwinCritic<float>>(layout.state_size, layout.action_size, critic, rng);
    const std::size_t x_size = layout.state_size + layout.action_size;
    if constexpr (std::is_constructible_v<Intrinsic, std::size_t, std::size_t, Rng&,
                                          const intrinsic::MineParams&>) {
      intrinsic_ = std::make_unique<Intrinsic>(x_size, env.feature_size(), rng, p_.mine);
    } else {
      intrinsic_ = std::make_unique<Intrinsic>();
    }
    targets_ = std::make_unique<rl::TeamSetMaxValues<float>>(ctx.layout, p_.smoothing);
    pg_ = std::make_unique<variation::PolicyGradient<float>>(ctx.layout, p_.policy_gradient);
  }

  /**
   * @brief `critic_steps` steps of MINE and of the conditioned critic (see the class).
   * @param ctx the loop context (archive: the neighbours N_K(fd*)).
   * @param rng batches, fd* choices, marginal shuffles and smoothing noise.
   */
  template <class Ctx>
  void prepare(Ctx& ctx, Rng& rng) {
    require_setup();
    if (!trainable() || ctx.archive.empty()) return;
    parallel::ThreadPool* pool = &ctx.pool;
    double critic_loss = 0, mi = 0;
    const std::size_t steps = p_.critic_steps;
    if constexpr (detail::SplitTrainableReward<Intrinsic>) {
      // MINE's step k + 1 beside the critic's step k (see the class).
      std::size_t cur = 0;
      if (steps > 0) {
        buffer_->sample(batches_[cur], p_.batch_size, rng);
        intrinsic_->draw_marginals(batches_[cur].size(), rng, perm_);
        mi += intrinsic_->train(batches_[cur], std::span<const std::size_t>(perm_));
      }
      for (std::size_t k = 0; k < steps; ++k) {
        const rl::Batch<float>& batch = batches_[cur];
        pick_target(batch, rng);
        td_targets_impl(ctx.archive, batch, fd_pick_, rng, y_, pool);
        const bool more = k + 1 < steps;
        rl::Batch<float>& next = batches_[1 - cur];
        if (more) {
          buffer_->sample(next, p_.batch_size, rng);
          intrinsic_->draw_marginals(next.size(), rng, perm_);
        }
        double next_mi = 0;
        critic_loss += critic_->update(
            batch.states, batch.actions, fd_star_, y_, pool, rl::AfterUpdate::soft_update_targets,
            [&] {
              if (more) next_mi = intrinsic_->train(next, std::span<const std::size_t>(perm_));
            });
        if (more) mi += next_mi;
        cur = 1 - cur;
      }
    } else {
      rl::Batch<float>& batch = batches_[0];
      for (std::size_t k = 0; k < steps; ++k) {
        buffer_->sample(batch, p_.batch_size, rng);
        if constexpr (intrinsic::TrainableIntrinsicReward<Intrinsic>) {
          mi += intrinsic_->train(batch, rng);
        }
        pick_target(batch, rng);
        td_targets_impl(ctx.archive, batch, fd_pick_, rng, y_, pool);
        critic_loss += critic_->update(batch.states, batch.actions, fd_star_, y_, *pool,
                                       rl::AfterUpdate::soft_update_targets);
      }
    }
    last_critic_loss_ = critic_loss / static_cast<double>(steps);
    last_mi_ = mi / static_cast<double>(steps);
  }

  /**
   * @brief The TD targets of one critic step (step 2 above) for `batch` and one target
   * descriptor: y = r + lambda I(s, u; fd*) + gamma (1 - done) max_{i in N_K(fd*)} min_j
   * Q'_j(s', pi_i(o'), fd*).
   *
   * prepare() calls it once per critic step; it is public so that the target's parts can
   * be checked on a fixed batch. Afterwards candidate_teams() holds the N_K(fd*) teams.
   *
   * @param archive the elites (the candidates N_K(fd*) are its nearest to fd*).
   * @param batch transitions sampled from buffer().
   * @param fd_star the target descriptor, feature_size values.
   * @param rng smoothing noise of the candidates' actions.
   * @param y output, 1 x batch.size().
   */
  template <class Archive>
  void td_targets(const Archive& archive, const rl::Batch<float>& batch,
                  const Eigen::Ref<const VectorX<float>>& fd_star, Rng& rng, MatrixX<float>& y) {
    td_targets_impl(archive, batch, fd_star, rng, y, nullptr);
  }

  /**
   * @brief As td_targets(archive, batch, fd_star, rng, y), the target heads as two tasks
   * on `pool` (the same targets for any pool size).
   * @param archive the elites. @param batch transitions sampled from buffer().
   * @param fd_star the target descriptor. @param rng smoothing noise.
   * @param y output, 1 x batch.size(). @param pool runs the target heads.
   */
  template <class Archive>
  void td_targets(const Archive& archive, const rl::Batch<float>& batch,
                  const Eigen::Ref<const VectorX<float>>& fd_star, Rng& rng, MatrixX<float>& y,
                  parallel::ThreadPool& pool) {
    td_targets_impl(archive, batch, fd_star, rng, y, &pool);
  }

 private:
  // One target descriptor for a step, drawn from the fragments that occurred.
  void pick_target(const rl::Batch<float>& batch, Rng& rng) {
    const auto pick = static_cast<Eigen::Index>(
        rng.uniform_int(static_cast<std::uint64_t>(batch.size())));
    fd_pick_ = batch.fragment_descriptors.col(pick);
  }

  template <class Archive>
  void td_targets_impl(const Archive& archive, const rl::Batch<float>& batch,
                       const Eigen::Ref<const VectorX<float>>& fd_star, Rng& rng,
                       MatrixX<float>& y, parallel::ThreadPool* pool) {
    require_setup();
    const auto n = static_cast<Eigen::Index>(batch.size());
    fd_star_ = fd_star.replicate(1, n);
    std::vector<std::span<const float>> teams;
    for (auto c : candidate_cells(archive, fd_star, rng)) teams.push_back(archive.solution(c));
    targets_->set_teams(std::move(teams));
    rewards_ = batch.rewards;
    if (p_.mi_weight > 0) {
      bonus_.resize(1, n);
      intrinsic_->rewards(batch, fd_star_.leftCols(1), bonus_);
      rewards_ += static_cast<float>(p_.mi_weight) * bonus_;
    }
    next_.resize(1, n);
    if (pool != nullptr) {
      targets_->next_values(*critic_, batch, fd_star_, rng, next_, *pool);
    } else {
      targets_->next_values(*critic_, batch, fd_star_, rng, next_);
    }
    y.resize(1, n);
    critic_->compute_targets(rewards_, batch.dones, next_, y);
  }

 public:
  /**
   * @brief The cells whose teams bootstrap the target for `fd` (by default N_K(fd), the
   * elites nearest fd, eq. 13).
   * @param archive the elites. @param fd a descriptor, feature_size values.
   * @param rng randomness of a random choice (RandomArchiveTeams).
   */
  template <class Archive>
  [[nodiscard]] std::vector<std::size_t> candidate_cells(
      const Archive& archive, const Eigen::Ref<const VectorX<float>>& fd, Rng& rng) {
    static_assert(CandidateTeams<Candidates, Archive>,
                  "MiqdEmitter: Candidates must model miqd::algorithm::CandidateTeams "
                  "(include/miqd/algorithm/candidate_teams.hpp)");
    return candidates_.cells(
        archive, std::span<const float>(fd.data(), static_cast<std::size_t>(fd.size())), rng);
  }

  /// The candidate teams of the last td_targets() (views into the archive).
  [[nodiscard]] std::span<const std::span<const float>> candidate_teams() const {
    require_setup();
    return targets_->teams();
  }

  /**
   * @brief PG offspring towards their own fd* into columns [first, first + count).
   * @param ctx the loop context (archive, thread pool).
   * @param rng parents, fd* and PG batches.
   * @param out the batch. @param first first column. @param count number of offspring.
   */
  template <class Ctx>
  void emit(Ctx& ctx, Rng& rng, MatrixX<float>& out, std::size_t first, std::size_t count) {
    require_setup();
    if (count == 0) return;
    const auto size = static_cast<Eigen::Index>(ctx.archive.solution_size());
    const auto F = static_cast<Eigen::Index>(ctx.archive.descriptor_size());
    MatrixX<float> parents(size, static_cast<Eigen::Index>(count));
    MatrixX<float> targets(F, static_cast<Eigen::Index>(count));
    const auto cells = ctx.archive.sample(rng, count);
    for (std::size_t c = 0; c < count; ++c) {
      const auto col = static_cast<Eigen::Index>(c);
      parents.col(col) = ConstVectorMap<float>(ctx.archive.solution(cells[c]).data(), size);
      if (p_.target == TargetDescriptor::archive_elite) {
        const auto other = ctx.archive.sample(rng, 1)[0];
        targets.col(col) = ConstVectorMap<float>(ctx.archive.descriptor(other).data(), F);
      } else {
        for (Eigen::Index f = 0; f < F; ++f) targets(f, col) = static_cast<float>(rng.uniform());
      }
    }
    auto children = out.middleCols(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(count));
    if (!trainable()) {
      children = parents;
      return;
    }
    const Rng pg_rng = rng.split(0);
    pg_->apply_batch(pg_rng, parents, children, *critic_, *buffer_, ctx.pool, targets);
  }

  /**
   * @brief Adds every valid episode, with its per-step descriptors, to the buffer.
   * @param ctx the loop context (unused). @param batch the teams (unused).
   * @param results their results, with transitions.
   */
  template <class Ctx, class Batch, class Results>
  void observe(Ctx& ctx, const Batch& batch, const Results& results) {
    (void)ctx;
    (void)batch;
    require_setup();
    const VectorX<float> no_episode_descriptor;
    for (const auto& r : results) {
      if (!r.valid || r.transitions.steps == 0) continue;
      const auto& tr = r.transitions;
      const auto F = tr.feature_size;
      step_descriptors_.resize(static_cast<Eigen::Index>(F), static_cast<Eigen::Index>(tr.steps));
      descriptor_.per_step(tr.features, F, r.descriptor,
                           std::span<float>(step_descriptors_.data(),
                                            static_cast<std::size_t>(step_descriptors_.size())));
      const auto& fd = step_descriptors_;
      buffer_->add_episode(tr, fd, no_episode_descriptor);
    }
  }

  /// The replay buffer (after setup()).
  [[nodiscard]] const rl::ReplayBuffer<float>& buffer() const { require_setup(); return *buffer_; }
  /// The conditioned critic (after setup()).
  [[nodiscard]] const rl::TwinCritic<float>& critic() const { require_setup(); return *critic_; }
  /// The intrinsic reward, e.g. MINE's statistics network T(s, u, fd) (after setup()).
  [[nodiscard]] const Intrinsic& intrinsic() const { require_setup(); return *intrinsic_; }
  /// Mean TD loss of the last prepare().
  [[nodiscard]] double last_critic_loss() const noexcept { return last_critic_loss_; }
  /// Mean MINE estimate of I((s, u); fd) over the last prepare(), in nats (0 when the
  /// intrinsic reward is not trained).
  [[nodiscard]] double last_mutual_information() const noexcept { return last_mi_; }

  /// Writes buffer, critic and the intrinsic reward's learned state.
  void save(std::ostream& os) const {
    require_setup();
    buffer_->save(os);
    critic_->save(os);
    if constexpr (requires { intrinsic_->save(os); }) intrinsic_->save(os);
  }

  /// Restores what save() wrote. @throws miqd::FormatError on a truncated or foreign stream.
  void load(std::istream& is) {
    require_setup();
    auto buffer = rl::ReplayBuffer<float>::load(is);
    if (!(buffer.layout() == buffer_->layout())) {
      throw FormatError("MiqdEmitter::load: the saved replay buffer has another layout");
    }
    critic_->load(is);
    if constexpr (requires { intrinsic_->load(is); }) intrinsic_->load(is);
    *buffer_ = std::move(buffer);
  }

 private:
  bool trainable() const {
    return buffer_->size() >= p_.batch_size && buffer_->size() >= p_.policy_gradient.batch_size;
  }
  void require_setup() const {
    if (!buffer_) throw Error("MiqdEmitter: used before setup() (it is called by QdLoop's constructor)");
  }

  MiqdEmitterParams p_;
  Descriptor descriptor_;
  Candidates candidates_;
  std::unique_ptr<rl::ReplayBuffer<float>> buffer_;
  std::unique_ptr<rl::TwinCritic<float>> critic_;
  std::unique_ptr<Intrinsic> intrinsic_;
  std::unique_ptr<rl::TeamSetMaxValues<float>> targets_;
  std::unique_ptr<variation::PolicyGradient<float>> pg_;
  std::array<rl::Batch<float>, 2> batches_;  // step k's batch and step k + 1's (MINE beside)
  std::vector<std::size_t> perm_;            // MINE's marginal shuffle of the next batch
  VectorX<float> fd_pick_;
  MatrixX<float> fd_star_, rewards_, bonus_, next_, y_, step_descriptors_;
  double last_critic_loss_ = 0, last_mi_ = 0;
};

}  // namespace miqd::algorithm
