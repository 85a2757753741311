/**
 * @file
 * @brief algorithm::QdLoop: the generic quality-diversity loop every algorithm of miqd runs.
 */
#pragma once

#include <cmath>
#include <optional>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <limits>
#include <ostream>
#include <span>
#include <sstream>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/algorithm/apportion.hpp>
#include <miqd/algorithm/concepts.hpp>
#include <miqd/algorithm/context.hpp>
#include <miqd/algorithm/phase_times.hpp>
#include <miqd/archive/concepts.hpp>
#include <miqd/archive/metrics.hpp>
#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/env/task_facts.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>

namespace miqd::algorithm {

/// @brief Hyper-parameters of the generic loop. Every field has a usable default.
struct LoopParams {
  std::size_t batch_size = 8;    ///< offspring per iteration (B; the paper evaluates 8 teams)
  std::size_t init_teams = 64;   ///< random teams evaluated to seed the archive
  std::size_t threads = 1;       ///< worker threads; results never depend on it
  std::uint64_t seed = 0;        ///< root seed of the run
  /// Subtracted from every fitness in the QD-score (archive::metrics). Unset: the task's,
  /// env::fitness_offset(environment, episode length) (its lowest per-step reward times the
  /// episode length where it declares one, else 0); QdLoop::fitness_offset() says which.
  std::optional<double> fitness_offset{};
  env::RolloutOptions rollout{}; ///< episode length and exploration noise of evaluations
  std::vector<std::size_t> actor_hidden = {64, 64};  ///< hidden widths of each agent's actor
  /// Gain of the initial teams' uniform fan-in initialisation: W ~ U(+-gain / sqrt(fan_in)).
  /// sqrt(3) is LeCun uniform (variance 1 / fan_in), QDax's policy initialiser; with gain 1
  /// the initial MaMuJoCo robots barely move and every team lands in the same cell.
  double init_gain = 1.7320508075688772;

  /// A loop for a small task: 8 teams per iteration, 32 initial teams, one hidden layer of
  /// 16 units per actor (the emitters' small() presets go with it).
  static LoopParams small() {
    LoopParams p;
    p.init_teams = 32;
    p.actor_hidden = {16};
    return p;
  }
};

/// @brief What one emitter's offspring did in an iteration.
struct EmitterStats {
  std::size_t offspring = 0;  ///< columns of the batch it wrote
  std::size_t added = 0;      ///< of them, filled an empty cell
  std::size_t improved = 0;   ///< of them, replaced a worse elite
  std::size_t rejected = 0;   ///< of them, valid but did not enter
  std::size_t invalid = 0;    ///< of them, NaN/inf episodes
};

/// @brief What one iteration (or the initialisation) did, and the metrics after it.
struct IterationStats {
  std::size_t iteration = 0;    ///< 0 for the initialisation, then 1, 2, ...
  std::size_t evaluations = 0;  ///< total episodes evaluated so far
  std::size_t added = 0;        ///< offspring that filled an empty cell
  std::size_t improved = 0;     ///< offspring that replaced a worse elite
  std::size_t rejected = 0;     ///< valid offspring that did not enter
  std::size_t invalid = 0;      ///< offspring whose episode produced NaN/inf (discarded)
  double best_offspring = -std::numeric_limits<double>::infinity();  ///< best valid fitness this iteration
  archive::Metrics metrics{};   ///< QD-score, coverage, max fitness after the iteration
  /// The same counts per emitter, in bundle order (empty for the initialisation, whose
  /// random teams are no emitter's).
  std::vector<EmitterStats> per_emitter{};
  /// Wall-clock seconds of the iteration's phases (emitters' training and offspring, the
  /// evaluation when step() ran it, the archive). Timings, unlike everything else here,
  /// vary from run to run.
  PhaseTimes phases{};
};

/**
 * @brief A batch the loop asks to have evaluated (QdLoop::ask): the teams, and how the
 * loop's own evaluator would run them, so that results told back reproduce step().
 */
struct EvaluationRequest {
  MatrixX<float> teams;           ///< one flat team vector per column (nn::TeamLayout order)
  std::size_t iteration = 0;      ///< the iteration the batch belongs to (0: the initialisation)
  Rng streams{0};                 ///< team j's episode uses streams.split(j)
  env::RolloutOptions options{};  ///< episode length, action noise, whether transitions are needed
};

/**
 * @brief An evaluator the loop can own: built from the prototype environment and the
 * loop's thread pool, it runs one episode per column of a batch of flat team vectors and
 * returns the results in column order, column j with the stream root.split(j)
 * (parallel::Evaluator on threads; parallel::MpiEvaluator over the processes of an MPI job).
 * @tparam V the evaluator type.
 * @tparam Env the environment type.
 *
 * @code{.cpp}
 * V v(prototype, pool);
 * std::vector<env::EpisodeResult> r = v.evaluate_teams(layout, teams, root, options);
 * @endcode
 */
template <class V, class Env>
concept BatchEvaluator =
    std::constructible_from<V, const Env&, parallel::ThreadPool&> &&
    requires(V& v, const nn::TeamLayout& layout, const MatrixX<float>& teams, const Rng& root,
             const env::RolloutOptions& options) {
      { v.evaluate_teams(layout, teams, root, options) } -> std::same_as<std::vector<env::EpisodeResult>>;
    };

/**
 * @brief A parts bundle with another evaluator: e.g.
 * `QdLoop<WithEvaluator<MapElitesParts<Env>, parallel::MpiEvaluator<Env>>>`.
 * @tparam Parts the bundle (its emitters, default emitters and archive are kept).
 * @tparam Evaluator an algorithm::BatchEvaluator.
 */
template <class Parts, class Evaluator>
struct WithEvaluator : Parts {
  using evaluator_type = Evaluator;  ///< replaces the bundle's evaluator
};

/// @brief The evaluator of a loop over `Parts`: `Parts::evaluator_type` where the bundle
/// names one, else parallel::Evaluator on the loop's thread pool.
template <class Parts>
struct evaluator_of {
  using type = parallel::Evaluator<typename Parts::environment_type>;  ///< the default
};
/// @brief The bundle's own evaluator.
template <class Parts>
  requires requires { typename Parts::evaluator_type; }
struct evaluator_of<Parts> {
  using type = typename Parts::evaluator_type;  ///< as the bundle names it
};

/// @brief The emitters a loop over `Parts` gets when none are passed: the bundle's
/// `default_emitters()` where it has one (e.g. the algorithm's published shares), else
/// each emitter default-constructed.
template <class Parts>
typename Parts::emitters_type default_emitters() {
  if constexpr (requires {
                  { Parts::default_emitters() } -> std::convertible_to<typename Parts::emitters_type>;
                }) {
    return Parts::default_emitters();
  } else {
    static_assert(std::is_default_constructible_v<typename Parts::emitters_type>,
                  "miqd::algorithm::QdLoop: an emitter of this parts bundle has no default constructor "
                  "(e.g. BasicGaEmitter<variation::Gaussian>, which needs its mutation operator), so the loop "
                  "cannot build the emitters itself: pass them to the constructor, "
                  "QdLoop(params, environment, archive, emitters_type(...)), or give the bundle a "
                  "static emitters_type default_emitters() (docs/pages/algorithms.md)");
    return typename Parts::emitters_type();
  }
}

/**
 * @brief The generic QD loop of the design: emitters propose, the evaluator rolls out, the
 * archive keeps the elites (paper eq. 4).
 *
 * @tparam Parts a parts bundle naming `environment_type` (an env::Environment),
 *         `archive_type` (an archive::Archive) and `emitters_type` (a std::tuple of
 *         algorithm::Emitter types). Algorithms are aliases of QdLoop over a bundle, e.g.
 *         algorithm::MapElitesMA. A bundle may also define `static emitters_type
 *         default_emitters()`: the emitters, with their shares, of a loop constructed
 *         without any (otherwise each is default-constructed), and `evaluator_type` (an
 *         algorithm::BatchEvaluator; parallel::Evaluator by default).
 *
 * @code{.cpp}
 * using Algo = miqd::algorithm::MapElitesMA<miqd::env::CoopPoint>;
 * Algo algo({.batch_size = 32, .seed = 1}, miqd::env::CoopPoint{},
 *           miqd::archive::Grid({.cells_per_dim = {16, 16}}));  // sized to the team here
 * algo.initialise();
 * for (int i = 0; i < 100; ++i) algo.step();
 * @endcode
 *
 * One iteration, top to bottom as the design describes it:
 * 1. every emitter prepares (e.g. trains its critic) and writes its share of the batch;
 * 2. the batch is evaluated in parallel, offspring j with its own stream, so results do
 *    not depend on the number of threads;
 * 3. valid offspring are offered to the archive in batch order;
 * 4. every emitter observes the whole batch (e.g. fills its replay buffer, updates CEM).
 *
 * step() is ask() (1), the evaluator (2) and tell() (3 and 4). A user who evaluates teams
 * elsewhere (another simulator, a cluster scheduler) calls ask() and tell() directly:
 * @code{.cpp}
 * const auto& request = algo.ask();        // the next batch (the first: random teams)
 * std::vector<miqd::env::EpisodeResult> results = my_evaluate(request);  // team j: results[j]
 * algo.tell(std::move(results));           // insert, observe; returns IterationStats
 * @endcode
 * Results equal to those of the loop's evaluator (team j with `request.streams.split(j)`
 * and `request.options`) give exactly the run step() gives.
 *
 * Randomness: iteration i uses streams derived from (seed, i) only, so a run resumed from
 * a checkpoint taken after iteration i continues exactly as the uninterrupted run.
 *
 * The archive passed in is resized to the team vector if its solution size does not match
 * (it must be empty then): `archive::Grid({.cells_per_dim = {32, 32}})`, built without a
 * solution size, is sized here. One built without bounds covers the task's descriptor box
 * (env::descriptor_box). The QD-score's offset is LoopParams::fitness_offset, or the task's
 * (env::fitness_offset).
 */
template <class Parts>
class QdLoop {
 public:
  using environment_type = typename Parts::environment_type;  ///< the task
  using archive_type = typename Parts::archive_type;          ///< where elites live
  using emitters_type = typename Parts::emitters_type;        ///< std::tuple of emitters
  using batch_type = MatrixX<float>;                          ///< one team per column
  using results_type = std::vector<env::EpisodeResult>;       ///< one result per column
  using evaluator_type = typename evaluator_of<Parts>::type;  ///< runs the episodes of a batch
  using context_type = Context<archive_type, environment_type, evaluator_type>;  ///< what emitters see

  static_assert(env::Environment<environment_type>,
                "QdLoop: Parts::environment_type must model miqd::env::Environment "
                "(include/miqd/env/concepts.hpp; docs: components.md, Environment)");
  static_assert(archive::Archive<archive_type>,
                "QdLoop: Parts::archive_type must model miqd::archive::Archive "
                "(include/miqd/archive/concepts.hpp; docs: components.md, Archive)");
  static_assert(BatchEvaluator<evaluator_type, environment_type>,
                "QdLoop: Parts::evaluator_type must model miqd::algorithm::BatchEvaluator "
                "(include/miqd/algorithm/qd_loop.hpp; docs: algorithms.md, One iteration)");

 private:
  template <class E>
  static constexpr bool check_emitter() {
    static_assert(Emitter<E, context_type, batch_type, results_type>,
                  "QdLoop: every type of Parts::emitters_type must model "
                  "miqd::algorithm::Emitter (include/miqd/algorithm/concepts.hpp; docs: "
                  "algorithms.md, One iteration)");
    static_assert(!DeclaresCheckpointHooks<E> || CheckpointedEmitter<E>,
                  "QdLoop: an emitter that declares save or load must model "
                  "miqd::algorithm::CheckpointedEmitter (`void save(std::ostream&) const` and "
                  "`void load(std::istream&)`), or its state would silently go unsaved");
    return true;
  }
  template <class Tuple>
  struct CheckEmitters;
  template <class... E>
  struct CheckEmitters<std::tuple<E...>> {
    static constexpr bool value = (check_emitter<E>() && ...);
  };
  static_assert(CheckEmitters<emitters_type>::value);

 public:

  /**
   * @param params loop hyper-parameters.
   * @param environment the prototype environment (copied once per worker).
   * @param archive an empty archive whose descriptor size equals the environment's
   *        feature size.
   * @param emitters the emitters, in the order they fill each batch (by default the
   *        bundle's, algorithm::default_emitters).
   * @throws miqd::ConfigError when the batch is empty, a share is invalid, or the archive
   *         does not fit the environment.
   */
  QdLoop(LoopParams params, environment_type environment, archive_type archive,
         emitters_type emitters = algorithm::default_emitters<Parts>())
      : params_(std::move(params)),
        env_(std::move(environment)),
        layout_(make_layout(env_, params_.actor_hidden)),
        archive_(std::move(archive)),
        emitters_(std::move(emitters)),
        pool_(params_.threads),
        evaluator_(env_, pool_) {
    if (archive_.descriptor_size() != env_.feature_size()) {
      throw ConfigError("QdLoop: archive has " + std::to_string(archive_.descriptor_size()) +
                        " descriptor dimensions but the environment's feature size is " +
                        std::to_string(env_.feature_size()));
    }
    // An archive built without bounds covers the task's descriptor box.
    if constexpr (requires { archive_.tessellation().uses_task_box(); }) {
      const auto& tess = archive_.tessellation();
      const env::DescriptorBox box = env::descriptor_box(env_);
      if (tess.uses_task_box() && (tess.params().lower != box.lower || tess.params().upper != box.upper)) {
        if (!archive_.empty()) {
          throw ConfigError("QdLoop: the archive was built without bounds (for the task's descriptor box) and "
                            "already holds elites of another box");
        }
        archive_ = archive_type(tess.with_box(box.lower, box.upper));
      }
    }
    {
      const std::size_t steps =
          params_.rollout.episode_length != 0 ? params_.rollout.episode_length : env_.max_episode_steps();
      fitness_offset_ = params_.fitness_offset ? *params_.fitness_offset : env::fitness_offset(env_, steps);
      if (!std::isfinite(fitness_offset_)) throw ConfigError("QdLoop: fitness_offset must be finite");
    }
    if (archive_.solution_size() != layout_.num_parameters()) {
      if (!archive_.empty()) {
        throw ConfigError("QdLoop: archive solution size " +
                          std::to_string(archive_.solution_size()) + " != team size " +
                          std::to_string(layout_.num_parameters()));
      }
      archive_ = archive_type(archive_.tessellation(), layout_.num_parameters());
    }
    if (params_.batch_size == 0) throw ConfigError("QdLoop: batch_size must be at least 1");
    std::vector<double> shares;
    std::apply([&](const auto&... e) { (shares.push_back(e.share()), ...); }, emitters_);
    counts_ = apportion(params_.batch_size, shares);
    if (params_.init_teams == 0) throw ConfigError("QdLoop: init_teams must be at least 1");
    // Emitters that own learned state (replay buffers, critics) build it here, from the
    // layout and a stream of their own, so that it exists before initialise() or load().
    context_type ctx = context();
    std::size_t k = 0;
    Rng setup_rng(params_.seed, std::numeric_limits<std::uint64_t>::max());
    std::apply(
        [&](auto&... e) {
          (
              [&] {
                Rng r = setup_rng.split(k++);
                if constexpr (SetupEmitter<std::remove_cvref_t<decltype(e)>, context_type>) {
                  e.setup(ctx, r);
                }
              }(),
              ...);
        },
        emitters_);
  }

  /// The actor layout of one team: one MLP per agent, obs_i -> hidden -> act_i (tanh).
  static nn::TeamLayout make_layout(const environment_type& e,
                                    const std::vector<std::size_t>& hidden) {
    std::vector<std::size_t> obs, act;
    for (std::size_t i = 0; i < e.num_agents(); ++i) {
      obs.push_back(e.observation_size(i));
      act.push_back(e.action_size(i));
    }
    return nn::TeamLayout::actors(obs, act, hidden);
  }

  /**
   * @brief Evaluates `init_teams` random teams (uniform fan-in initialisation with
   * LoopParams::init_gain) and inserts them; emitters observe them too (so replay buffers
   * start filled). The first ask() and tell() do the same.
   * @return the statistics of iteration 0.
   * @throws miqd::Error when the archive was already initialised.
   */
  IterationStats initialise() {
    if (evaluations_ != 0) throw Error("QdLoop::initialise: the loop is already initialised");
    return evaluate_and_tell();
  }

  /**
   * @brief Runs one iteration (emit, evaluate, insert, observe): ask(), the evaluator,
   * tell().
   * @return its statistics.
   * @throws miqd::Error when called before initialise().
   */
  IterationStats step() {
    if (evaluations_ == 0) throw Error("QdLoop::step: call initialise() first");
    return evaluate_and_tell();
  }

  /**
   * @brief The next batch to evaluate: before any evaluation, the `init_teams` random
   * teams of the initialisation; then an iteration's offspring, each emitter having
   * prepared (e.g. trained its critic) and written its share.
   * @return the request, valid until tell(); team j is column j.
   * @throws miqd::Error when the previous batch was not told yet.
   */
  const EvaluationRequest& ask() {
    if (pending_) throw Error("QdLoop::ask: the batch of iteration " + std::to_string(request_.iteration) +
                              " was asked and not told; tell() its results first");
    phases_ = PhaseTimes{};
    request_.options = params_.rollout;
    request_.options.record_transitions = needs_transitions();
    if (evaluations_ == 0) {
      iteration_ = 0;
      request_.teams.resize(static_cast<Eigen::Index>(layout_.num_parameters()),
                            static_cast<Eigen::Index>(params_.init_teams));
      Rng rng(params_.seed, 0);
      for (std::size_t j = 0; j < params_.init_teams; ++j) {
        Rng team_rng = rng.split(j);
        nn::init_team_uniform_fan_in(layout_, std::span<float>(request_.teams.col(static_cast<Eigen::Index>(j)).data(),
                                     layout_.num_parameters()), team_rng, params_.init_gain);
      }
    } else {
      ++iteration_;
      request_.teams.resize(static_cast<Eigen::Index>(layout_.num_parameters()),
                            static_cast<Eigen::Index>(params_.batch_size));
      context_type ctx = context();
      std::size_t first = 0;
      std::size_t k = 0;
      Rng iteration_rng(params_.seed, 2 * iteration_);
      std::apply(
          [&](auto&... e) {
            (
                [&] {
                  Rng r = iteration_rng.split(k++);
                  e.prepare(ctx, r);
                  const std::size_t n = counts_[k - 1];
                  e.emit(ctx, r, request_.teams, first, n);
                  first += n;
                }(),
                ...);
          },
          emitters_);
    }
    request_.iteration = iteration_;
    request_.streams = Rng(params_.seed, 2 * iteration_ + 1);
    pending_ = true;
    return request_;
  }

  /**
   * @brief Takes the results of the asked batch: inserts the valid ones into the archive
   * in team order and lets every emitter observe them.
   * @param results one per team of the request, in team order. A valid result needs a
   *        descriptor of the environment's feature size and a finite fitness, and, when
   *        the request's options ask for transitions, its recorded steps.
   * @return the iteration's statistics.
   * @throws miqd::Error when no batch is pending; miqd::DimensionError or
   *         miqd::ConfigError naming the team when the results do not fit the request
   *         (nothing is inserted then, and the batch stays pending: tell again).
   */
  IterationStats tell(results_type results) {
    if (!pending_) throw Error("QdLoop::tell: no batch is pending; ask() for one first");
    check_results(results);
    pending_ = false;
    return insert_and_observe(request_.teams, results);
  }

  /// Whether a batch was asked and not told yet (save() refuses to write then).
  [[nodiscard]] bool pending() const noexcept { return pending_; }

  /// The batch last asked (what ask() returned; valid until the next ask()).
  [[nodiscard]] const EvaluationRequest& request() const noexcept { return request_; }

  /**
   * @brief Evaluates the pending batch with the loop's own evaluator, as step() does (the
   * same episode streams, on the loop's threads), without telling: `tell(evaluate_pending())`
   * after ask() is step(). For a caller that looks at the results before they are told.
   * @return one result per team of the request, in team order.
   * @throws miqd::Error when no batch is pending.
   */
  results_type evaluate_pending() {
    if (!pending_) throw Error("QdLoop::evaluate_pending: no batch is pending; ask() for one first");
    PhaseTimer evaluation(&phases_, Phase::evaluation);
    return evaluator_.evaluate_teams(layout_, request_.teams, request_.streams, request_.options);
  }

  /// The archive of elites.
  [[nodiscard]] const archive_type& archive() const noexcept { return archive_; }
  /// The evaluator (e.g. to read what an MPI evaluator sent).
  [[nodiscard]] const evaluator_type& evaluator() const noexcept { return evaluator_; }
  /// The emitters (e.g. to read a critic's loss).
  [[nodiscard]] emitters_type& emitters() noexcept { return emitters_; }
  /// Offspring of each emitter per iteration, in bundle order: the batch apportioned over
  /// the emitters' shares (algorithm::apportion).
  [[nodiscard]] const std::vector<std::size_t>& emitter_counts() const noexcept { return counts_; }
  /// The team layout (agents' actors inside a team vector).
  [[nodiscard]] const nn::TeamLayout& layout() const noexcept { return layout_; }
  /// The prototype environment.
  [[nodiscard]] const environment_type& environment() const noexcept { return env_; }
  /// The loop's hyper-parameters.
  [[nodiscard]] const LoopParams& params() const noexcept { return params_; }
  /// The QD-score's offset in use: LoopParams::fitness_offset, or the task's.
  [[nodiscard]] double fitness_offset() const noexcept { return fitness_offset_; }
  /// Iterations completed (0 right after initialise()).
  [[nodiscard]] std::size_t iteration() const noexcept { return iteration_; }
  /// Episodes evaluated so far.
  [[nodiscard]] std::size_t evaluations() const noexcept { return evaluations_; }
  /// QD-score, coverage and max fitness of the archive now.
  [[nodiscard]] archive::Metrics metrics() const {
    return archive::metrics(archive_, fitness_offset_);
  }

  /**
   * @brief Writes everything a resumed run needs: counters, archive and emitter state.
   * @param os a binary stream.
   * @throws miqd::Error when a batch was asked and not told.
   */
  void save(std::ostream& os) const {
    if (pending_) {
      throw Error("QdLoop::save: the batch of iteration " + std::to_string(request_.iteration) +
                  " was asked and not told; a checkpoint holds only completed iterations");
    }
    io::RecordWriter w("loop", 1);
    w.put<std::uint64_t>(iteration_);
    w.put<std::uint64_t>(evaluations_);
    w.write(os);
    archive_.write(os);
    std::apply(
        [&](const auto&... e) {
          (
              [&] {
                if constexpr (CheckpointedEmitter<std::remove_cvref_t<decltype(e)>>) e.save(os);
              }(),
              ...);
        },
        emitters_);
    if (!os) throw FormatError("QdLoop::save: the stream failed while writing");
  }

  /**
   * @brief Restores a state written by save() with the same parts and parameters.
   * @param is a binary stream.
   * @throws miqd::FormatError when the stream is truncated or not a loop state; the loop is
   *         then restored to its state before the call. miqd::Error when a batch is
   *         pending.
   */
  void load(std::istream& is) {
    // Emitter state (critics, buffers) is not copyable, so the loop keeps a serialised
    // backup of itself and restores it if the stream turns out to be bad half-way.
    std::stringstream backup;
    save(backup);
    try {
      load_unchecked(is);
    } catch (...) {
      load_unchecked(backup);
      throw;
    }
  }

 private:
  void load_unchecked(std::istream& is) {
    io::RecordReader header = io::read_record(is, "loop", 1);
    const auto iteration = header.get<std::uint64_t>();
    const auto evaluations = header.get<std::uint64_t>();
    header.expect_end();
    archive_type a = archive_type::read(is);
    if (a.solution_size() != archive_.solution_size() ||
        a.descriptor_size() != archive_.descriptor_size() || a.capacity() != archive_.capacity()) {
      throw FormatError("QdLoop::load: the saved archive has a different shape than this run's");
    }
    std::apply(
        [&](auto&... e) {
          (
              [&] {
                if constexpr (CheckpointedEmitter<std::remove_cvref_t<decltype(e)>>) e.load(is);
              }(),
              ...);
        },
        emitters_);
    archive_ = std::move(a);
    iteration_ = static_cast<std::size_t>(iteration);
    evaluations_ = static_cast<std::size_t>(evaluations);
  }

  context_type context() {
    return context_type{archive_, layout_, env_, pool_, params_.rollout, iteration_, &phases_, &replay_buffers_,
                        &evaluator_, fitness_offset_};
  }

  bool needs_transitions() const {
    bool need = false;
    std::apply([&](const auto&... e) { ((need = need || e.needs_transitions()), ...); },
               emitters_);
    return need;
  }

  // ask(), the loop's evaluator, tell().
  IterationStats evaluate_and_tell() {
    (void)ask();
    return tell(evaluate_pending());
  }

  // What tell() needs of each result, checked before anything changes.
  void check_results(const results_type& results) const {
    const auto n = static_cast<std::size_t>(request_.teams.cols());
    if (results.size() != n) {
      throw DimensionError("QdLoop::tell: " + std::to_string(results.size()) + " results for a batch of " +
                           std::to_string(n) + " teams (iteration " + std::to_string(request_.iteration) + ")");
    }
    for (std::size_t j = 0; j < n; ++j) {
      const auto& r = results[j];
      if (!r.valid) continue;
      const std::string team = "QdLoop::tell: team " + std::to_string(j) + " of iteration " +
                               std::to_string(request_.iteration) + ": ";
      if (r.descriptor.size() != env_.feature_size()) {
        throw DimensionError(team + "descriptor of size " + std::to_string(r.descriptor.size()) +
                             ", the environment's feature size is " + std::to_string(env_.feature_size()));
      }
      if (!std::isfinite(r.fitness)) {
        throw ConfigError(team + "a valid result needs a finite fitness (mark NaN/inf episodes valid = false)");
      }
      for (const float d : r.descriptor) {
        if (!std::isfinite(d)) throw ConfigError(team + "a valid result needs a finite descriptor");
      }
      if (request_.options.record_transitions && r.transitions.steps != r.steps) {
        throw DimensionError(team + "the emitters learn from transitions: the result records " +
                             std::to_string(r.transitions.steps) + " of its " + std::to_string(r.steps) +
                             " steps (RolloutOptions::record_transitions)");
      }
    }
  }

  IterationStats insert_and_observe(const batch_type& batch, const results_type& results) {
    const auto n = static_cast<std::size_t>(batch.cols());
    const std::size_t solution_size = layout_.num_parameters();
    evaluations_ += n;

    IterationStats stats;
    stats.iteration = iteration_;
    // Offer the valid offspring to the archive, in batch order.
    std::vector<float> solutions, descriptors;
    std::vector<double> fitness;
    solutions.reserve(n * solution_size);
    for (std::size_t j = 0; j < n; ++j) {
      const auto& r = results[j];
      if (!r.valid) {
        ++stats.invalid;
        continue;
      }
      const float* col = batch.col(static_cast<Eigen::Index>(j)).data();
      solutions.insert(solutions.end(), col, col + solution_size);
      descriptors.insert(descriptors.end(), r.descriptor.begin(), r.descriptor.end());
      fitness.push_back(r.fitness);
      if (r.fitness > stats.best_offspring) stats.best_offspring = r.fitness;
    }
    // Which emitter wrote column j (none during the initialisation).
    std::vector<std::size_t> owner;
    if (iteration_ > 0) {
      stats.per_emitter.resize(counts_.size());
      for (std::size_t e = 0; e < counts_.size(); ++e) {
        stats.per_emitter[e].offspring = counts_[e];
        owner.insert(owner.end(), counts_[e], e);
      }
      for (std::size_t j = 0; j < n; ++j) {
        if (!results[j].valid) ++stats.per_emitter[owner[j]].invalid;
      }
    }
    PhaseTimer archive_time(&phases_, Phase::archive);
    if (!fitness.empty()) {
      const auto status = archive_.add(solutions, fitness, descriptors);
      std::size_t k = 0;
      for (std::size_t j = 0; j < n; ++j) {
        if (!results[j].valid) continue;
        const auto s = status[k++];
        EmitterStats dummy;
        EmitterStats& e = owner.empty() ? dummy : stats.per_emitter[owner[j]];
        if (s == archive::InsertStatus::added) {
          ++stats.added;
          ++e.added;
        } else if (s == archive::InsertStatus::improved) {
          ++stats.improved;
          ++e.improved;
        } else {
          ++stats.rejected;
          ++e.rejected;
        }
      }
    }
    stats.metrics = metrics();
    archive_time.stop();
    context_type ctx = context();
    std::apply([&](auto&... e) { (e.observe(ctx, batch, results), ...); }, emitters_);
    stats.evaluations = evaluations_;
    stats.phases = phases_;
    return stats;
  }

  LoopParams params_;
  double fitness_offset_ = 0.0;  // params_.fitness_offset, or the task's
  environment_type env_;
  nn::TeamLayout layout_;
  archive_type archive_;
  emitters_type emitters_;
  parallel::ThreadPool pool_;
  evaluator_type evaluator_;
  std::vector<std::size_t> counts_;
  std::size_t iteration_ = 0;
  std::size_t evaluations_ = 0;
  EvaluationRequest request_;    // the batch last asked
  bool pending_ = false;         // asked and not told
  PhaseTimes phases_;            // the times of the iteration being run (IterationStats::phases)
  ReplayBuffers replay_buffers_; // shared by the emitters that store the same transitions
};

}  // namespace miqd::algorithm
