/**
 * @file
 * @brief miqd::archive::BasicArchive, the structure-of-arrays elite store shared by the grid
 * and CVT archives.
 */
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <limits>
#include <ostream>
#include <ranges>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <miqd/archive/concepts.hpp>
#include <miqd/io/record.hpp>
#include <miqd/archive/insert_status.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

namespace miqd::archive {

/**
 * @brief A read-only view of one elite: its cell, fitness, descriptor and solution.
 *
 * The spans point into the archive and stay valid until the next add(), clear() or load().
 */
struct EliteView {
  std::size_t cell = 0;                 ///< cell index in [0, capacity())
  double fitness = 0.0;                 ///< the elite's fitness
  std::span<const float> descriptor;    ///< the elite's own (unclipped) descriptor
  std::span<const float> solution;      ///< the elite's flat solution vector
};

/**
 * @brief How many candidates of one add() call were added, improved or rejected.
 */
struct InsertCounts {
  std::size_t added = 0;     ///< entered an empty cell
  std::size_t improved = 0;  ///< replaced a worse occupant
  std::size_t rejected = 0;  ///< did not enter
};

/**
 * @brief A MAP-Elites archive over a tessellation of the descriptor space: at most one elite
 * per cell, stored as structure of arrays.
 *
 * @tparam T an archive::Tessellation (archive::GridTessellation or archive::CvtTessellation);
 *           it maps a descriptor to its cell and is the only part in which the grid and CVT
 *           archives differ. Users normally name the aliases archive::Grid and archive::Cvt.
 *
 * @code{.cpp}
 * miqd::archive::Grid archive(miqd::archive::GridParams{.cells_per_dim = {32, 32}}, 1500);
 * auto status = archive.add(solutions, fitness, descriptors);   // batch, paper eq. 4
 * auto parents = archive.sample(rng, 2);                        // uniform over elites
 * std::span<const float> team = archive.solution(parents[0]);
 * @endcode
 *
 * **Storage.** Fitness (double), descriptor (float, descriptor_size() per cell) and solution
 * (float, solution_size() per cell) of every cell live in three arrays allocated once at
 * construction (capacity() x size), beside an occupancy mask and the list of occupied cells
 * in the order they were first filled. There is no per-cell heap object, an insertion copies
 * the winning solution once, and sampling a uniform elite is O(1).
 *
 * **Insertion (paper eq. 4).** A candidate enters its cell if the cell is empty or if its
 * fitness is strictly greater than the occupant's. Within one batch the candidates of a cell
 * compete first: the highest fitness wins, and among equal fitnesses the earliest candidate
 * of the batch wins, so the result does not depend on anything but the batch order; a tie
 * with the occupant keeps the occupant. Only the winner's solution is copied. Descriptors
 * outside the bounds belong to the nearest edge cell (the tessellation clips them); the elite
 * keeps its own unclipped descriptor. Solutions are copied as given and are not checked for
 * NaN (that would double the memory traffic); a non-finite fitness or descriptor is an error.
 *
 * **Threads.** add(), clear() and load() modify the archive; const members may be called
 * concurrently from several threads (they use no shared scratch space).
 *
 * @see archive::Archive, archive::Grid, archive::Cvt, archive::metrics()
 */
template <Tessellation T>
class BasicArchive {
 public:
  /// The tessellation that maps descriptors to cells.
  using tessellation_type = T;
  /// The parameters the tessellation is built from.
  using params_type = typename T::params_type;

  /// Version of the binary file layout written by write().
  static constexpr std::uint32_t format_version = 1;

  /**
   * @brief An empty archive over the tessellation built from `params`.
   * @param params tessellation parameters (see archive::GridParams, archive::CvtParams).
   * @param solution_size floats per solution (a whole team's parameters); must be >= 1.
   * @throws miqd::ConfigError on invalid parameters.
   */
  BasicArchive(const params_type& params, std::size_t solution_size)
      : BasicArchive(T(params), solution_size) {}

  /**
   * @brief An empty archive over an existing tessellation.
   * @param tessellation the cells; copied into the archive.
   * @param solution_size floats per solution; must be >= 1.
   * @throws miqd::ConfigError when solution_size is 0, or cells x solution_size floats overflow
   *         std::size_t.
   */
  BasicArchive(T tessellation, std::size_t solution_size)
      : tess_(std::move(tessellation)), solution_size_(solution_size) {
    if (solution_size_ == 0) throw ConfigError("archive: solution_size must be at least 1");
    allocate();
  }

  /**
   * @brief An empty archive over the tessellation built from `params`, without a solution
   * size: the QdLoop it is given to sizes it to its teams (add() refuses until then).
   * @param params tessellation parameters.
   * @throws miqd::ConfigError on invalid parameters.
   */
  explicit BasicArchive(const params_type& params) : BasicArchive(T(params)) {}

  /**
   * @brief An empty archive over an existing tessellation, without a solution size (see
   * above). @param tessellation the cells.
   */
  explicit BasicArchive(T tessellation) : tess_(std::move(tessellation)), solution_size_(0) { allocate(); }

  /// Number of cells.
  [[nodiscard]] std::size_t capacity() const noexcept { return fitness_.size(); }
  /// Whether the archive has a solution size (false only for one built without it).
  [[nodiscard]] bool sized() const noexcept { return solution_size_ > 0; }

 private:
  void allocate() {
    const std::size_t n = tess_.num_cells();
    // 2^32 cells of 2^32 floats would wrap the size of the solution array to 0.
    if (solution_size_ > std::numeric_limits<std::size_t>::max() / n) {
      throw ConfigError("archive: " + std::to_string(n) + " cells x " + std::to_string(solution_size_) +
                        " floats per solution overflow the address space");
    }
    dims_ = tess_.dims();
    fitness_.assign(n, -std::numeric_limits<double>::infinity());
    descriptors_.assign(n * dims_, 0.0f);
    solutions_.assign(n * solution_size_, 0.0f);
    mask_.assign(n, 0);
    occupied_.reserve(n);
    slot_.assign(n, 0);
    dense_.assign(n * dims_, 0.0f);
    winner_.assign(n, kNoWinner);
    touched_.reserve(n);
  }

 public:
  /// Number of occupied cells.
  [[nodiscard]] std::size_t size() const noexcept { return occupied_.size(); }
  /// True when no cell is occupied.
  [[nodiscard]] bool empty() const noexcept { return occupied_.empty(); }
  /// Dimension of the descriptor space.
  [[nodiscard]] std::size_t descriptor_size() const noexcept { return dims_; }
  /// Floats per solution.
  [[nodiscard]] std::size_t solution_size() const noexcept { return solution_size_; }
  /// The tessellation (grid shape or CVT centroids).
  [[nodiscard]] const T& tessellation() const noexcept { return tess_; }

  /**
   * @brief The cell of a descriptor; descriptors outside the bounds go to the edge cell.
   * @param descriptor descriptor_size() finite values.
   * @throws miqd::DimensionError on a wrong size, miqd::NumericError on a non-finite value.
   */
  [[nodiscard]] std::size_t cell_of(std::span<const float> descriptor) const {
    detail_check("archive cell_of: descriptor", descriptor.size(), dims_);
    for (std::size_t k = 0; k < dims_; ++k) {
      if (!std::isfinite(descriptor[k])) {
        throw NumericError("archive cell_of: descriptor component " + std::to_string(k) +
                           " is not finite");
      }
    }
    return tess_.cell_of(descriptor);
  }

  /// True when cell `cell` holds an elite. @param cell index in [0, capacity()).
  [[nodiscard]] bool occupied(std::size_t cell) const {
    check_cell(cell);
    return mask_[cell] != 0;
  }

  /// Fitness of the elite in `cell`; -infinity when the cell is empty. @param cell index.
  [[nodiscard]] double fitness(std::size_t cell) const {
    check_cell(cell);
    return fitness_[cell];
  }

  /// The descriptor of the elite in `cell` (meaningless when empty). @param cell index.
  [[nodiscard]] std::span<const float> descriptor(std::size_t cell) const {
    check_cell(cell);
    return {descriptors_.data() + cell * dims_, dims_};
  }

  /// The solution of the elite in `cell` (meaningless when empty). @param cell index.
  [[nodiscard]] std::span<const float> solution(std::size_t cell) const {
    check_cell(cell);
    return {solutions_.data() + cell * solution_size_, solution_size_};
  }

  /// The elite in `cell` as one view. @param cell index of an occupied cell.
  [[nodiscard]] EliteView elite(std::size_t cell) const {
    check_cell(cell);
    return {cell, fitness_[cell], {descriptors_.data() + cell * dims_, dims_},
            {solutions_.data() + cell * solution_size_, solution_size_}};
  }

  /// The occupied cells, in the order in which they were first filled.
  [[nodiscard]] std::span<const std::size_t> occupied_cells() const noexcept {
    return occupied_;
  }

  /**
   * @brief All elites as a range of archive::EliteView, in occupied_cells() order.
   *
   * @code{.cpp}
   * for (const auto& e : archive.elites()) total += e.fitness;
   * @endcode
   */
  [[nodiscard]] auto elites() const {
    return std::views::transform(std::span<const std::size_t>(occupied_),
                                 [this](std::size_t c) { return elite(c); });
  }

  /**
   * @brief Offers a batch of candidates (paper eq. 4) and reports what happened to each.
   *
   * @param solutions batch x solution_size() floats, each candidate's solution contiguous.
   * @param fitness one finite fitness per candidate; its size is the batch size.
   * @param descriptors batch x descriptor_size() floats, each descriptor contiguous.
   * @return one archive::InsertStatus per candidate, in batch order.
   * @throws miqd::DimensionError on inconsistent sizes, miqd::NumericError (naming the
   *         candidate) on a non-finite fitness or descriptor; in both cases before anything
   *         is modified.
   */
  std::vector<InsertStatus> add(std::span<const float> solutions, std::span<const double> fitness,
                                std::span<const float> descriptors) {
    std::vector<InsertStatus> status(fitness.size());
    add(solutions, fitness, descriptors, status);
    return status;
  }

  /**
   * @brief As add() above, writing the statuses into `status` (no allocation).
   * @param solutions batch x solution_size() floats.
   * @param fitness batch finite values.
   * @param descriptors batch x descriptor_size() floats.
   * @param status batch entries, overwritten.
   * @return the counts of each outcome.
   */
  InsertCounts add(std::span<const float> solutions, std::span<const double> fitness,
                   std::span<const float> descriptors, std::span<InsertStatus> status) {
    return add_batch(solutions, fitness, descriptors, status, nullptr, nullptr);
  }

  /**
   * @brief As add() above, also reporting each candidate's cell and the elite it competed
   * with, in the same pass (what a caller needs for pyribs-style per-candidate reports,
   * without looking every cell up again).
   * @param solutions batch x solution_size() floats.
   * @param fitness batch finite values.
   * @param descriptors batch x descriptor_size() floats.
   * @param status batch entries, overwritten.
   * @param cells batch entries, overwritten with each candidate's cell.
   * @param occupant batch entries, overwritten with the fitness of the elite the candidate's
   *        cell held before this call, or -infinity where the cell was empty: a candidate
   *        improves on its cell by fitness - occupant.
   * @return the counts of each outcome.
   */
  InsertCounts add(std::span<const float> solutions, std::span<const double> fitness,
                   std::span<const float> descriptors, std::span<InsertStatus> status,
                   std::span<std::size_t> cells, std::span<double> occupant) {
    detail_check("archive add: cells (batch)", cells.size(), fitness.size());
    detail_check("archive add: occupant (batch)", occupant.size(), fitness.size());
    return add_batch(solutions, fitness, descriptors, status, cells.data(), occupant.data());
  }

  /**
   * @brief Draws `n` occupied cells uniformly, with replacement (uniform parent selection).
   * @param rng the random stream.
   * @param n number of draws.
   * @return n cell indices.
   * @throws miqd::Error when n > 0 and the archive is empty.
   */
  [[nodiscard]] std::vector<std::size_t> sample(Rng& rng, std::size_t n) const {
    std::vector<std::size_t> out(n);
    sample(rng, std::span<std::size_t>(out));
    return out;
  }

  /**
   * @brief As sample() above, filling `out` (no allocation).
   * @param rng the random stream.
   * @param out receives out.size() draws.
   */
  void sample(Rng& rng, std::span<std::size_t> out) const {
    if (out.empty()) return;
    if (occupied_.empty()) throw Error("archive sample: the archive is empty");
    for (auto& c : out) c = occupied_[rng.uniform_int(occupied_.size())];
  }

  /**
   * @brief The `k` elites whose stored descriptors are nearest (Euclidean) to `descriptor`,
   * nearest first; equal distances are ordered by cell index. Fewer when size() < k.
   *
   * Used by MIQD for the neighbour policies N_K(fd*) of its target values (paper eq. 13).
   * Brute force over the elites, O(size() x descriptor_size()) with a vectorised distance
   * loop over a dense copy of the elites' descriptors: about 1 us for k = 1 and 2.5 us for
   * k = 10 among 1024 elites in 2-D.
   *
   * @param descriptor descriptor_size() finite values (need not lie in the bounds).
   * @param k number of neighbours wanted.
   * @return cell indices.
   */
  [[nodiscard]] std::vector<std::size_t> nearest(std::span<const float> descriptor,
                                                 std::size_t k) const;

  /// Empties every cell (the storage is kept).
  void clear() noexcept {
    for (auto c : occupied_) {
      mask_[c] = 0;
      fitness_[c] = -std::numeric_limits<double>::infinity();
    }
    occupied_.clear();
  }

  /**
   * @brief Writes the archive in miqd's binary archive format.
   *
   * One `archive` record (miqd/io/record.hpp: name, version, length, CRC-32) whose
   * payload is, little-endian: the tessellation kind, the solution size, the tessellation's
   * parameters (CVT centroids included), then the number of elites and each elite (cell,
   * fitness, descriptor, solution) in occupied_cells() order.
   *
   * @param os the output stream (binary mode).
   * @throws miqd::FormatError when the stream fails.
   */
  void write(std::ostream& os) const;

  /**
   * @brief Reads an archive written by write().
   * @param is the input stream (binary mode).
   * @param max_bytes the most memory the archive's cells may take (descriptors and
   *        solutions of every cell, allocated before the elites are read); a record that
   *        claims more is refused before anything is allocated. Unlimited by default: a
   *        valid record of a run's archive always fits the machine that ran it.
   * @return the archive.
   * @throws miqd::FormatError on a wrong magic, version or kind, a truncated stream, a
   *         checksum mismatch, inconsistent contents or more than `max_bytes` of cells.
   */
  [[nodiscard]] static BasicArchive read(std::istream& is,
                                         std::uint64_t max_bytes = std::numeric_limits<std::uint64_t>::max());

  /**
   * @brief Replaces this archive's contents with an archive read from `is`; on any error the
   * archive is left unchanged.
   * @param is the input stream (binary mode).
   * @throws miqd::FormatError as read(); miqd::DimensionError when the stored archive has a
   *         different tessellation, descriptor size or solution size.
   */
  void load(std::istream& is) {
    BasicArchive loaded = read(is);
    if (loaded.solution_size_ != solution_size_ || loaded.dims_ != dims_ ||
        loaded.capacity() != capacity() || !(loaded.tess_ == tess_)) {
      throw DimensionError("archive load: the stored archive has " +
                           std::to_string(loaded.capacity()) + " cells, descriptor size " +
                           std::to_string(loaded.dims_) + ", solution size " +
                           std::to_string(loaded.solution_size_) + " (or other bounds); this one has " +
                           std::to_string(capacity()) + ", " + std::to_string(dims_) + ", " +
                           std::to_string(solution_size_));
    }
    *this = std::move(loaded);
  }

 private:
  static constexpr std::uint32_t kNoWinner = std::numeric_limits<std::uint32_t>::max();

  // Both add()s: with cells_out and occupant_out (both or neither), the per-candidate report.
  InsertCounts add_batch(std::span<const float> solutions, std::span<const double> fitness,
                         std::span<const float> descriptors, std::span<InsertStatus> status, std::size_t* cells_out,
                         double* occupant_out);

  static void detail_check(const char* what, std::size_t got, std::size_t expected) {
    miqd::detail::check_size(what, got, expected);
  }
  void check_cell(std::size_t cell) const {
    if (cell >= fitness_.size()) {
      throw DimensionError("archive: cell index " + std::to_string(cell) +
                           " is out of range [0, " + std::to_string(fitness_.size()) + ")");
    }
  }
  // Marks `cell` occupied and writes its fitness and descriptor (both copies).
  void set_elite(std::size_t cell, double f, const float* desc) noexcept {
    if (mask_[cell] == 0) {
      mask_[cell] = 1;
      slot_[cell] = static_cast<std::uint32_t>(occupied_.size());
      occupied_.push_back(cell);  // never reallocates: reserved to capacity()
    }
    fitness_[cell] = f;
    std::memcpy(descriptors_.data() + cell * dims_, desc, dims_ * sizeof(float));
    const std::size_t cap = fitness_.size();
    for (std::size_t k = 0; k < dims_; ++k) dense_[k * cap + slot_[cell]] = desc[k];
  }
  void store(std::size_t cell, double f, const float* desc, const float* sol) noexcept {
    set_elite(cell, f, desc);
    std::memcpy(solutions_.data() + cell * solution_size_, sol, solution_size_ * sizeof(float));
  }

  T tess_;
  std::size_t dims_ = 0;
  std::size_t solution_size_ = 0;
  std::vector<double> fitness_;           // per cell; -inf when empty
  std::vector<float> descriptors_;        // capacity x dims
  std::vector<float> solutions_;          // capacity x solution_size
  std::vector<std::uint8_t> mask_;        // 1 when occupied
  std::vector<std::size_t> occupied_;     // occupied cells, first-fill order
  std::vector<std::uint32_t> slot_;       // position of an occupied cell in occupied_
  // The elites' descriptors again, dimension-major in occupied_ order (dims x capacity),
  // so that nearest() runs a contiguous, vectorised distance loop.
  std::vector<float> dense_;
  // Scratch of add(): the batch winner per cell (kNoWinner between calls), the cells that
  // got a winner, and each candidate's cell.
  std::vector<std::uint32_t> winner_;
  std::vector<std::size_t> touched_;
  std::vector<std::size_t> cells_;
};

// ---------------------------------------------------------------------------------------
// Implementation
// ---------------------------------------------------------------------------------------

template <Tessellation T>
InsertCounts BasicArchive<T>::add_batch(std::span<const float> solutions, std::span<const double> fitness,
                                        std::span<const float> descriptors, std::span<InsertStatus> status,
                                        std::size_t* cells_out, double* occupant_out) {
  const std::size_t batch = fitness.size();
  if (solution_size_ == 0) {
    throw Error("archive add: the archive has no solution size (one built without it is sized by the QdLoop it "
                "is given to; otherwise pass the solution size to its constructor)");
  }
  detail_check("archive add: solutions (batch x solution_size)", solutions.size(),
               batch * solution_size_);
  detail_check("archive add: descriptors (batch x descriptor_size)", descriptors.size(),
               batch * dims_);
  detail_check("archive add: status (batch)", status.size(), batch);
  if (batch >= kNoWinner) throw DimensionError("archive add: batch too large for one call");
  // Validate everything first so that an error leaves the archive untouched.
  for (std::size_t i = 0; i < batch; ++i) {
    if (!std::isfinite(fitness[i])) {
      throw NumericError("archive add: fitness of candidate " + std::to_string(i) + " is " +
                         std::to_string(fitness[i]));
    }
    for (std::size_t k = 0; k < dims_; ++k) {
      if (!std::isfinite(descriptors[i * dims_ + k])) {
        throw NumericError("archive add: descriptor component " + std::to_string(k) +
                           " of candidate " + std::to_string(i) + " is not finite");
      }
    }
  }
  cells_.resize(batch);
  for (std::size_t i = 0; i < batch; ++i) {
    cells_[i] = tess_.cell_of(descriptors.subspan(i * dims_, dims_));
  }
  // Pass 1: per cell, the best candidate of the batch that beats the occupant. Strict '>'
  // everywhere: ties keep the occupant, and among candidates the earliest.
  InsertCounts counts;
  touched_.clear();
  for (std::size_t i = 0; i < batch; ++i) {
    status[i] = InsertStatus::rejected;
    const std::size_t c = cells_[i];
    const std::uint32_t w = winner_[c];
    if (occupant_out != nullptr) {  // read before pass 2 stores anything: the elite before the call
      occupant_out[i] = mask_[c] != 0 ? fitness_[c] : -std::numeric_limits<double>::infinity();
      cells_out[i] = c;
    }
    if (w == kNoWinner) {
      if (mask_[c] != 0 && !(fitness[i] > fitness_[c])) continue;
      winner_[c] = static_cast<std::uint32_t>(i);
      touched_.push_back(c);
    } else if (fitness[i] > fitness[w]) {
      winner_[c] = static_cast<std::uint32_t>(i);
    }
  }
  // Pass 2: copy each winner once.
  for (const std::size_t c : touched_) {
    const std::uint32_t i = winner_[c];
    winner_[c] = kNoWinner;
    if (mask_[c] != 0) {
      status[i] = InsertStatus::improved;
      ++counts.improved;
    } else {
      status[i] = InsertStatus::added;
      ++counts.added;
    }
    store(c, fitness[i], descriptors.data() + std::size_t{i} * dims_,
          solutions.data() + std::size_t{i} * solution_size_);
  }
  counts.rejected = batch - counts.added - counts.improved;
  return counts;
}

template <Tessellation T>
std::vector<std::size_t> BasicArchive<T>::nearest(std::span<const float> descriptor,
                                                  std::size_t k) const {
  detail_check("archive nearest: descriptor", descriptor.size(), dims_);
  for (std::size_t j = 0; j < dims_; ++j) {
    if (!std::isfinite(descriptor[j])) {
      throw NumericError("archive nearest: descriptor component " + std::to_string(j) +
                         " is not finite");
    }
  }
  const std::size_t n = occupied_.size();
  k = std::min(k, n);
  if (k == 0) return {};
  // Pass 1, vectorised: squared distances of all elites, in slot order.
  std::vector<double> d2(n, 0.0);
  const std::size_t cap = fitness_.size();
  for (std::size_t j = 0; j < dims_; ++j) {
    const float* col = dense_.data() + j * cap;
    const double q = descriptor[j];
    for (std::size_t s = 0; s < n; ++s) {
      const double diff = static_cast<double>(col[s]) - q;
      d2[s] += diff * diff;
    }
  }
  // Pass 2: the k smallest (distance, cell) pairs with a max-heap; after the first k
  // elites the heap changes only about k log(n / k) times, so the loop is mostly compares.
  std::vector<std::pair<double, std::size_t>> heap;
  heap.reserve(k);
  for (std::size_t s = 0; s < k; ++s) heap.emplace_back(d2[s], occupied_[s]);
  std::make_heap(heap.begin(), heap.end());
  for (std::size_t s = k; s < n; ++s) {
    if (d2[s] > heap.front().first) continue;
    const std::pair<double, std::size_t> item{d2[s], occupied_[s]};
    if (item < heap.front()) {
      std::pop_heap(heap.begin(), heap.end());
      heap.back() = item;
      std::push_heap(heap.begin(), heap.end());
    }
  }
  std::sort_heap(heap.begin(), heap.end());
  std::vector<std::size_t> out(heap.size());
  for (std::size_t i = 0; i < heap.size(); ++i) out[i] = heap[i].second;
  return out;
}

template <Tessellation T>
void BasicArchive<T>::write(std::ostream& os) const {
  io::BinaryWriter head;
  head.put(static_cast<std::uint32_t>(T::kind_tag));
  head.put<std::uint64_t>(solution_size_);
  tess_.write(head);
  head.put<std::uint64_t>(occupied_.size());
  if constexpr (io::detail::stored_as_is<std::uint64_t> && io::detail::stored_as_is<double> &&
                io::detail::stored_as_is<float>) {
    // The elites are written straight from the archive's arrays: a checkpoint makes no
    // copy of the solutions (tens of megabytes for a full archive of teams).
    const std::vector<std::uint64_t> cells(occupied_.begin(), occupied_.end());
    auto bytes = [](const auto* first, std::size_t count) {
      return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(first), count * sizeof(*first));
    };
    std::vector<std::span<const std::uint8_t>> pieces;
    pieces.reserve(1 + 4 * cells.size());
    pieces.push_back(head.bytes());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const std::size_t c = occupied_[i];
      pieces.push_back(bytes(&cells[i], 1));
      pieces.push_back(bytes(&fitness_[c], 1));
      pieces.push_back(bytes(descriptors_.data() + c * dims_, dims_));
      pieces.push_back(bytes(solutions_.data() + c * solution_size_, solution_size_));
    }
    io::write_record(os, "archive", format_version, pieces);
  } else {
    io::RecordWriter w("archive", format_version);
    w.put_bytes(head.bytes());
    for (const std::size_t c : occupied_) {
      w.put<std::uint64_t>(c);
      w.put(fitness_[c]);
      w.put_array(descriptor(c));
      w.put_array(solution(c));
    }
    w.write(os);
  }
}

template <Tessellation T>
BasicArchive<T> BasicArchive<T>::read(std::istream& is, std::uint64_t max_bytes) {
  io::RecordReader r = io::read_record(is, "archive", format_version);
  const auto kind = r.get<std::uint32_t>();
  if (kind != T::kind_tag) {
    throw r.error("tessellation kind " + std::to_string(kind) + " does not match the requested kind " +
                  std::to_string(T::kind_tag));
  }
  const std::size_t solution_size = r.get_size("solution size", std::uint64_t{1} << 32);
  T tess = T::read(r);
  // Divisions, not products: a corrupt size must not overflow the check.
  const std::uint64_t per_cell = (std::uint64_t{solution_size} + tess.dims()) * sizeof(float) + sizeof(double);
  if (tess.num_cells() > max_bytes / per_cell)
    throw r.error(std::to_string(tess.num_cells()) + " cells of " + std::to_string(per_cell) +
                  " bytes exceed the limit of " + std::to_string(max_bytes) + " bytes");
  BasicArchive out = [&] {
    try {
      return BasicArchive(std::move(tess), solution_size);
    } catch (const ConfigError& e) {
      throw r.error(e.what());
    }
  }();
  const std::size_t n = r.get_size("number of elites", out.capacity());
  std::vector<float> desc(out.dims_);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = r.get_size("cell index", out.capacity() - 1);
    if (out.mask_[c] != 0) throw r.error("cell " + std::to_string(c) + " stored twice");
    const auto f = r.get<double>();
    r.get_array(std::span<float>(desc));
    float* sol = out.solutions_.data() + c * out.solution_size_;
    r.get_array(std::span<float>(sol, out.solution_size_));
    if (!std::isfinite(f)) throw r.error("non-finite fitness stored for cell " + std::to_string(c));
    out.set_elite(c, f, desc.data());
  }
  r.expect_end();
  return out;
}

}  // namespace miqd::archive
