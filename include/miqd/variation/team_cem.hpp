/**
 * @file
 * @brief miqd::variation::TeamCem, the cross-entropy method over flat team vectors
 * (paper eq. 14).
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <istream>
#include <ostream>
#include <cstddef>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/record.hpp>

namespace miqd::variation {

/**
 * @brief Around which mean the new variance of variation::TeamCem is measured.
 */
enum class CemVarianceCentre {
  new_mean,  ///< sum_i w_i (theta_i - mu_new)^2, as written in the paper's eq. 14
  old_mean,  ///< sum_i w_i (theta_i - mu_old)^2, as CEM-RL (Pourchot & Sigaud, 2019): larger, steps keep their length
};

/**
 * @brief Parameters of variation::TeamCem; the noise defaults are CEM-RL's.
 */
struct TeamCemParams {
  double initial_variance = 1e-3;  ///< variance of every parameter before the first tell() (CEM-RL sigma_init = 1e-3)
  double elite_fraction = 0.5;     ///< share of the told teams that update the distribution: the paper's top half
  double noise_initial = 1e-3;     ///< variance floor added at the first update (CEM-RL damp = 1e-3)
  double noise_final = 1e-5;       ///< the floor's limit (CEM-RL damp_limit = 1e-5)
  double noise_decay = 0.95;       ///< after each update: noise = decay * noise + (1 - decay) * noise_final (CEM-RL tau)
  CemVarianceCentre centre = CemVarianceCentre::new_mean;  ///< the mean the variance is measured around (paper: new)
};

/**
 * @brief Team cross-entropy method (MIQD paper, section 4.4, eq. 14): a diagonal Gaussian
 * over the flat team vector, refitted to the best teams of each generation.
 *
 * ask() samples teams theta ~ N(mu, diag(sigma^2)). tell() takes any teams with their
 * fitnesses (the paper feeds it the teams generated in the iteration), keeps the best
 * mu = max(1, floor(elite_fraction x n)) of them, theta_1 best, and sets
 *
 *     w_i      = (log(1 + mu) - log(i)) / sum_j (log(1 + mu) - log(j)),   i = 1..mu
 *     mu_new   = sum_i w_i theta_i
 *     sigma^2  = sum_i w_i (theta_i - c)^2 + noise,   c = mu_new (default) or mu_old
 *
 * The weights are those of CEM-RL (Pourchot & Sigaud, 2019, "CEM-RL: Combining
 * evolutionary and gradient-based methods for policy search", ICLR), which EvoRainbow, cited
 * by the paper, reuses. Eq. 14 writes the prefactor 1/(N/2) in front of sum w_i; with
 * weights that sum to 1 that would shrink the mean towards 0, so here the normalised
 * weights alone give the weighted mean and variance. The covariance is diagonal (a full one
 * over ~10^4 team parameters is out of reach), and the decaying noise floor of CEM-RL keeps
 * the variance from collapsing. Ties in fitness are ranked by the order given to tell().
 *
 * @code{.cpp}
 * miqd::variation::TeamCem cem(initial_team, {.initial_variance = 1e-2});
 * std::vector<float> teams = cem.ask(rng, 8);     // 8 x team size, each team contiguous
 * // ... evaluate ...
 * cem.tell(teams, fitness);
 * @endcode
 */
class TeamCem {
 public:
  /**
   * @brief A distribution centred on `initial_mean`.
   * @param initial_mean the first mean (e.g. an elite team); its size is the team size.
   * @param params variances, elite fraction, noise schedule and variance centre.
   * @throws miqd::ConfigError on an empty mean, non-finite mean entries, a negative
   *         variance or noise, an elite fraction outside (0, 1] or a decay outside [0, 1].
   */
  explicit TeamCem(std::span<const float> initial_mean, TeamCemParams params = {})
      : p_(params), mean_(initial_mean.begin(), initial_mean.end()),
        variance_(initial_mean.size(), params.initial_variance), noise_(params.noise_initial) {
    if (mean_.empty()) throw ConfigError("team cem: the initial mean is empty");
    for (double m : mean_) {
      if (!std::isfinite(m)) throw ConfigError("team cem: the initial mean is not finite");
    }
    if (!(p_.initial_variance >= 0.0) || !(p_.noise_initial >= 0.0) ||
        !(p_.noise_final >= 0.0) || !std::isfinite(p_.initial_variance)) {
      throw ConfigError("team cem: variances and noise must be finite and >= 0");
    }
    if (!(p_.elite_fraction > 0.0 && p_.elite_fraction <= 1.0)) {
      throw ConfigError("team cem: elite_fraction must be in (0, 1], got " +
                        std::to_string(p_.elite_fraction));
    }
    if (!(p_.noise_decay >= 0.0 && p_.noise_decay <= 1.0)) {
      throw ConfigError("team cem: noise_decay must be in [0, 1]");
    }
  }

  /// Size of a team vector.
  [[nodiscard]] std::size_t dim() const noexcept { return mean_.size(); }
  /// The current mean.
  [[nodiscard]] std::span<const double> mean() const noexcept { return mean_; }
  /// The current per-parameter variance.
  [[nodiscard]] std::span<const double> variance() const noexcept { return variance_; }
  /// The variance floor the next tell() adds.
  [[nodiscard]] double noise() const noexcept { return noise_; }
  /// Number of tell() calls so far.
  [[nodiscard]] std::size_t generation() const noexcept { return generation_; }
  /// The parameters.
  [[nodiscard]] const TeamCemParams& params() const noexcept { return p_; }

  /**
   * @brief The normalised rank weights w_i = (log(1+mu) - log(i)) / sum, i = 1..mu.
   * @param mu number of teams kept (>= 1).
   * @return mu positive weights, decreasing, summing to 1.
   */
  [[nodiscard]] static std::vector<double> weights(std::size_t mu) {
    if (mu == 0) throw ConfigError("team cem: weights need mu >= 1");
    std::vector<double> w(mu);
    const double top = std::log(1.0 + static_cast<double>(mu));
    for (std::size_t i = 0; i < mu; ++i) w[i] = top - std::log(static_cast<double>(i + 1));
    const double sum = std::accumulate(w.begin(), w.end(), 0.0);
    for (auto& x : w) x /= sum;
    return w;
  }

  /**
   * @brief Samples teams from N(mean, diag(variance)).
   * @param rng the random stream.
   * @param out receives out.size() / dim() teams, each contiguous.
   * @throws miqd::DimensionError when out.size() is not a multiple of dim().
   */
  void ask(Rng& rng, std::span<float> out) const {
    if (out.size() % dim() != 0) {
      throw DimensionError("team cem ask: " + std::to_string(out.size()) +
                           " floats are not a whole number of teams of " + std::to_string(dim()));
    }
    for (std::size_t i = 0; i < out.size(); i += dim()) {
      for (std::size_t j = 0; j < dim(); ++j) {
        out[i + j] = static_cast<float>(mean_[j] + std::sqrt(variance_[j]) * rng.normal());
      }
    }
  }

  /**
   * @brief Samples `n` teams.
   * @param rng the random stream.
   * @param n number of teams.
   * @return n x dim() floats.
   */
  [[nodiscard]] std::vector<float> ask(Rng& rng, std::size_t n) const {
    std::vector<float> out(n * dim());
    ask(rng, out);
    return out;
  }

  /**
   * @brief Refits the distribution to the best teams (eq. 14).
   * @param teams n x dim() floats, each team contiguous (sampled by ask() or not).
   * @param fitness n finite fitnesses (higher is better).
   * @throws miqd::DimensionError on inconsistent sizes or n = 0; miqd::NumericError when a
   *         fitness or team entry is not finite (before anything changes).
   */
  void tell(std::span<const float> teams, std::span<const double> fitness) {
    const std::size_t n = fitness.size();
    if (n == 0) throw DimensionError("team cem tell: no teams");
    miqd::detail::check_size("team cem tell: teams (n x dim)", teams.size(), n * dim());
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(fitness[i])) {
        throw NumericError("team cem tell: fitness of team " + std::to_string(i) +
                           " is not finite");
      }
    }
    for (std::size_t i = 0; i < teams.size(); ++i) {
      if (!std::isfinite(teams[i])) {
        throw NumericError("team cem tell: team " + std::to_string(i / dim()) +
                           " has a non-finite parameter");
      }
    }
    const std::size_t mu = std::max<std::size_t>(
        1, static_cast<std::size_t>(p_.elite_fraction * static_cast<double>(n)));
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return fitness[a] > fitness[b]; });
    const std::vector<double> w = weights(mu);
    std::vector<double> new_mean(dim(), 0.0);
    for (std::size_t i = 0; i < mu; ++i) {
      const float* t = teams.data() + order[i] * dim();
      for (std::size_t j = 0; j < dim(); ++j) new_mean[j] += w[i] * t[j];
    }
    const std::vector<double>& c = p_.centre == CemVarianceCentre::new_mean ? new_mean : mean_;
    std::vector<double> new_var(dim(), 0.0);
    for (std::size_t i = 0; i < mu; ++i) {
      const float* t = teams.data() + order[i] * dim();
      for (std::size_t j = 0; j < dim(); ++j) {
        const double z = t[j] - c[j];
        new_var[j] += w[i] * z * z;
      }
    }
    for (auto& v : new_var) v += noise_;
    mean_ = std::move(new_mean);
    variance_ = std::move(new_var);
    noise_ = p_.noise_decay * noise_ + (1.0 - p_.noise_decay) * p_.noise_final;
    ++generation_;
  }

  /**
   * @brief Writes the distribution (mean, variance, noise floor, generation) for a
   * checkpoint, as one `variation.team_cem` record (miqd/io/record.hpp).
   * @param os binary output stream.
   */
  void save(std::ostream& os) const {
    io::RecordWriter w("variation.team_cem", 1);
    w.put<std::uint64_t>(mean_.size());
    w.put<std::uint64_t>(generation_);
    w.put(noise_);
    w.put_array(std::span<const double>(mean_));
    w.put_array(std::span<const double>(variance_));
    w.write(os);
  }

  /**
   * @brief Restores a distribution written by save() for a team of the same size.
   * @param is binary input stream.
   * @throws miqd::FormatError on a truncated, corrupted or foreign record (nothing changes);
   *         miqd::DimensionError when the saved team size differs.
   */
  void load(std::istream& is) {
    io::RecordReader r = io::read_record(is, "variation.team_cem", 1);
    const auto size = r.get<std::uint64_t>();
    if (size != mean_.size()) {
      throw DimensionError("record 'variation.team_cem': saved team size " + std::to_string(size) +
                           ", this distribution has " + std::to_string(mean_.size()));
    }
    const auto generation = r.get<std::uint64_t>();
    const double noise = r.get<double>();
    std::vector<double> mean(mean_.size()), variance(mean_.size());
    r.get_array(std::span<double>(mean));
    r.get_array(std::span<double>(variance));
    r.expect_end();
    mean_ = std::move(mean);
    variance_ = std::move(variance);
    noise_ = noise;
    generation_ = static_cast<std::size_t>(generation);
  }

 private:
  TeamCemParams p_;
  std::vector<double> mean_;
  std::vector<double> variance_;
  double noise_ = 0.0;
  std::size_t generation_ = 0;
};

}  // namespace miqd::variation
