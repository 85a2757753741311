/**
 * @file
 * @brief algorithm::MiqdEmitter: MIQD's descriptor-conditioned policy-gradient offspring,
 * with the mutual-information intrinsic reward and population-based target values.
 */
#pragma once

#include <cmath>
#include <cstddef>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

#include <miqd/algorithm/candidate_teams.hpp>
#include <miqd/algorithm/gradient_emitter.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/descriptor/concepts.hpp>
#include <miqd/descriptor/episode.hpp>
#include <miqd/descriptor/fragment.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/concepts.hpp>
#include <miqd/intrinsic/mine.hpp>
#include <miqd/intrinsic/none.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of algorithm::MiqdEmitter; each choice the paper leaves open
/// is a field with a documented default.
struct MiqdEmitterParams {
  double share = 0.5;                 ///< fraction of each batch filled with PG offspring (apportioned by the loop)
  std::size_t critic_steps = 300;     ///< critic (and MINE) steps per iteration, as PGA-ME's budget
  std::size_t batch_size = 256;       ///< transitions per critic / MINE step
  std::size_t buffer_capacity = rl::ReplayBuffer<>::default_capacity;  ///< replay buffer size (1e6)
  rl::TwinCriticParams critic{};      ///< twin conditioned critic Q(s, u, fd) (256-256, lr 3e-4, gamma 0.99, tau 0.005)
  rl::TargetSmoothingParams smoothing{};  ///< MATD3 target policy smoothing on neighbours' actions (0.2 / 0.5)
  variation::PolicyGradientParams policy_gradient{};  ///< 100 Adam steps, lr 1e-3, batch 256 (eq. 9 with fd*)
  /// lambda of y = r + lambda I(s,u;fd*) + ...: 1 as in the paper's eq. 8 (the MI weight).
  double intrinsic_weight = 1.0;
  /// I as the reward gives it (the paper's eq. 8), or rescaled over each critic batch to
  /// the spread of r (IntrinsicScale::reward_std: a scale-free reading of lambda).
  IntrinsicScale intrinsic_scale = IntrinsicScale::none;
  TargetDescriptor target = TargetDescriptor::archive_elite;  ///< how fd* of an offspring is drawn
  /// fd* per critic batch: 1 (the default) one for the whole batch; G > 1 one per run of
  /// batch_size / G consecutive transitions (drawn among the run's d_t, with the run's own
  /// N_K(fd*)); batch_size conditions every transition on its own d_t (BatchTarget).
  std::size_t target_groups = 1;
  intrinsic::MineParams mine{};       ///< statistics network T(s, u, fd) when the intrinsic reward is intrinsic::Mine (256-256, lr 1e-4, alpha 0.01); its batch_size is set to batch_size (MINE steps on the critic's batches)

  /// Budgets and networks for a small task (GradientEmitterParams::small(), with a 32-32
  /// MINE at lr 1e-3); lambda stays the paper's 1, to be set for the task's reward scale.
  static MiqdEmitterParams small() {
    const GradientEmitterParams g = GradientEmitterParams::small();
    MiqdEmitterParams p;
    p.critic_steps = g.critic_steps;
    p.batch_size = g.batch_size;
    p.buffer_capacity = g.buffer_capacity;
    p.critic = g.critic;
    p.policy_gradient = g.policy_gradient;
    p.mine.hidden = {32, 32};
    p.mine.lr = 1e-3;
    return p;
  }
};

/**
 * @brief MIQD's gradient emitter (MIQD paper, section 4): parents from the archive climb a
 * critic conditioned on a target fragment descriptor, Q(s, u, fd*). It is
 * algorithm::GradientEmitter over BatchTarget<Descriptor>, `Intrinsic` (added with weight
 * lambda) and ArchiveTargets<Candidates>, with MiqdEmitterParams mapped onto those parts.
 *
 * @tparam Descriptor a descriptor::StepDescriptor: what each stored transition is
 *         conditioned on. descriptor::FragmentDescriptor (the paper, eqs. 6-7) or
 *         descriptor::EpisodeDescriptor (the full-episode ablation, Figure 3).
 * @tparam Intrinsic an intrinsic::IntrinsicReward I(s, u; fd*), always *added* to r with
 *         weight `intrinsic_weight` (RewardUse::add, eq. 8): intrinsic::Mine (the paper, eqs. 8
 *         and 10-11), intrinsic::None (the ablation without behavioural reward, Figure 5:
 *         the critic learns r), intrinsic::BdDistance (a similarity bonus
 *         exp(-||fd_t - fd*|| / l) instead of the mutual information), intrinsic::Novelty
 *         or a reward of one's own. Its parameters are the constructor's `intrinsic`
 *         argument; left out, MINE's are `params.mine` and a reward with a `source` reads
 *         the stored fragment descriptors fd_t (DescriptorSource::fragment), the per-step
 *         descriptors this emitter stores. A trainable one takes one step per critic step.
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
 * MINE's step k + 1 runs beside the critic's step k on the loop's pool (GradientEmitter).
 *
 * **Offspring (emit).** Each parent drawn uniformly from the archive gets its own fd*
 * (`target`), and every agent's actor climbs dQ_1(s, u, fd*)/du_a (eq. 9) on buffer
 * batches, concurrently on the loop's thread pool.
 *
 * The paper's ablations are this emitter with one part swapped (algorithm::MiqdEpisodeDescriptor,
 * algorithm::MiqdNoMutualInformation, algorithm::MiqdRandomPolicies).
 */
template <descriptor::StepDescriptor Descriptor = descriptor::FragmentDescriptor,
          intrinsic::IntrinsicReward Intrinsic = intrinsic::Mine<float>,
          class Candidates = NearestArchiveTeams>
class MiqdEmitter
    : public GradientEmitter<BatchTarget<Descriptor>, Intrinsic, ArchiveTargets<Candidates>, RewardUse::add> {
 public:
  /// The GradientEmitter it is: MIQD adds its intrinsic reward, r + lambda I.
  using base_type = GradientEmitter<BatchTarget<Descriptor>, Intrinsic, ArchiveTargets<Candidates>, RewardUse::add>;
  /// The intrinsic reward's parameters (intrinsic::MineParams for MINE).
  using intrinsic_params_type = typename base_type::intrinsic_params_type;
  using descriptor_type = Descriptor;  ///< per-step conditioning of the stored transitions
  using candidates_type = Candidates;  ///< teams whose actions bootstrap the target

  /**
   * @param params share, budgets and every open choice of the method.
   * @param descriptor the per-step descriptor (e.g. FragmentDescriptor({.half_window = 25})).
   * @param candidates the target's candidate teams (e.g. NearestArchiveTeams(3)).
   * @param intrinsic the intrinsic reward's parameters (e.g. intrinsic::BdDistanceParams);
   *        left out, default_intrinsic_params(params). MINE's batch is the critic's
   *        whatever they say (it steps on the critic's batches).
   */
  explicit MiqdEmitter(MiqdEmitterParams params = {}, Descriptor descriptor = Descriptor(),
                       Candidates candidates = Candidates(),
                       std::optional<intrinsic_params_type> intrinsic = std::nullopt)
      : base_type(common(params), BatchTarget<Descriptor>(std::move(descriptor), params.target, params.target_groups),
                  ArchiveTargets<Candidates>(std::move(candidates), params.smoothing),
                  with_critic_batch(intrinsic ? std::move(*intrinsic) : default_intrinsic_params(params), params)),
        p_(std::move(params)) {}

  /**
   * @brief The intrinsic reward's parameters when none are given: MINE's `params.mine`;
   * for a reward whose parameters name a `source`, its defaults reading the stored fragment
   * descriptors (DescriptorSource::fragment); otherwise its defaults.
   * @param params the emitter's parameters.
   */
  static intrinsic_params_type default_intrinsic_params(const MiqdEmitterParams& params) {
    if constexpr (std::is_same_v<intrinsic_params_type, intrinsic::MineParams>) {
      return params.mine;
    } else if constexpr (requires(intrinsic_params_type p) { p.source = intrinsic::DescriptorSource::fragment; }) {
      intrinsic_params_type p{};
      p.source = intrinsic::DescriptorSource::fragment;
      return p;
    } else {
      return {};
    }
  }

  /// The parameters.
  [[nodiscard]] const MiqdEmitterParams& params() const noexcept { return p_; }
  /// The per-step descriptor part.
  [[nodiscard]] const Descriptor& descriptor() const noexcept { return this->conditioning().descriptor(); }
  /// The candidate-teams part.
  [[nodiscard]] const Candidates& candidates() const noexcept { return this->targets().candidates(); }

  /**
   * @brief The TD targets of one critic step for `batch` and one target descriptor:
   * y = r + lambda I(s, u; fd*) + gamma (1 - done) max_{i in N_K(fd*)} min_j
   * Q'_j(s', pi_i(o'), fd*). Afterwards candidate_teams() holds the N_K(fd*) teams.
   * @param archive the elites. @param batch transitions sampled from buffer().
   * @param fd_star the target descriptor, feature_size values.
   * @param rng smoothing noise of the candidates' actions (and a random choice of them).
   * @param y output, 1 x batch.size().
   * @param pool runs the target heads, or nullptr (the same targets either way).
   */
  template <class Archive>
  void td_targets(const Archive& archive, const rl::Batch<float>& batch,
                  const Eigen::Ref<const VectorX<float>>& fd_star, Rng& rng, MatrixX<float>& y,
                  parallel::ThreadPool* pool = nullptr) {
    const MatrixX<float> targets = fd_star;
    base_type::td_targets(archive, batch, targets.col(0).replicate(1, static_cast<Eigen::Index>(batch.size())),
                          targets, rng, y, pool);
  }

  /**
   * @brief The cells whose teams bootstrap the target for `fd` (by default N_K(fd), the
   * elites nearest fd, eq. 13).
   * @param archive the elites. @param fd a descriptor, feature_size values.
   * @param rng randomness of a random choice (RandomArchiveTeams).
   */
  template <class Archive>
  [[nodiscard]] std::vector<std::size_t> candidate_cells(const Archive& archive,
                                                         const Eigen::Ref<const VectorX<float>>& fd, Rng& rng) {
    return this->targets().cells(archive, fd, rng);
  }

  /// The candidate teams of the last td_targets() (views into the archive).
  [[nodiscard]] std::span<const std::span<const float>> candidate_teams() const {
    return this->targets().candidate_teams();
  }

 private:
  static GradientEmitterParams common(const MiqdEmitterParams& p) {
    if (!(p.intrinsic_weight >= 0.0) || !std::isfinite(p.intrinsic_weight)) {
      throw ConfigError("MiqdEmitter: intrinsic_weight (lambda) must be finite and >= 0");
    }
    return {.share = p.share, .critic_steps = p.critic_steps, .batch_size = p.batch_size,
            .buffer_capacity = p.buffer_capacity, .critic = p.critic,
            .policy_gradient = p.policy_gradient, .intrinsic_weight = p.intrinsic_weight,
            .intrinsic_scale = p.intrinsic_scale};
  }
  static intrinsic_params_type with_critic_batch(intrinsic_params_type ip, const MiqdEmitterParams& p) {
    if constexpr (std::is_same_v<intrinsic_params_type, intrinsic::MineParams>) {
      // MINE takes its step on each critic batch (eqs. 10-11 on the transitions the critic
      // learns from), so its batch is the critic's whatever the MINE parameters say.
      ip.batch_size = p.batch_size;
    }
    return ip;
  }

  MiqdEmitterParams p_;
};

}  // namespace miqd::algorithm
