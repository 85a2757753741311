// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief intrinsic::Mine: the MINE mutual-information estimator between state-action pairs
 * and descriptors, and MIQD's per-step intrinsic reward derived from it.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/intrinsic/detail/common.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/clip.hpp>
#include <miqd/nn/init.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/serialize.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace miqd::intrinsic {

/**
 * @brief Hyper-parameters of Mine.
 *
 * The statistics network is 256-256 ReLU, the critic width used throughout MIQD and its
 * baselines. The learning rate 1e-4 is deliberately below the critic's 3e-4: the
 * Donsker-Varadhan gradient weights marginal samples by exp(T), a heavy-tailed factor, and
 * a small Adam step keeps the estimate (hence the reward the critic sees) from
 * oscillating while the critic learns from it. Small networks on easy problems train well
 * with 1e-3 (the tests use it). The moving-average rate alpha = 0.01 is the "small"
 * rate the MINE paper's bias correction calls for, and the usual value in MINE code.
 */
struct MineParams {
  std::vector<std::size_t> hidden = {256, 256};  ///< hidden widths of T (ReLU), at least one
  double lr = 1e-4;            ///< Adam learning rate, > 0
  double alpha = 0.01;         ///< rate of the running mean of E_marginal[exp T], in (0, 1]
  std::size_t batch_size = 256;  ///< transitions per train() batch the caller should sample, > 0; algorithm::MiqdEmitter sets it to its critic's batch, on which MINE steps
  double max_grad_norm = 0.0;  ///< clip the gradient's L2 norm to this; 0 disables clipping
};

/// @brief The two terms of the Donsker-Varadhan bound on one batch.
struct DvTerms {
  double joint_mean = 0.0;        ///< E_joint[T], the mean of T over the n joint pairs
  double log_mean_exp_marginal = 0.0;  ///< log E_marginal[exp T], over the n shuffled pairs
  /// @brief The DV lower bound E_joint[T] - log E_marginal[exp T] (nats).
  [[nodiscard]] double bound() const noexcept { return joint_mean - log_mean_exp_marginal; }
};

namespace detail {
// Fisher-Yates shuffle of 0..n-1 from rng (the same stream gives the same permutation).
inline void shuffle_permutation(std::vector<std::size_t>& perm, std::size_t n, Rng& rng) {
  perm.resize(n);
  for (std::size_t i = 0; i < n; ++i) perm[i] = i;
  for (std::size_t i = n; i > 1; --i) {
    const auto j = static_cast<std::size_t>(rng.uniform_int(i));
    std::swap(perm[i - 1], perm[j]);
  }
}

// log(mean(exp(v))) without overflow: the maximum is factored out.
template <class D>
double log_mean_exp(const Eigen::DenseBase<D>& v) {
  const double m = static_cast<double>(v.maxCoeff());
  if (!std::isfinite(m)) return m;
  double s = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += std::exp(static_cast<double>(v(i)) - m);
  return m + std::log(s / static_cast<double>(v.size()));
}

// log(exp(a) + exp(b)), stable for either being much larger.
inline double log_add_exp(double a, double b) {
  const double m = std::max(a, b);
  return m + std::log(std::exp(a - m) + std::exp(b - m));
}
}  // namespace detail

/**
 * @brief MINE: a neural lower bound on I(X; Z), trained by stochastic gradient ascent.
 *
 * Belghazi, Baratin, Rajeswar, Ozair, Bengio, Courville & Hjelm, 2018, "Mutual Information
 * Neural Estimation", ICML, arXiv:1801.04062. A statistics network T(x, z) (an nn::Mlp on
 * the concatenation [x; z], ReLU hidden layers, one identity output) is trained to
 * maximise the Donsker-Varadhan bound
 * @code{.unparsed}
 *   I(X; Z) >= E_joint[T(x, z)] - log E_marginal[exp T(x, z)]          (MIQD eq. 10)
 * @endcode
 * on a batch of n joint pairs (x_i, z_i); marginal pairs (x_i, z_pi(i)) come from a random
 * permutation pi of the z's (drawn from the caller's miqd::Rng), which samples p(x) p(z).
 *
 * **Bias-corrected gradient** (MINE section 3.2). The batch gradient of the log term,
 * sum_i exp(T_i) grad T_i / sum_i exp(T_i), is biased because the denominator is estimated
 * from the same batch. As the paper proposes, the denominator is replaced by a running
 * mean m of E_marginal[exp T]:  m <- (1 - alpha) m + alpha * mean_i exp(T_i)  (started at
 * the first batch's value), and each step ascends
 * @code{.unparsed}
 *   (1/n) sum_i grad T(x_i, z_i)  -  (1/n) sum_i exp(T(x_i, z_pi(i))) / m  grad T(x_i, z_pi(i))
 * @endcode
 * with Adam. m is kept as log m and every exponential is taken of a difference
 * (log-sum-exp), so large T never overflows; with alpha = 1 the step is the plain DV
 * gradient.
 *
 * **MIQD's intrinsic reward.** MIQD (section 4.1, eq. 8) adds lambda I(s, u; fd*) to the
 * critic's target, and its factorisation (section 4.2, eq. 11) takes the step-level term
 * as the expectation of T over single transitions. The per-transition reward is therefore
 * the pointwise DV term
 * @code{.unparsed}
 *   r_I(s, u, fd*) = T(s, u, fd*) - log m
 * @endcode
 * (reward(), rewards()): its mean over joint transitions is the DV estimate with the
 * bias-corrected denominator, it is large where (s, u) is typical of fd* and negative on
 * mismatched pairs (by Jensen, its mean over marginal pairs is at most 0 when m matches
 * the batch). Before the first training step log m is taken as 0. The caller multiplies
 * by lambda; x = [s; u] and z = fd for the batch overloads.
 *
 * @tparam T scalar type of the network, inputs and rewards (float; double for gradient
 *         checks). Reductions over a batch are carried out in double.
 *
 * @code{.cpp}
 * miqd::Rng rng(7);
 * miqd::intrinsic::Mine<float> mine(state_size + action_size, fd_size, rng);
 * buffer.sample(batch, mine.params().batch_size, rng);
 * double mi = mine.train(batch, rng);          // one ascent step, returns the DV estimate
 * Eigen::MatrixXf bonus(1, batch.size());
 * mine.rewards(batch, fd_star, bonus);         // T(s, u, fd*) - log m per transition
 * @endcode
 */
template <class T = Scalar>
class Mine {
 public:
  /// Scalar type of the network, inputs and rewards.
  using scalar_type = T;
  /// The mini-batch type of train() and rewards().
  using batch_type = rl::Batch<T>;
  /// Matrix type of inputs, targets and rewards.
  using matrix_type = MatrixX<T>;
  /// Hyper-parameter type.
  using params_type = MineParams;
  /// rewards() compares each transition with the target descriptors (a gradient emitter
  /// refuses a Conditioning part that gives none).
  static constexpr bool reads_targets = true;

  /**
   * @brief A freshly initialised estimator (PyTorch-default uniform fan-in weights).
   * @param x_size size of x (for the batch overloads: state size + action size), > 0.
   * @param z_size size of z (the descriptor), > 0.
   * @param rng stream the initial weights are drawn from.
   * @param params hyper-parameters.
   * @throws ConfigError when a size or hyper-parameter is invalid.
   */
  Mine(std::size_t x_size, std::size_t z_size, Rng& rng, params_type params = {})
      : Mine(x_size, z_size, std::move(params), 0) {
    nn::init_uniform_fan_in(net_, rng);
  }

  /// @brief The hyper-parameters.
  [[nodiscard]] const params_type& params() const noexcept { return params_; }
  /// @brief Size of x.
  [[nodiscard]] std::size_t x_size() const noexcept { return x_size_; }
  /// @brief Size of z.
  [[nodiscard]] std::size_t z_size() const noexcept { return z_size_; }
  /// @brief The statistics network T, input [x; z], one output.
  [[nodiscard]] const nn::Mlp<T>& network() const noexcept { return net_; }
  /// @brief The statistics network, writable (e.g. to set weights in tests).
  [[nodiscard]] nn::Mlp<T>& network() noexcept { return net_; }
  /// @brief Number of train() steps taken.
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
  /// @brief True once train() has set the running mean.
  [[nodiscard]] bool has_running_mean() const noexcept { return has_mean_; }
  /// @brief log m, the log of the running mean of E_marginal[exp T] (0 before training).
  [[nodiscard]] double log_running_mean() const noexcept { return has_mean_ ? log_mean_ : 0.0; }

  /**
   * @brief The DV terms on the joint pairs (x_i, z_i) and marginal pairs (x_i, z_perm[i]).
   * @param x `x_size() x n`. @param z `z_size() x n`.
   * @param perm a permutation of 0..n-1 (any index map in [0, n) is accepted).
   * @return the terms; bound() is the DV estimate.
   * @throws DimensionError on a shape mismatch.
   */
  DvTerms dv_terms(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
                   std::span<const std::size_t> perm) {
    const auto out = forward_pairs(x, z, perm, "intrinsic::Mine::dv_terms");
    return terms(out);
  }

  /**
   * @brief The DV terms and the gradient of the ascent objective w.r.t. T's parameters.
   *
   * Without `log_denominator`: the exact gradient of dv_terms(x, z, perm).bound(). With it
   * (= log m): the gradient of the surrogate E_joint[T] - E_marginal[exp T] / m, which is
   * MINE's bias-corrected direction (see the class).
   *
   * @param x `x_size() x n`. @param z `z_size() x n`.
   * @param perm index of the z paired with each x in the marginal term.
   * @param grad receives the gradient (to *ascend*), `network().num_parameters()` entries.
   * @param log_denominator log m to use instead of this batch's log E_marginal[exp T].
   * @return the DV terms of the batch (before any update).
   * @throws DimensionError on a shape mismatch.
   * @throws NumericError when T is not finite on the batch.
   */
  DvTerms gradient(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
                   std::span<const std::size_t> perm, std::span<T> grad,
                   std::optional<double> log_denominator = std::nullopt) {
    miqd::detail::check_size("intrinsic::Mine::gradient: gradient buffer", grad.size(),
                             net_.num_parameters());
    const auto out = forward_pairs(x, z, perm, "intrinsic::Mine::gradient");
    const DvTerms t = terms(out);
    check_finite(t, "intrinsic::Mine::gradient");
    backward(out, log_denominator.value_or(t.log_mean_exp_marginal), grad, false);
    return t;
  }

  /**
   * @brief One Adam ascent step on the bias-corrected DV objective.
   *
   * Draws the marginal permutation from `rng`, updates the running mean m with this
   * batch, steps along the corrected gradient (clipped to `max_grad_norm` when set).
   *
   * @param x `x_size() x n`, n >= 2. @param z `z_size() x n`.
   * @param rng stream of the marginal shuffle.
   * @return the DV estimate E_joint[T] - log E_marginal[exp T] on this batch, before the step.
   * @throws DimensionError on a shape mismatch; NumericError when T diverges.
   */
  double train(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
               Rng& rng) {
    detail::shuffle_permutation(perm_, static_cast<std::size_t>(x.cols()), rng);
    return train(x, z, std::span<const std::size_t>(perm_));
  }

  /**
   * @brief The marginal shuffle that train(x, z, rng) draws for a batch of `n` pairs: the
   * same numbers from `rng`, in the same order.
   *
   * With train(x, z, perm) this splits a step into its random part, taken where the
   * caller's stream is, and its computation, which may then run elsewhere (MIQD trains
   * MINE beside its critic): `draw_marginals(n, rng, p); train(x, z, p)` is exactly
   * `train(x, z, rng)`.
   * @param n batch size. @param rng the stream. @param perm output, a permutation of 0..n-1.
   */
  void draw_marginals(std::size_t n, Rng& rng, std::vector<std::size_t>& perm) const {
    detail::shuffle_permutation(perm, n, rng);
  }

  /**
   * @brief One Adam ascent step, as train(x, z, rng), with the marginal pairs
   * (x_i, z_perm[i]) given (see draw_marginals()).
   * @param x `x_size() x n`, n >= 2. @param z `z_size() x n`.
   * @param perm the marginal permutation, n indices in [0, n).
   * @return the DV estimate on this batch, before the step.
   * @throws DimensionError on a shape mismatch; NumericError when T diverges.
   */
  double train(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
               std::span<const std::size_t> perm) {
    const auto out = forward_pairs(x, z, perm, "intrinsic::Mine::train");
    const DvTerms t = terms(out);
    check_finite(t, "intrinsic::Mine::train");
    if (!has_mean_) {
      log_mean_ = t.log_mean_exp_marginal;
      has_mean_ = true;
    } else {
      log_mean_ = detail::log_add_exp(std::log1p(-params_.alpha) + log_mean_,
                                      std::log(params_.alpha) + t.log_mean_exp_marginal);
    }
    grad_.resize(static_cast<Eigen::Index>(net_.num_parameters()));
    std::span<T> g(grad_.data(), net_.num_parameters());
    backward(out, log_mean_, g, true);  // descent direction of the negated objective
    if (params_.max_grad_norm > 0) nn::clip_grad_norm(g, static_cast<T>(params_.max_grad_norm));
    adam_.step(net_.parameter_span(), std::span<const T>(g));
    ++steps_;
    return t.bound();
  }

  /**
   * @brief The DV estimate on a batch with a fresh marginal shuffle; changes nothing else.
   * @param x `x_size() x n`. @param z `z_size() x n`.
   * @param rng stream of the marginal shuffle.
   * @return E_joint[T] - log E_marginal[exp T] in nats.
   * @throws DimensionError on a shape mismatch.
   */
  double estimate(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
                  Rng& rng) {
    detail::shuffle_permutation(perm_, static_cast<std::size_t>(x.cols()), rng);
    return dv_terms(x, z, perm_).bound();
  }

  /**
   * @brief The raw statistics T(x_i, z_i) of each pair.
   * @param x `x_size() x n`. @param z `z_size() x n`, or `z_size() x 1` for every x.
   * @param out `1 x n`.
   * @throws DimensionError on a shape mismatch.
   */
  void statistics(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
                  Eigen::Ref<matrix_type> out) {
    const auto n = static_cast<std::size_t>(x.cols());
    check_rows("intrinsic::Mine::statistics: x", x.rows(), x_size_);
    intrinsic::detail::check_targets("intrinsic::Mine::statistics", static_cast<std::size_t>(z.rows()),
                                     static_cast<std::size_t>(z.cols()), z_size_, n);
    intrinsic::detail::check_out("intrinsic::Mine::statistics", static_cast<std::size_t>(out.rows()),
                                 static_cast<std::size_t>(out.cols()), n);
    shape(pair_input_, x_size_ + z_size_, n);
    const auto xs = static_cast<Eigen::Index>(x_size_);
    const auto zs = static_cast<Eigen::Index>(z_size_);
    pair_input_.topRows(xs) = x;
    if (z.cols() == 1) {
      pair_input_.bottomRows(zs).colwise() = z.col(0);
    } else {
      pair_input_.bottomRows(zs) = z;
    }
    out = net_.forward_batch(pair_input_);
  }

  /**
   * @brief MIQD's per-transition reward T(x_i, z_i) - log m (see the class).
   * @param x `x_size() x n`. @param z targets, `z_size() x n` or `z_size() x 1`.
   * @param out `1 x n`.
   * @throws DimensionError on a shape mismatch.
   */
  void reward(const Eigen::Ref<const matrix_type>& x, const Eigen::Ref<const matrix_type>& z,
              Eigen::Ref<matrix_type> out) {
    statistics(x, z, out);
    out.array() -= static_cast<T>(log_running_mean());
  }

  /**
   * @brief One train() step on a replay batch: x = [states; actions], z = fragment
   * descriptors (the joint samples (s, u, fd_t) of MIQD section 4.2).
   * @param batch the mini-batch. @param rng stream of the marginal shuffle.
   * @return the DV estimate on the batch, before the step.
   * @throws DimensionError when the batch's sizes do not match x_size() and z_size().
   */
  double train(const batch_type& batch, Rng& rng) {
    return train(batch_x(batch), batch.fragment_descriptors, rng);
  }

  /**
   * @brief One train() step on a replay batch with the marginal shuffle given (see
   * draw_marginals()): `draw_marginals(batch.size(), rng, p); train(batch, p)` is exactly
   * `train(batch, rng)`.
   * @param batch the mini-batch. @param perm the marginal permutation.
   * @return the DV estimate on the batch, before the step.
   * @throws DimensionError when the batch's sizes do not match x_size() and z_size().
   */
  double train(const batch_type& batch, std::span<const std::size_t> perm) {
    return train(batch_x(batch), batch.fragment_descriptors, perm);
  }

  /**
   * @brief The DV estimate on a replay batch (x = [states; actions], z = fragment descriptors).
   * @param batch the mini-batch. @param rng stream of the marginal shuffle.
   * @return the estimate in nats.
   * @throws DimensionError on a size mismatch.
   */
  double estimate(const batch_type& batch, Rng& rng) {
    return estimate(batch_x(batch), batch.fragment_descriptors, rng);
  }

  /**
   * @brief MIQD's intrinsic reward T(s, u, fd*) - log m of every transition of a batch.
   * @param batch the mini-batch (its states and actions give x).
   * @param targets fd*, `z_size() x n` or `z_size() x 1`.
   * @param out `1 x batch.size()`.
   * @throws DimensionError on a size mismatch.
   */
  void rewards(const batch_type& batch, const Eigen::Ref<const matrix_type>& targets,
               Eigen::Ref<matrix_type> out) {
    reward(batch_x(batch), targets, out);
  }

  /**
   * @brief Writes the estimator (hyper-parameters, network, Adam state, running mean and
   * step count): an `intrinsic.mine` record, then the network's and the optimiser's records.
   * @param os binary output stream.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    io::RecordWriter w("intrinsic.mine", 1);
    w.put<std::uint32_t>(sizeof(T));
    w.put<std::uint64_t>(x_size_);
    w.put<std::uint64_t>(z_size_);
    w.put<std::uint64_t>(params_.hidden.size());
    for (auto h : params_.hidden) w.put<std::uint64_t>(h);
    w.put(params_.lr);
    w.put(params_.alpha);
    w.put<std::uint64_t>(params_.batch_size);
    w.put(params_.max_grad_norm);
    w.put(has_mean_);
    w.put(log_mean_);
    w.put<std::uint64_t>(steps_);
    w.write(os);
    nn::save(os, net_);
    nn::save(os, adam_);
  }

  /**
   * @brief Replaces this estimator by one saved with save() (shapes and hyper-parameters
   * included).
   * @param is binary input stream positioned at the record.
   * @throws FormatError on a truncated, corrupted or inconsistent record; `*this` is then
   *         unchanged.
   */
  void load(std::istream& is) {
    io::RecordReader r = io::read_record(is, "intrinsic.mine", 1);
    auto fail = [&r](const std::string& what) { throw r.error(what); };
    if (r.get<std::uint32_t>() != sizeof(T)) fail("stored with another scalar type");
    const auto xs = static_cast<std::size_t>(r.get<std::uint64_t>());
    const auto zs = static_cast<std::size_t>(r.get<std::uint64_t>());
    const auto layers = r.get<std::uint64_t>();
    if (layers > 1024) fail("implausible number of hidden layers " + std::to_string(layers));
    params_type p;
    p.hidden.resize(static_cast<std::size_t>(layers));
    for (auto& h : p.hidden) h = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.lr = r.get<double>();
    p.alpha = r.get<double>();
    p.batch_size = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.max_grad_norm = r.get<double>();
    const bool has_mean = r.get<bool>();
    const double log_mean = r.get<double>();
    const auto steps = r.get<std::uint64_t>();
    r.expect_end();
    try {
      Mine restored(xs, zs, p, 0);
      nn::load(is, restored.net_);
      nn::load(is, restored.adam_);
      restored.has_mean_ = has_mean;
      restored.log_mean_ = log_mean;
      restored.steps_ = steps;
      *this = std::move(restored);
    } catch (const FormatError&) {
      throw;
    } catch (const Error& e) {
      fail(std::string("inconsistent record: ") + e.what());
    }
  }

 private:
  Mine(std::size_t x_size, std::size_t z_size, params_type params, int /*uninitialised*/)
      : x_size_(x_size),
        z_size_(z_size),
        params_(validated(std::move(params), x_size, z_size)),
        net_(layout(x_size, z_size, params_.hidden)),
        adam_(net_.num_parameters(), nn::AdamParams{.lr = params_.lr}) {}

  static params_type validated(params_type p, std::size_t xs, std::size_t zs) {
    auto bad = [](const std::string& what) { throw ConfigError("intrinsic::Mine: " + what); };
    if (xs == 0) bad("x size must be positive");
    if (zs == 0) bad("z size must be positive");
    if (p.hidden.empty()) bad("the statistics network needs at least one hidden layer");
    for (auto h : p.hidden) {
      if (h == 0) bad("hidden widths must be positive");
    }
    if (!(p.lr > 0) || !std::isfinite(p.lr)) bad("lr must be positive, got " + std::to_string(p.lr));
    if (!(p.alpha > 0 && p.alpha <= 1)) bad("alpha must be in (0, 1], got " + std::to_string(p.alpha));
    if (p.batch_size == 0) bad("batch_size must be positive");
    if (!(p.max_grad_norm >= 0) || !std::isfinite(p.max_grad_norm)) {
      bad("max_grad_norm must be >= 0, got " + std::to_string(p.max_grad_norm));
    }
    return p;
  }

  static nn::MlpLayout layout(std::size_t xs, std::size_t zs, const std::vector<std::size_t>& hidden) {
    std::vector<std::size_t> sizes;
    sizes.push_back(xs + zs);
    sizes.insert(sizes.end(), hidden.begin(), hidden.end());
    sizes.push_back(1);
    std::vector<nn::Activation> acts(hidden.size(), nn::Activation::relu);
    acts.push_back(nn::Activation::identity);
    return nn::MlpLayout(std::move(sizes), std::move(acts));
  }

  static void check_rows(const char* who, Eigen::Index rows, std::size_t expected) {
    if (static_cast<std::size_t>(rows) != expected) {
      throw DimensionError(std::string(who) + ": expected " + std::to_string(expected) +
                           " rows, got " + std::to_string(rows));
    }
  }

  static void check_finite(const DvTerms& t, const char* who) {
    if (!std::isfinite(t.joint_mean) || !std::isfinite(t.log_mean_exp_marginal)) {
      throw NumericError(std::string(who) + ": the statistics network's output is not finite");
    }
  }

  static void shape(matrix_type& m, std::size_t rows, std::size_t cols) {
    const auto r = static_cast<Eigen::Index>(rows);
    const auto c = static_cast<Eigen::Index>(cols);
    if (m.rows() != r || m.cols() != c) m.resize(r, c);
  }

  // [states; actions] of a batch, into a reused buffer.
  const matrix_type& batch_x(const batch_type& batch) {
    const auto s = static_cast<std::size_t>(batch.states.rows());
    const auto u = static_cast<std::size_t>(batch.actions.rows());
    if (s + u != x_size_) {
      throw DimensionError("intrinsic::Mine: the batch's state size " + std::to_string(s) +
                           " + action size " + std::to_string(u) + " differs from x size " +
                           std::to_string(x_size_));
    }
    const auto n = static_cast<Eigen::Index>(batch.size());
    if (batch.states.cols() != n || batch.actions.cols() != n) {
      throw DimensionError("intrinsic::Mine: the batch's states and actions must have " +
                           std::to_string(n) + " columns");
    }
    shape(xbuf_, x_size_, batch.size());
    xbuf_.topRows(static_cast<Eigen::Index>(s)) = batch.states;
    xbuf_.bottomRows(static_cast<Eigen::Index>(u)) = batch.actions;
    return xbuf_;
  }

  // One forward pass over 2n columns: joint pairs first, then marginal pairs. Returns T.
  ConstMatrixMap<T> forward_pairs(const Eigen::Ref<const matrix_type>& x,
                                  const Eigen::Ref<const matrix_type>& z,
                                  std::span<const std::size_t> perm, const char* who) {
    check_rows(who, x.rows(), x_size_);
    check_rows(who, z.rows(), z_size_);
    const auto n = static_cast<std::size_t>(x.cols());
    miqd::detail::check_size("intrinsic::Mine: z columns", static_cast<std::size_t>(z.cols()), n);
    miqd::detail::check_size("intrinsic::Mine: permutation", perm.size(), n);
    if (n < 2) throw DimensionError(std::string(who) + ": needs at least 2 pairs, got " + std::to_string(n));
    shape(input_, x_size_ + z_size_, 2 * n);
    const auto xs = static_cast<Eigen::Index>(x_size_);
    const auto zs = static_cast<Eigen::Index>(z_size_);
    const auto nn_ = static_cast<Eigen::Index>(n);
    input_.topLeftCorner(xs, nn_) = x;
    input_.topRightCorner(xs, nn_) = x;
    input_.bottomLeftCorner(zs, nn_) = z;
    for (std::size_t i = 0; i < n; ++i) {
      if (perm[i] >= n) throw DimensionError(std::string(who) + ": permutation index out of range");
      input_.col(nn_ + static_cast<Eigen::Index>(i)).tail(zs) = z.col(static_cast<Eigen::Index>(perm[i]));
    }
    return net_.forward_batch(input_);
  }

  static DvTerms terms(const ConstMatrixMap<T>& out) {
    const Eigen::Index n = out.cols() / 2;
    DvTerms t;
    double s = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) s += static_cast<double>(out(0, i));
    t.joint_mean = s / static_cast<double>(n);
    t.log_mean_exp_marginal = detail::log_mean_exp(out.rightCols(n));
    return t;
  }

  // dObjective/dT: 1/n on joint columns, -exp(T_i - log_den)/n on marginal columns;
  // negated when `descent` (for a minimiser such as Adam). Then back through T.
  void backward(const ConstMatrixMap<T>& out, double log_den, std::span<T> grad, bool descent) {
    const Eigen::Index n = out.cols() / 2;
    if (dy_.cols() != 2 * n) dy_.resize(1, 2 * n);
    const double sign = descent ? -1.0 : 1.0;
    const double inv_n = 1.0 / static_cast<double>(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      dy_(0, i) = static_cast<T>(sign * inv_n);
      dy_(0, n + i) =
          static_cast<T>(-sign * inv_n * std::exp(static_cast<double>(out(0, n + i)) - log_den));
    }
    net_.backward(dy_, grad);
  }

  std::size_t x_size_;
  std::size_t z_size_;
  params_type params_;
  nn::Mlp<T> net_;
  nn::Adam<T> adam_;
  bool has_mean_ = false;
  double log_mean_ = 0.0;
  std::uint64_t steps_ = 0;
  // Reused buffers: no allocation per step once the batch sizes are fixed. Training
  // (2n columns) and rewards (n columns) keep separate inputs so that alternating them
  // does not reallocate.
  matrix_type input_, pair_input_, dy_, xbuf_;
  VectorX<T> grad_;
  std::vector<std::size_t> perm_;
};

}  // namespace miqd::intrinsic
