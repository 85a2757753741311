// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief intrinsic::Novelty: QD-PG's state-novelty reward, the mean squared distance of a
 * state descriptor to its k nearest neighbours in a bounded FIFO archive.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <limits>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/intrinsic/bd_distance.hpp>
#include <miqd/intrinsic/detail/common.hpp>
#include <miqd/io/record.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace miqd::intrinsic {

/**
 * @brief Hyper-parameters of Novelty; the defaults are QDax's QD-PG state archive
 * (`qdax/core/containers/archive.py`, `qdpg_emitter.py`).
 */
struct NoveltyParams {
  std::size_t k = 5;              ///< neighbours averaged over, > 0
  std::size_t capacity = 10'000;  ///< archive size; the oldest entry goes first when full, > 0
  /// A descriptor is added only when its nearest archived neighbour is farther than this
  /// (Euclidean, not squared). 0 adds everything but exact duplicates; < 0 adds everything.
  double threshold = 0.1;
  double scale = 1.0;  ///< multiplies the reward (QDax's `scaling_ratio`)
  /// Which per-step vector of a batch is the state descriptor rewards() scores.
  DescriptorSource source = DescriptorSource::feature;
};

/**
 * @brief State-novelty reward over a bounded FIFO archive of state descriptors.
 *
 * Pierrot, Macé, Chalumeau, Flajolet, Cideron, Beguir, Cully, Sigaud & Perrin-Gilbert,
 * 2022, "Diversity Policy Gradient for Sample Efficient Quality-Diversity Optimization",
 * GECCO. QD-PG trains a diversity critic on a per-step novelty reward instead of the
 * environment's reward; following QDax's version of it, the reward of a state descriptor b
 * is
 * @code{.unparsed}
 *   novelty(b) = scale * (1 / k) * sum_{j in kNN(b)} ||b - a_j||^2
 * @endcode
 * over its k nearest archived descriptors a_j (all of them while the archive holds fewer
 * than k; 0 while it is empty, since nothing has been seen to differ from).
 *
 * **Add rule.** add() takes descriptors in column order; each is appended when its nearest
 * neighbour among the current entries (which include those accepted earlier in the same
 * call) is farther than `threshold`, so near-duplicates do not crowd the archive. When the
 * archive is full the oldest entry is overwritten (FIFO), so it follows the recent states
 * of a population that keeps moving.
 *
 * **Layout.** The archive is a structure of arrays: one column-major `capacity x dim`
 * matrix, so each coordinate of all entries is contiguous, allocated at construction. The
 * k-nearest search is brute force, blocked for the cache: for a block of entries that fits
 * in L1, every query of a batch computes its squared distances to the whole block with
 * vectorised coordinate-by-coordinate passes (contiguous loads, no gathers), then scans
 * them against its current k-th best; the block is reused by all queries before the next
 * one is loaded, so the archive streams from memory once per batch rather than once per
 * query.
 *
 * @tparam T scalar type of descriptors and rewards.
 *
 * @code{.cpp}
 * miqd::intrinsic::Novelty<float> novelty(2, {.k = 5, .capacity = 10000});
 * novelty.add(episode_features);                 // 2 x steps, after each evaluation
 * Eigen::MatrixXf r(1, batch.size());
 * novelty.rewards(batch, targets, r);            // targets ignored
 * @endcode
 */
template <class T = Scalar>
class Novelty {
 public:
  /// Scalar type of descriptors and rewards.
  using scalar_type = T;
  /// The mini-batch type rewards() reads.
  using batch_type = rl::Batch<T>;
  /// Matrix type of descriptors and rewards.
  using matrix_type = MatrixX<T>;
  /// Hyper-parameter type.
  using params_type = NoveltyParams;

  /**
   * @brief An empty archive of `dim`-dimensional descriptors.
   * @param dim descriptor size, > 0.
   * @param params hyper-parameters.
   * @throws ConfigError when `dim`, `k` or `capacity` is 0, or a number is not finite.
   */
  explicit Novelty(std::size_t dim, params_type params = {}) : dim_(dim), params_(params) {
    auto bad = [](const std::string& what) { throw ConfigError("intrinsic::Novelty: " + what); };
    if (dim_ == 0) bad("descriptor size must be positive");
    if (params_.k == 0) bad("k must be positive");
    if (params_.capacity == 0) bad("capacity must be positive");
    if (!std::isfinite(params_.threshold)) bad("threshold must be finite");
    if (!std::isfinite(params_.scale)) bad("scale must be finite");
    entries_.setZero(static_cast<Eigen::Index>(params_.capacity), static_cast<Eigen::Index>(dim_));
  }

  /// @brief The hyper-parameters.
  [[nodiscard]] const params_type& params() const noexcept { return params_; }
  /// @brief Descriptor size.
  [[nodiscard]] std::size_t dim() const noexcept { return dim_; }
  /// @brief Number of entries held (at most `params().capacity`).
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// @brief Slot the next accepted descriptor is written to.
  [[nodiscard]] std::size_t head() const noexcept { return head_; }
  /// @brief The storage, `capacity x dim`: row i is slot i; rows at or past size() are unused.
  [[nodiscard]] const matrix_type& entries() const noexcept { return entries_; }
  /// @brief Empties the archive (the storage is kept).
  void clear() noexcept { size_ = head_ = 0; }

  /**
   * @brief Offers descriptors to the archive under the add rule (see the class).
   * @param descriptors `dim x m`, one descriptor per column, taken in column order.
   * @return how many were accepted.
   * @throws DimensionError when the row count is not dim().
   */
  std::size_t add(const Eigen::Ref<const matrix_type>& descriptors) {
    check_rows("intrinsic::Novelty::add", descriptors.rows());
    const auto threshold_sq = params_.threshold < 0 ? -1.0 : params_.threshold * params_.threshold;
    std::size_t accepted = 0;
    for (Eigen::Index i = 0; i < descriptors.cols(); ++i) {
      const T* q = descriptors.col(i).data();
      if (size_ > 0 && threshold_sq >= 0 && !(nearest_sq(q) > threshold_sq)) continue;
      entries_.row(static_cast<Eigen::Index>(head_)) = descriptors.col(i).transpose();
      head_ = (head_ + 1) % params_.capacity;
      size_ = std::min(size_ + 1, params_.capacity);
      ++accepted;
    }
    return accepted;
  }

  /**
   * @brief Novelty of each query: scale times the mean squared distance to its k nearest
   * entries (see the class).
   * @param queries `dim x n`.
   * @param out `1 x n`.
   * @throws DimensionError on a shape mismatch.
   */
  void novelty(const Eigen::Ref<const matrix_type>& queries, Eigen::Ref<matrix_type> out) const {
    check_rows("intrinsic::Novelty::novelty", queries.rows());
    const auto n = static_cast<std::size_t>(queries.cols());
    detail::check_out("intrinsic::Novelty::novelty", static_cast<std::size_t>(out.rows()),
                      static_cast<std::size_t>(out.cols()), n);
    if (size_ == 0) {
      out.setZero();
      return;
    }
    const std::size_t k = std::min(params_.k, size_);
    // best[q * k + j]: query q's j-th smallest squared distance so far, ascending.
    std::vector<T> best(n * k, std::numeric_limits<T>::infinity());
    const std::size_t block = std::max<std::size_t>(64, block_bytes / ((dim_ + 1) * sizeof(T)));
    VectorX<T> dist(static_cast<Eigen::Index>(std::min(block, size_)));
    for (std::size_t b0 = 0; b0 < size_; b0 += block) {
      const std::size_t len = std::min(size_ - b0, block);
      for (std::size_t q = 0; q < n; ++q) {
        const T* x = queries.col(static_cast<Eigen::Index>(q)).data();
        T* top = best.data() + q * k;
        auto d = dist.head(static_cast<Eigen::Index>(len));
        distances(x, b0, d);
        for (std::size_t e = 0; e < len; ++e) {
          const T de = d(static_cast<Eigen::Index>(e));
          if (de < top[k - 1]) insert_sorted(top, k, de);
        }
      }
    }
    const double factor = params_.scale / static_cast<double>(k);
    for (std::size_t q = 0; q < n; ++q) {
      double sum = 0.0;
      for (std::size_t j = 0; j < k; ++j) sum += static_cast<double>(best[q * k + j]);
      out(0, static_cast<Eigen::Index>(q)) = static_cast<T>(factor * sum);
    }
  }

  /**
   * @brief The novelty of every transition's state descriptor (`params().source`).
   * @param batch the mini-batch.
   * @param targets ignored (novelty needs no target).
   * @param out 1 x batch.size().
   * @throws DimensionError on a shape mismatch.
   */
  void rewards(const batch_type& batch, const Eigen::Ref<const matrix_type>& targets,
               Eigen::Ref<matrix_type> out) const {
    (void)targets;
    const matrix_type& d = params_.source == DescriptorSource::episode ? batch.episode_descriptors
                           : params_.source == DescriptorSource::fragment
                               ? batch.fragment_descriptors
                               : batch.features;
    if (static_cast<std::size_t>(d.cols()) != batch.size()) {
      throw DimensionError("intrinsic::Novelty::rewards: the batch's descriptors have " +
                           std::to_string(d.cols()) + " columns for " +
                           std::to_string(batch.size()) + " transitions");
    }
    novelty(d, out);
  }

  /**
   * @brief Writes the archive and its hyper-parameters as one `intrinsic.novelty` record (miqd/io/record.hpp).
   * @param os binary output stream.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    io::RecordWriter w("intrinsic.novelty", 1);
    w.put<std::uint32_t>(sizeof(T));
    w.put<std::uint64_t>(dim_);
    w.put<std::uint64_t>(params_.k);
    w.put<std::uint64_t>(params_.capacity);
    w.put(params_.threshold);
    w.put(params_.scale);
    w.put(static_cast<std::uint8_t>(params_.source));
    w.put<std::uint64_t>(size_);
    w.put<std::uint64_t>(head_);
    // Slot by slot (descriptor-major), whatever the in-memory layout.
    for (std::size_t e = 0; e < size_; ++e) {
      for (std::size_t c = 0; c < dim_; ++c) {
        w.put(entries_(static_cast<Eigen::Index>(e), static_cast<Eigen::Index>(c)));
      }
    }
    w.write(os);
  }

  /**
   * @brief Replaces this archive (hyper-parameters included) by one saved with save().
   * @param is binary input stream positioned at the record.
   * @throws FormatError on a truncated, corrupted or inconsistent record; `*this` is then
   *         unchanged.
   */
  void load(std::istream& is) {
    io::RecordReader r = io::read_record(is, "intrinsic.novelty", 1);
    auto fail = [&r](const std::string& what) { throw r.error(what); };
    if (r.get<std::uint32_t>() != sizeof(T)) fail("stored with another scalar type");
    const auto dim = static_cast<std::size_t>(r.get<std::uint64_t>());
    params_type p;
    p.k = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.capacity = static_cast<std::size_t>(r.get<std::uint64_t>());
    p.threshold = r.get<double>();
    p.scale = r.get<double>();
    const auto source = r.get<std::uint8_t>();
    if (source > 2) fail("unknown descriptor source " + std::to_string(source));
    p.source = static_cast<DescriptorSource>(source);
    const auto size = static_cast<std::size_t>(r.get<std::uint64_t>());
    const auto head = static_cast<std::size_t>(r.get<std::uint64_t>());
    if (dim == 0 || p.capacity == 0 || size > p.capacity || head >= p.capacity ||
        (size < p.capacity && head != size) || size * dim / dim != size ||
        size * dim * sizeof(T) != r.remaining()) {
      fail("inconsistent archive header");
    }
    Novelty restored = [&] {
      try {
        return Novelty(dim, p);
      } catch (const ConfigError& e) {
        throw r.error(std::string("invalid stored hyper-parameters: ") + e.what());
      }
    }();
    matrix_type used(static_cast<Eigen::Index>(dim), static_cast<Eigen::Index>(size));
    r.get_array(std::span<T>(used.data(), size * dim));
    restored.entries_.topRows(static_cast<Eigen::Index>(size)) = used.transpose();
    r.expect_end();
    restored.size_ = size;
    restored.head_ = head;
    *this = std::move(restored);
  }

 private:
  // About half an L1 data cache: a block of entries plus the queries' top-k lists stay hot.
  static constexpr std::size_t block_bytes = 16 * 1024;

  void check_rows(const char* who, Eigen::Index rows) const {
    if (static_cast<std::size_t>(rows) != dim_) {
      throw DimensionError(std::string(who) + ": descriptors must have " + std::to_string(dim_) +
                           " rows, got " + std::to_string(rows));
    }
  }

  // Squared distances from x to entries b0 .. b0 + d.size() - 1, one coordinate at a time:
  // each pass reads one contiguous coordinate array, which vectorises.
  template <class D>
  void distances(const T* x, std::size_t b0, Eigen::DenseBase<D>& d) const {
    const auto len = d.size();
    const auto start = static_cast<Eigen::Index>(b0);
    d.setZero();
    for (std::size_t c = 0; c < dim_; ++c) {
      d += (entries_.col(static_cast<Eigen::Index>(c)).segment(start, len).array() - x[c]).square().matrix();
    }
  }

  // Inserts d into the ascending list top[0..k), dropping the largest.
  static void insert_sorted(T* top, std::size_t k, T d) noexcept {
    std::size_t j = k - 1;
    while (j > 0 && top[j - 1] > d) {
      top[j] = top[j - 1];
      --j;
    }
    top[j] = d;
  }

  double nearest_sq(const T* q) {
    if (static_cast<std::size_t>(scratch_.size()) < size_) {
      scratch_.resize(static_cast<Eigen::Index>(params_.capacity));
    }
    auto d = scratch_.head(static_cast<Eigen::Index>(size_));
    distances(q, 0, d);
    return static_cast<double>(d.minCoeff());
  }

  std::size_t dim_;
  params_type params_;
  matrix_type entries_;
  VectorX<T> scratch_;  // distances of add()'s nearest-neighbour test
  std::size_t size_ = 0;
  std::size_t head_ = 0;
};

}  // namespace miqd::intrinsic
