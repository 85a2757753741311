/**
 * @file
 * @brief parallel::MpiEvaluator: the episodes of each batch spread over the processes of
 * an MPI job, rank 0 running the QD loop (CMake target `miqd::mpi`, option MIQD_WITH_MPI).
 *
 * Needs an MPI implementation (Debian: libopenmpi-dev, openmpi-bin). Only this header and
 * the `miqd::mpi` target depend on it; the rest of miqd stays Eigen-only.
 */
#pragma once

#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/policy_gradient.hpp>

namespace miqd::parallel {

/**
 * @brief MPI_Init / MPI_Finalize for the life of a program's main(): construct one at the
 * top of main(), before any MpiEvaluator. Asks for MPI_THREAD_FUNNELED: worker threads
 * run episodes, only the main thread calls MPI.
 */
class MpiSession {
 public:
  /// @param argc, argv main()'s arguments, as MPI_Init_thread takes them.
  MpiSession(int& argc, char**& argv) {
    int provided = 0;
    if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
      throw Error("MpiSession: MPI_Init_thread failed");
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  ~MpiSession() { MPI_Finalize(); }

  /// This process's rank in MPI_COMM_WORLD (0 runs the loop).
  [[nodiscard]] int rank() const noexcept { return rank_; }
  /// Number of processes in MPI_COMM_WORLD.
  [[nodiscard]] int size() const noexcept { return size_; }

 private:
  int rank_ = 0;
  int size_ = 1;
};

/// @brief The contiguous columns [first, end) of a batch of `n` teams that rank `rank` of
/// `ranks` evaluates: n * rank / ranks to n * (rank + 1) / ranks.
inline std::pair<std::size_t, std::size_t> mpi_share(std::size_t n, int rank, int ranks) noexcept {
  const auto r = static_cast<std::size_t>(rank), R = static_cast<std::size_t>(ranks);
  return {n * r / R, n * (r + 1) / R};
}

/// @brief What a rank's MpiEvaluator::serve did before rank 0 released it.
struct MpiServed {
  std::size_t teams = 0;      ///< episodes evaluated
  std::size_t offspring = 0;  ///< policy-gradient offspring computed
};

/// @brief Settings of parallel::MpiEvaluator.
struct MpiParams {
  /// How long rank 0 waits for a rank's results before it stops the run with an error
  /// naming that rank (a rank that died or hangs). Larger than one share's episodes.
  double timeout_seconds = 600.0;
};

namespace detail {

inline constexpr int kMpiTagCommand = 7101;  // rank 0 -> worker: stop or evaluate
inline constexpr int kMpiTagTeams = 7102;    // rank 0 -> worker: the share's team vectors
inline constexpr int kMpiTagResults = 7103;  // worker -> rank 0: the share's results

inline constexpr std::uint8_t kMpiStop = 0;
inline constexpr std::uint8_t kMpiEvaluate = 1;
inline constexpr std::uint8_t kMpiPolicyGradient = 2;
inline constexpr std::uint8_t kMpiOk = 0;
inline constexpr std::uint8_t kMpiFailed = 1;

inline void mpi_check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(rc, text, &length);
  throw Error(std::string("MpiEvaluator: ") + what + " failed: " + std::string(text, static_cast<std::size_t>(length)));
}

inline void mpi_send_bytes(const std::vector<std::uint8_t>& bytes, int dest, int tag, MPI_Comm comm) {
  mpi_check(MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, comm), "MPI_Send");
}

// Receives one message of bytes. With a timeout (seconds > 0), polls until it arrives and
// returns false when it does not in time.
inline bool mpi_receive_bytes(std::vector<std::uint8_t>& out, int source, int tag, MPI_Comm comm,
                              double seconds = 0.0) {
  MPI_Status status;
  if (seconds > 0.0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    int arrived = 0;
    while (true) {
      mpi_check(MPI_Iprobe(source, tag, comm, &arrived, &status), "MPI_Iprobe");
      if (arrived) break;
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  } else {
    mpi_check(MPI_Probe(source, tag, comm, &status), "MPI_Probe");
  }
  int count = 0;
  mpi_check(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
  out.resize(static_cast<std::size_t>(count));
  mpi_check(MPI_Recv(out.data(), count, MPI_BYTE, source, tag, comm, MPI_STATUS_IGNORE), "MPI_Recv");
  return true;
}

inline void put_sizes(io::BinaryWriter& w, const std::vector<std::size_t>& v) {
  w.put<std::uint64_t>(v.size());
  for (const auto x : v) w.put<std::uint64_t>(x);
}

inline std::vector<std::size_t> get_sizes(io::BinaryReader& r) {
  const auto n = r.get<std::uint64_t>();
  if (n > r.remaining() / sizeof(std::uint64_t)) throw FormatError("MpiEvaluator: corrupt size list");
  std::vector<std::size_t> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = static_cast<std::size_t>(r.get<std::uint64_t>());
  return v;
}

inline void put_layout(io::BinaryWriter& w, const nn::TeamLayout& layout) {
  w.put<std::uint64_t>(layout.agents().size());
  for (const auto& agent : layout.agents()) {
    put_sizes(w, agent.sizes());
    for (const auto a : agent.activations()) w.put(a);
  }
}

inline nn::TeamLayout get_layout(io::BinaryReader& r) {
  const auto agents = r.get<std::uint64_t>();
  std::vector<nn::MlpLayout> layouts;
  for (std::uint64_t a = 0; a < agents; ++a) {
    auto sizes = get_sizes(r);
    std::vector<nn::Activation> activations(sizes.empty() ? 0 : sizes.size() - 1);
    for (auto& act : activations) act = r.get<nn::Activation>();
    layouts.emplace_back(std::move(sizes), std::move(activations));
  }
  return nn::TeamLayout(std::move(layouts));
}

inline void put_floats(io::BinaryWriter& w, const std::vector<float>& v) { w.put_vector(v); }

inline void put_result(io::BinaryWriter& w, const env::EpisodeResult& e) {
  w.put(e.fitness);
  w.put_vector(e.descriptor);
  w.put(e.valid);
  w.put_string(e.problem);
  w.put<std::uint64_t>(e.steps);
  w.put(e.terminated);
  const auto& t = e.transitions;
  for (const auto x : {t.steps, t.state_size, t.observation_size, t.action_size, t.feature_size}) {
    w.put<std::uint64_t>(x);
  }
  put_sizes(w, t.observation_sizes);
  put_sizes(w, t.action_sizes);
  for (const auto* v : {&t.states, &t.observations, &t.actions, &t.rewards, &t.next_states,
                        &t.next_observations, &t.dones, &t.features}) {
    put_floats(w, *v);
  }
}

inline env::EpisodeResult get_result(io::BinaryReader& r) {
  env::EpisodeResult e;
  e.fitness = r.get<double>();
  e.descriptor = r.get_vector<float>();
  e.valid = r.get<bool>();
  e.problem = r.get_string();
  e.steps = static_cast<std::size_t>(r.get<std::uint64_t>());
  e.terminated = r.get<bool>();
  auto& t = e.transitions;
  for (auto* x : {&t.steps, &t.state_size, &t.observation_size, &t.action_size, &t.feature_size}) {
    *x = static_cast<std::size_t>(r.get<std::uint64_t>());
  }
  t.observation_sizes = get_sizes(r);
  t.action_sizes = get_sizes(r);
  for (auto* v : {&t.states, &t.observations, &t.actions, &t.rewards, &t.next_states, &t.next_observations,
                  &t.dones, &t.features}) {
    *v = r.get_vector<float>();
  }
  return e;
}

inline void put_options(io::BinaryWriter& w, const env::RolloutOptions& o) {
  w.put<std::uint64_t>(o.episode_length);
  w.put(o.action_noise);
  w.put(o.record_transitions);
}

inline env::RolloutOptions get_options(io::BinaryReader& r) {
  env::RolloutOptions o;
  o.episode_length = static_cast<std::size_t>(r.get<std::uint64_t>());
  o.action_noise = r.get<double>();
  o.record_transitions = r.get<bool>();
  return o;
}

// What a worker needs to rebuild the policy-gradient operator and the critic's Q_1: the
// team layout, the operator's parameters, and the critic's sizes and hidden layers.
inline void put_policy_gradient_shape(io::BinaryWriter& w, const nn::TeamLayout& layout,
                                      const variation::PolicyGradientParams& p, const rl::TwinCritic<float>& critic) {
  put_layout(w, layout);
  w.put<std::uint64_t>(p.steps);
  w.put<std::uint64_t>(p.batch_size);
  for (const double x : {p.learning_rate, p.adam_beta1, p.adam_beta2, p.adam_epsilon}) w.put(x);
  w.put<std::uint64_t>(critic.state_size());
  w.put<std::uint64_t>(critic.action_size());
  w.put<std::uint64_t>(critic.conditioning_size());
  put_sizes(w, critic.params().hidden_sizes);
  w.put(critic.params().hidden_activation);
}

// A worker's policy-gradient operator and a critic holding rank 0's Q_1, rebuilt only
// when rank 0's shape message changes.
struct PolicyGradientWorker {
  std::vector<std::uint8_t> shape;  // the message they were built from
  std::unique_ptr<variation::PolicyGradient<float>> op;
  std::unique_ptr<rl::TwinCritic<float>> critic;

  void rebuild(std::span<const std::uint8_t> bytes) {
    if (op && std::equal(bytes.begin(), bytes.end(), shape.begin(), shape.end())) return;
    io::BinaryReader r(bytes, "MpiEvaluator: policy-gradient shape from rank 0");
    const nn::TeamLayout layout = get_layout(r);
    variation::PolicyGradientParams p;
    p.steps = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.batch_size = static_cast<std::size_t>(r.get<std::uint64_t>());
    for (double* x : {&p.learning_rate, &p.adam_beta1, &p.adam_beta2, &p.adam_epsilon}) *x = r.get<double>();
    const auto state_size = static_cast<std::size_t>(r.get<std::uint64_t>());
    const auto action_size = static_cast<std::size_t>(r.get<std::uint64_t>());
    rl::TwinCriticParams c;
    c.conditioning_size = static_cast<std::size_t>(r.get<std::uint64_t>());
    c.hidden_sizes = get_sizes(r);
    c.hidden_activation = r.get<nn::Activation>();
    r.expect_end();
    op.reset();
    critic.reset();
    op = std::make_unique<variation::PolicyGradient<float>>(layout, p);
    Rng unused(0);  // the weights are rank 0's, copied in before every use
    critic = std::make_unique<rl::TwinCritic<float>>(state_size, action_size, c, unused);
    shape.assign(bytes.begin(), bytes.end());
  }
};

// Evaluates columns [0, count) of `teams` (global indices first + j) on `local`, team j
// with root.split(first + j), as rank 0's loop would have.
template <class E>
std::vector<env::EpisodeResult> evaluate_share(Evaluator<E>& local, const nn::TeamLayout& layout,
                                               const float* teams, std::size_t rows, std::size_t first,
                                               std::size_t count, const Rng& root,
                                               const env::RolloutOptions& options) {
  std::vector<Rng> streams;
  streams.reserve(count);
  for (std::size_t j = 0; j < count; ++j) streams.push_back(root.split(first + j));
  return local.evaluate(
      count,
      [&](std::size_t j) { return nn::TeamPolicy<float>(layout, std::span<const float>(teams + j * rows, rows)); },
      std::span<const Rng>(streams), options);
}

}  // namespace detail

/**
 * @brief Evaluates each batch over the processes of an MPI job: a slot of the QD loop's
 * parts bundle (`evaluator_type`, e.g. `algorithm::WithEvaluator<MapElitesParts<Env>,
 * MpiEvaluator<Env>>`) on rank 0, MpiEvaluator::serve on every other rank.
 *
 * @tparam E an env::Environment; every rank builds the same one.
 *
 * Rank r of R evaluates the contiguous columns mpi_share(n, r, R) of a batch of n teams,
 * team j with the stream root.split(j) and the same options, on its own thread pool; the
 * results come back to rank 0 in team order. The episodes are the ones parallel::Evaluator
 * runs in one process, and their results cross the wire bit for bit (little-endian
 * records), so the archive, metrics and checkpoints are identical for any number of ranks
 * and threads.
 *
 * A rank's failure (an exception while evaluating) reaches rank 0 as miqd::Error naming
 * the rank and the cause; a rank that sends nothing within MpiParams::timeout_seconds
 * (dead or hung) stops the batch with miqd::Error naming it. The loop's last checkpoint is
 * then intact, and the run resumes with `--resume` on any number of ranks.
 *
 * @code{.cpp}
 * int main(int argc, char** argv) {
 *   miqd::parallel::MpiSession mpi(argc, argv);
 *   if (mpi.rank() != 0) {
 *     miqd::parallel::MpiEvaluator<Env>::serve(Env{}, threads);
 *     return 0;
 *   }
 *   using Parts = miqd::algorithm::WithEvaluator<miqd::algorithm::MapElitesParts<Env>,
 *                                                miqd::parallel::MpiEvaluator<Env>>;
 *   miqd::algorithm::QdLoop<Parts> algo(params, Env{}, archive);
 *   algo.initialise();  // ... the workers stop when algo is destroyed
 * }
 * @endcode
 */
template <env::Environment E>
class MpiEvaluator {
 public:
  /// @brief The environment type.
  using environment_type = E;

  /**
   * @brief Rank 0's side, on MPI_COMM_WORLD.
   * @param prototype the environment of rank 0's share.
   * @param pool the loop's thread pool, for rank 0's share.
   * @param params the timeout.
   * @throws miqd::ConfigError when MPI is not initialised or this is not rank 0.
   */
  MpiEvaluator(const E& prototype, ThreadPool& pool, MpiParams params = {})
      : local_(prototype, pool), params_(params) {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
      throw ConfigError("MpiEvaluator: MPI is not initialised (construct a miqd::parallel::MpiSession in main first)");
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
    if (rank_ != 0) {
      throw ConfigError("MpiEvaluator: the loop runs on rank 0; rank " + std::to_string(rank_) +
                        " must call MpiEvaluator::serve instead");
    }
  }

  MpiEvaluator(const MpiEvaluator&) = delete;
  MpiEvaluator& operator=(const MpiEvaluator&) = delete;

  /// Tells every other rank to return from serve().
  ~MpiEvaluator() {
    release_pending();
    io::BinaryWriter stop;
    stop.put(detail::kMpiStop);
    const auto bytes = stop.take();
    for (int r = 1; r < ranks_; ++r) {
      MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, r, detail::kMpiTagCommand, MPI_COMM_WORLD);
    }
  }

  /// @brief Number of processes the batches are spread over.
  [[nodiscard]] int ranks() const noexcept { return ranks_; }
  /// @brief Bytes rank 0 has sent to the other ranks (commands and teams) since construction.
  [[nodiscard]] std::uint64_t bytes_sent() const noexcept { return bytes_sent_; }
  /// @brief Bytes rank 0 has received from the other ranks (results) since construction.
  [[nodiscard]] std::uint64_t bytes_received() const noexcept { return bytes_received_; }

  /**
   * @brief Evaluates the columns of `teams` over all ranks (algorithm::BatchEvaluator).
   * @param layout the team layout of the columns.
   * @param teams one flat team vector per column.
   * @param root team j uses root.split(j).
   * @param options passed to env::evaluate for every team.
   * @return one result per column, in column order.
   * @throws miqd::Error naming the rank when a rank fails or sends nothing in time.
   */
  std::vector<env::EpisodeResult> evaluate_teams(const nn::TeamLayout& layout, const MatrixX<float>& teams,
                                                 const Rng& root, const env::RolloutOptions& options = {}) {
    const auto n = static_cast<std::size_t>(teams.cols());
    const auto rows = static_cast<std::size_t>(teams.rows());
    miqd::detail::check_size("MpiEvaluator::evaluate_teams: team vector size (rows)", rows,
                             layout.num_parameters());
    // The workers' shares first, so that they run while rank 0 runs its own.
    release_pending();
    pending_.reserve(static_cast<std::size_t>(ranks_));
    for (int r = 1; r < ranks_; ++r) {
      const auto [first, end] = mpi_share(n, r, ranks_);
      if (first == end) continue;
      io::BinaryWriter command;
      command.put(detail::kMpiEvaluate);
      command.put<std::uint64_t>(first);
      command.put<std::uint64_t>(end - first);
      command.put<std::uint64_t>(rows);
      detail::put_layout(command, layout);
      detail::put_options(command, options);
      for (const auto word : root.state()) command.put(word);
      auto& p = pending_.emplace_back();
      p.rank = r;
      p.command = command.take();
      const float* share = teams.col(static_cast<Eigen::Index>(first)).data();
      p.teams.assign(share, share + (end - first) * rows);
      send_pending(p);
    }
    std::vector<env::EpisodeResult> results(n);
    const auto [first0, end0] = mpi_share(n, 0, ranks_);
    auto own = detail::evaluate_share(local_, layout, teams.data(), rows, first0, end0 - first0, root, options);
    std::move(own.begin(), own.end(), results.begin() + static_cast<std::ptrdiff_t>(first0));

    std::vector<std::uint8_t> bytes;
    for (const auto& p : pending_) {
      const auto [first, end] = mpi_share(n, p.rank, ranks_);
      io::BinaryReader reader = receive_reply(p.rank, bytes, "results");
      for (std::size_t j = first; j < end; ++j) results[j] = detail::get_result(reader);
      reader.expect_end();
    }
    complete_pending();
    return results;
  }

  /**
   * @brief Policy-gradient offspring over all ranks: what
   * variation::PolicyGradient::apply_batch() gives, bit for bit, with rank r of R
   * computing the columns mpi_share(B, r, R). The gradient emitters call it in place of
   * apply_batch() when this is the loop's evaluator (algorithm::Context::evaluator).
   *
   * Rank 0 draws each worker offspring's batches from its buffer
   * (PolicyGradient::draw_batches: the s and o of `steps x batch_size` transitions) and
   * sends them with the critic's Q_1 (its parameters), the parents and their d*; the
   * worker runs them (PolicyGradient::apply_drawn_batch) while rank 0 runs its own share,
   * and sends back the children. The workers hold no replay buffer: a mirror would cost
   * every rank the buffer's memory (gigabytes on humanoid), the batches cost the
   * transfer of what the steps read.
   *
   * @param op the operator (layout and parameters).
   * @param rng offspring i draws from rng.split(i).
   * @param parents flat team vectors, one per column.
   * @param children output, same shape.
   * @param critic the critic whose Q_1 is climbed.
   * @param buffer the replay buffer the batches are drawn from.
   * @param pool rank 0's threads.
   * @param targets d*_i per column, empty for a plain critic.
   * @throws miqd::Error naming the rank when a rank fails or sends nothing in time.
   */
  void policy_gradient(variation::PolicyGradient<float>& op, const Rng& rng,
                       const Eigen::Ref<const MatrixX<float>>& parents, Eigen::Ref<MatrixX<float>> children,
                       const rl::TwinCritic<float>& critic, const rl::ReplayBuffer<float>& buffer, ThreadPool& pool,
                       const Eigen::Ref<const MatrixX<float>>& targets = MatrixX<float>()) {
    const auto n = static_cast<std::size_t>(parents.cols());
    const auto rows = static_cast<std::size_t>(parents.rows());
    const bool conditioned = targets.size() != 0;
    if (ranks_ == 1 || n == 0) {
      op.apply_batch(rng, parents, children, critic, buffer, pool, targets);
      return;
    }
    miqd::detail::check_size("MpiEvaluator::policy_gradient: children (columns)",
                             static_cast<std::size_t>(children.cols()), n);
    const auto& l = buffer.layout();
    const std::size_t drawn = op.drawn_size(l.state_size, l.observation_size);
    const std::size_t d_size = conditioned ? static_cast<std::size_t>(targets.rows()) : 0;
    io::BinaryWriter shape;
    detail::put_policy_gradient_shape(shape, op.layout(), op.params(), critic);
    const std::vector<std::uint8_t> shape_bytes = shape.take();
    const auto q1 = critic.head(0).parameter_span();

    release_pending();
    pending_.reserve(static_cast<std::size_t>(ranks_));
    for (int r = 1; r < ranks_; ++r) {
      const auto [first, end] = mpi_share(n, r, ranks_);
      if (first == end) continue;
      const std::size_t count = end - first;
      io::BinaryWriter command;
      command.put(detail::kMpiPolicyGradient);
      command.put<std::uint64_t>(count);
      command.put_vector(std::span<const std::uint8_t>(shape_bytes));
      auto& p = pending_.emplace_back();
      p.rank = r;
      p.command = command.take();
      // Q_1, then the parents, their d* and their batches, column after column.
      const std::size_t total = q1.size() + count * (rows + d_size + drawn);
      if (total > static_cast<std::size_t>(INT_MAX)) {
        throw ConfigError("MpiEvaluator::policy_gradient: " + std::to_string(total) +
                          " values for rank " + std::to_string(r) + " exceed one MPI message; use more ranks");
      }
      p.teams.resize(total);
      float* at = std::copy(q1.begin(), q1.end(), p.teams.data());
      for (std::size_t j = first; j < end; ++j) {
        at = std::copy_n(parents.col(static_cast<Eigen::Index>(j)).data(), rows, at);
      }
      for (std::size_t j = first; conditioned && j < end; ++j) {
        at = std::copy_n(targets.col(static_cast<Eigen::Index>(j)).data(), d_size, at);
      }
      float* batches = at;
      pool.parallel_for(count, [&](std::size_t j, std::size_t) {
        op.draw_batches(rng, first + j, buffer, std::span<float>(batches + j * drawn, drawn));
      });
      send_pending(p);
    }
    const std::size_t end0 = mpi_share(n, 0, ranks_).second;
    if (end0 > 0) {
      const auto m = static_cast<Eigen::Index>(end0);
      if (conditioned) {
        op.apply_batch(rng, parents.leftCols(m), children.leftCols(m), critic, buffer, pool, targets.leftCols(m));
      } else {
        op.apply_batch(rng, parents.leftCols(m), children.leftCols(m), critic, buffer, pool);
      }
    }
    std::vector<std::uint8_t> bytes;
    for (const auto& p : pending_) {
      const auto [first, end] = mpi_share(n, p.rank, ranks_);
      io::BinaryReader reader = receive_reply(p.rank, bytes, "offspring");
      const auto values = reader.get_vector<float>();
      reader.expect_end();
      if (values.size() != (end - first) * rows) {
        throw FormatError("MpiEvaluator: rank " + std::to_string(p.rank) + " sent " + std::to_string(values.size()) +
                          " offspring values, expected " + std::to_string((end - first) * rows));
      }
      std::copy(values.begin(), values.end(), children.col(static_cast<Eigen::Index>(first)).data());
    }
    complete_pending();
  }

  /**
   * @brief The loop of every rank but 0: evaluates the shares rank 0 sends, and computes
   * the policy-gradient offspring it sends, until rank 0's MpiEvaluator is destroyed.
   * @param prototype the environment (the same as rank 0's).
   * @param threads worker threads of this rank.
   * @param comm the communicator (rank 0 of it runs the loop).
   * @return what this rank did: teams evaluated, offspring computed.
   */
  static MpiServed serve(const E& prototype, std::size_t threads = 1, MPI_Comm comm = MPI_COMM_WORLD) {
    ThreadPool pool(threads);
    Evaluator<E> local(prototype, pool);
    std::vector<std::uint8_t> bytes;
    std::vector<float> teams;
    detail::PolicyGradientWorker gradient;
    MpiServed served;
    while (true) {
      detail::mpi_receive_bytes(bytes, 0, detail::kMpiTagCommand, comm);
      io::BinaryReader command(bytes, "MpiEvaluator: command from rank 0");
      const auto what = command.get<std::uint8_t>();
      if (what == detail::kMpiStop) return served;
      if (what == detail::kMpiPolicyGradient) {
        served.offspring += serve_policy_gradient(command, gradient, pool, teams, comm);
        continue;
      }
      const auto first = static_cast<std::size_t>(command.get<std::uint64_t>());
      const auto count = static_cast<std::size_t>(command.get<std::uint64_t>());
      const auto rows = static_cast<std::size_t>(command.get<std::uint64_t>());
      teams.resize(count * rows);
      detail::mpi_check(MPI_Recv(teams.data(), static_cast<int>(teams.size()), MPI_FLOAT, 0, detail::kMpiTagTeams,
                                 comm, MPI_STATUS_IGNORE),
                        "MPI_Recv (teams)");
      io::BinaryWriter reply;
      try {
        const nn::TeamLayout layout = detail::get_layout(command);
        const env::RolloutOptions options = detail::get_options(command);
        std::array<std::uint64_t, 4> state{};
        for (auto& word : state) word = command.get<std::uint64_t>();
        command.expect_end();
        miqd::detail::check_size("MpiEvaluator::serve: team vector size (rows)", rows, layout.num_parameters());
        Rng root;
        root.set_state(state);
        const auto results = detail::evaluate_share(local, layout, teams.data(), rows, first, count, root, options);
        reply.put(detail::kMpiOk);
        for (const auto& r : results) detail::put_result(reply, r);
        served.teams += count;
      } catch (const std::exception& e) {
        reply = io::BinaryWriter();
        reply.put(detail::kMpiFailed);
        reply.put_string(e.what());
      }
      detail::mpi_send_bytes(reply.take(), 0, detail::kMpiTagResults, comm);
    }
  }

 private:
  // The buffers of one worker's non-blocking sends, kept until they complete.
  struct PendingSend {
    int rank = 0;
    std::vector<std::uint8_t> command;
    std::vector<float> teams;
    std::array<MPI_Request, 2> requests{MPI_REQUEST_NULL, MPI_REQUEST_NULL};
  };

  // Starts the non-blocking sends of a worker's command and values. They do not block: a
  // worker that stopped reading (hung) must not hold rank 0 past the deadline of its wait
  // for the reply. Their buffers live in pending_ until complete_pending().
  void send_pending(PendingSend& p) {
    detail::mpi_check(MPI_Isend(p.command.data(), static_cast<int>(p.command.size()), MPI_BYTE, p.rank,
                                detail::kMpiTagCommand, MPI_COMM_WORLD, &p.requests[0]),
                      "MPI_Isend (command)");
    detail::mpi_check(MPI_Isend(p.teams.data(), static_cast<int>(p.teams.size()), MPI_FLOAT, p.rank,
                                detail::kMpiTagTeams, MPI_COMM_WORLD, &p.requests[1]),
                      "MPI_Isend (values)");
    bytes_sent_ += p.command.size() + p.teams.size() * sizeof(float);
  }

  // Waits (at most the timeout) for rank r's reply and returns a reader past its status
  // byte; a reply that reports a failure, or none in time, throws an error naming r.
  io::BinaryReader receive_reply(int r, std::vector<std::uint8_t>& bytes, const char* what) {
    if (!detail::mpi_receive_bytes(bytes, r, detail::kMpiTagResults, MPI_COMM_WORLD, params_.timeout_seconds)) {
      throw Error("MpiEvaluator: rank " + std::to_string(r) + " sent no " + what + " within " +
                  std::to_string(params_.timeout_seconds) + " s (dead or hung); the run stops here");
    }
    bytes_received_ += bytes.size();
    io::BinaryReader reader(bytes, "MpiEvaluator: " + std::string(what) + " of rank " + std::to_string(r));
    if (reader.get<std::uint8_t>() == detail::kMpiFailed) {
      throw Error("MpiEvaluator: rank " + std::to_string(r) + " failed: " + reader.get_string());
    }
    return reader;
  }

  // Every worker has answered, so it has received what was sent to it.
  void complete_pending() {
    for (auto& p : pending_) {
      detail::mpi_check(MPI_Waitall(2, p.requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall (sends)");
    }
    pending_.clear();
  }

  // A worker's side of policy_gradient(): the command's shape, then Q_1, the parents,
  // their d* and their batches in one message; the children (or the failure) back.
  static std::size_t serve_policy_gradient(io::BinaryReader& command, detail::PolicyGradientWorker& gradient,
                                           ThreadPool& pool, std::vector<float>& values, MPI_Comm comm) {
    MPI_Status status;
    detail::mpi_check(MPI_Probe(0, detail::kMpiTagTeams, comm, &status), "MPI_Probe (offspring values)");
    int received = 0;
    detail::mpi_check(MPI_Get_count(&status, MPI_FLOAT, &received), "MPI_Get_count");
    values.resize(static_cast<std::size_t>(received));
    detail::mpi_check(MPI_Recv(values.data(), received, MPI_FLOAT, 0, detail::kMpiTagTeams, comm, MPI_STATUS_IGNORE),
                      "MPI_Recv (offspring values)");
    io::BinaryWriter reply;
    std::size_t count = 0;
    try {
      count = static_cast<std::size_t>(command.get<std::uint64_t>());
      const auto shape = command.get_vector<std::uint8_t>();
      command.expect_end();
      gradient.rebuild(shape);
      auto& op = *gradient.op;
      auto& critic = *gradient.critic;
      const std::size_t rows = op.layout().num_parameters();
      const std::size_t d_size = critic.conditioning_size();
      const std::size_t drawn = op.drawn_size(critic.state_size(), op.observation_size());
      auto q1 = critic.head(0).parameter_span();
      miqd::detail::check_size("MpiEvaluator::serve: offspring values from rank 0", values.size(),
                               q1.size() + count * (rows + d_size + drawn));
      const float* at = values.data();
      std::copy_n(at, q1.size(), q1.data());
      at += q1.size();
      const auto c = static_cast<Eigen::Index>(count);
      const ConstMatrixMap<float> parents(at, static_cast<Eigen::Index>(rows), c);
      const ConstMatrixMap<float> targets(at + count * rows, static_cast<Eigen::Index>(d_size), d_size > 0 ? c : 0);
      const ConstMatrixMap<float> batches(at + count * (rows + d_size), static_cast<Eigen::Index>(drawn), c);
      MatrixX<float> children(static_cast<Eigen::Index>(rows), c);
      if (d_size > 0) {
        op.apply_drawn_batch(parents, children, critic, batches, pool, targets);
      } else {
        op.apply_drawn_batch(parents, children, critic, batches, pool);
      }
      reply.put(detail::kMpiOk);
      reply.put_vector(std::span<const float>(children.data(), static_cast<std::size_t>(children.size())));
    } catch (const std::exception& e) {
      count = 0;
      reply = io::BinaryWriter();
      reply.put(detail::kMpiFailed);
      reply.put_string(e.what());
    }
    detail::mpi_send_bytes(reply.take(), 0, detail::kMpiTagResults, comm);
    return count;
  }

  // Sends left incomplete by a batch that failed (a worker that never read them) are
  // cancelled, so that their buffers can go.
  void release_pending() noexcept {
    for (auto& p : pending_) {
      for (auto& request : p.requests) {
        if (request == MPI_REQUEST_NULL) continue;
        int done = 0;
        MPI_Test(&request, &done, MPI_STATUS_IGNORE);
        if (!done) {
          MPI_Cancel(&request);
          MPI_Request_free(&request);
        }
      }
    }
    pending_.clear();
  }

  Evaluator<E> local_;
  MpiParams params_;
  std::vector<PendingSend> pending_;
  std::uint64_t bytes_sent_ = 0, bytes_received_ = 0;
  int rank_ = 0;
  int ranks_ = 1;
};

}  // namespace miqd::parallel
