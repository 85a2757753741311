// SPDX-License-Identifier: MIT
/**
 * @file
 * @brief rl::ReplayBuffer: a ring of transitions (structure of arrays) with per-step fragment
 * descriptors and per-episode descriptors, uniform batch sampling and checkpoints.
 */
#pragma once

#include <algorithm>
#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/record.hpp>

namespace miqd::rl {

/**
 * @brief The sizes of one stored transition; fixed when a ReplayBuffer is built.
 *
 * Any size may be 0 except `action_size` (e.g. `fragment_descriptor_size = 0` for
 * PGA-ME, which conditions on nothing; `episode_descriptor_size = 0` when no method reads
 * it). Observations and actions are the agents' vectors concatenated in agent order.
 */
struct ReplayBufferLayout {
  std::size_t state_size = 0;                ///< global state s (centralised critic input)
  std::size_t observation_size = 0;          ///< all agents' local observations, concatenated
  std::size_t action_size = 0;               ///< joint action u, agents concatenated
  std::size_t feature_size = 0;              ///< per-step feature phi(s_t) (e.g. feet contacts)
  std::size_t fragment_descriptor_size = 0;  ///< fd_t (paper eqs. 6-7); 0 when unused
  std::size_t episode_descriptor_size = 0;   ///< episode descriptor (paper eq. 15); 0 when unused

  /**
   * @brief Scalars stored per transition:
   * 2 S + 2 O + A + F + FD + ED + 2 (reward and done).
   */
  [[nodiscard]] constexpr std::size_t scalars_per_transition() const noexcept {
    return 2 * state_size + 2 * observation_size + action_size + feature_size +
           fragment_descriptor_size + episode_descriptor_size + 2;
  }

  /// Equal when every size is equal.
  friend bool operator==(const ReplayBufferLayout&, const ReplayBufferLayout&) = default;
};

/**
 * @brief A set of a transition's fields, for ReplayBuffer::sample to copy only those a
 * step reads (the PG step reads s and o, not the rest of a transition: on humanoid-9x8
 * 779 of 1581 floats per column). Combine with `|`.
 */
enum class Fields : std::uint32_t {
  states = 1u << 0,                ///< s
  observations = 1u << 1,          ///< o
  actions = 1u << 2,               ///< u
  rewards = 1u << 3,               ///< r
  next_states = 1u << 4,           ///< s'
  next_observations = 1u << 5,     ///< o'
  dones = 1u << 6,                 ///< terminal flags
  features = 1u << 7,              ///< phi(s_t)
  fragment_descriptors = 1u << 8,  ///< fd_t
  episode_descriptors = 1u << 9,   ///< episode descriptors
  all = (1u << 10) - 1,            ///< every field
};
/// The union of two sets of fields.
constexpr Fields operator|(Fields a, Fields b) noexcept {
  return static_cast<Fields>(static_cast<std::uint32_t>(a) | static_cast<std::uint32_t>(b));
}
/// Whether `set` holds field number `index` (ReplayBuffer's storage order).
constexpr bool holds_field(Fields set, std::size_t index) noexcept {
  return (static_cast<std::uint32_t>(set) >> index) & 1u;
}

/**
 * @brief A sampled mini-batch: one transition per column, `features x batch` matrices.
 *
 * Allocated once (by ReplayBuffer::sample on first use, or by resize()) and then reused, so
 * that a training loop of thousands of steps does not allocate. `rewards` and `dones` are
 * `1 x batch` so that they combine directly with a critic's `1 x batch` output.
 *
 * @tparam T scalar type (float by default).
 */
template <class T = Scalar>
struct Batch {
  MatrixX<T> states;                ///< s, state_size x n
  MatrixX<T> observations;          ///< o (agents concatenated), observation_size x n
  MatrixX<T> actions;               ///< u (agents concatenated), action_size x n
  MatrixX<T> rewards;               ///< r, 1 x n
  MatrixX<T> next_states;           ///< s', state_size x n
  MatrixX<T> next_observations;     ///< o', observation_size x n
  MatrixX<T> dones;                 ///< 1 where s' is terminal (no bootstrapping), else 0; 1 x n
  MatrixX<T> features;              ///< phi(s_t), feature_size x n
  MatrixX<T> fragment_descriptors;  ///< fd_t, fragment_descriptor_size x n
  MatrixX<T> episode_descriptors;   ///< the episode's descriptor, episode_descriptor_size x n
  std::vector<std::size_t> slots;   ///< buffer slot of each column (for diagnostics and tests)

  /// Number of transitions (columns).
  [[nodiscard]] std::size_t size() const noexcept { return slots.size(); }

  /**
   * @brief Shapes every matrix for `n` transitions of `layout` (no-op when already so).
   * @param layout the buffer's layout.
   * @param n number of transitions.
   */
  void resize(const ReplayBufferLayout& layout, std::size_t n) {
    const auto c = static_cast<Eigen::Index>(n);
    auto shape = [c](MatrixX<T>& m, std::size_t rows) {
      if (m.rows() != static_cast<Eigen::Index>(rows) || m.cols() != c) {
        m.resize(static_cast<Eigen::Index>(rows), c);
      }
    };
    shape(states, layout.state_size);
    shape(observations, layout.observation_size);
    shape(actions, layout.action_size);
    shape(rewards, 1);
    shape(next_states, layout.state_size);
    shape(next_observations, layout.observation_size);
    shape(dones, 1);
    shape(features, layout.feature_size);
    shape(fragment_descriptors, layout.fragment_descriptor_size);
    shape(episode_descriptors, layout.episode_descriptor_size);
    slots.resize(n);
  }
};

/**
 * @brief Fixed-capacity ring of transitions stored as a structure of arrays.
 *
 * @code{.cpp}
 * miqd::rl::ReplayBufferLayout layout{.state_size = 17, .observation_size = 24,
 *                                     .action_size = 6, .feature_size = 2,
 *                                     .fragment_descriptor_size = 2};
 * miqd::rl::ReplayBuffer<> buffer(layout);          // capacity 1e6 transitions
 * buffer.add_episode(s, o, u, r, s1, o1, done, phi, fd, episode_descriptor);
 * miqd::rl::Batch<> batch;
 * buffer.sample(batch, 256, rng);                   // uniform, with replacement
 * @endcode
 *
 * Each field (s, o, u, r, s', o', done, phi, fd, episode descriptor) is one column-major
 * `field_size x capacity` matrix, and all fields share one ring index: transition `i` is
 * column `i` of every field. Copying a sampled transition into a Batch is therefore one
 * contiguous column copy per field. When the ring is full the oldest transition is
 * overwritten (PGA-ME's FIFO buffer; Nilsson & Cully, 2021, "Policy gradient assisted
 * MAP-Elites", GECCO).
 *
 * The per-step fragment descriptor fd_t (paper eqs. 6-7) and the episode descriptor
 * (paper eq. 15, repeated on every step of its episode) are stored so that MIQD and DCG-ME
 * (Faldor et al., 2023, "MAP-Elites with descriptor-conditioned gradients and archive
 * distillation into a single policy", GECCO) can condition a critic on them.
 *
 * **Memory.** With sizes S, O, A, F, FD, ED from the layout, a full buffer holds
 * `capacity * sizeof(T) * (2 S + 2 O + A + F + FD + ED + 2)` bytes
 * (ReplayBufferLayout::scalars_per_transition). Example: HalfCheetah 2x3 with
 * S = 17, O = 24, A = 6, F = FD = 2, ED = 0 is 98 floats = 392 bytes per transition,
 * 392 MB for 1e6 transitions. Storage grows geometrically up to the capacity as
 * transitions arrive, so a large capacity costs nothing until it is used.
 *
 * Thread safety: the const members (sample, gather, accessors) may run concurrently from
 * several threads, each with its own Rng and Batch; add_episode must not run concurrently
 * with anything else.
 *
 * @tparam T scalar type (float by default).
 */
template <class T = Scalar>
class ReplayBuffer {
 public:
  /// Scalar type of the stored data.
  using scalar_type = T;
  /// Default capacity in transitions (as in PGA-ME, DCG-ME and MATD3 on MaMuJoCo).
  static constexpr std::size_t default_capacity = 1'000'000;

  /**
   * @brief An empty buffer.
   * @param layout sizes of one transition; `action_size` must be positive.
   * @param capacity maximum number of transitions held (positive).
   * @throws ConfigError when `capacity` or `layout.action_size` is 0.
   */
  explicit ReplayBuffer(const ReplayBufferLayout& layout,
                        std::size_t capacity = default_capacity)
      : layout_(layout), capacity_(capacity) {
    if (capacity_ == 0) throw ConfigError("ReplayBuffer: capacity must be positive, got 0");
    if (layout_.action_size == 0) {
      throw ConfigError("ReplayBuffer: layout.action_size must be positive, got 0");
    }
    rows_ = {layout_.state_size,       layout_.observation_size, layout_.action_size, 1,
             layout_.state_size,       layout_.observation_size, 1,
             layout_.feature_size,     layout_.fragment_descriptor_size,
             layout_.episode_descriptor_size};
    for (std::size_t f = 0; f < kFields; ++f) {
      storage_[f].resize(static_cast<Eigen::Index>(rows_[f]), 0);
    }
  }

  /// The sizes of one transition.
  [[nodiscard]] const ReplayBufferLayout& layout() const noexcept { return layout_; }
  /// Maximum number of transitions held.
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// Number of transitions currently held (at most capacity()).
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  /// True when no transition is held.
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  /// Number of transitions ever added, including overwritten ones.
  [[nodiscard]] std::uint64_t total_added() const noexcept { return total_added_; }
  /// Slot the next transition will be written to.
  [[nodiscard]] std::size_t head() const noexcept { return head_; }
  /// Bytes one transition occupies (see the class documentation for the formula).
  [[nodiscard]] std::size_t bytes_per_transition() const noexcept {
    return sizeof(T) * layout_.scalars_per_transition();
  }

  /**
   * @brief Appends one episode of `n` steps (one step per column).
   *
   * @param states s_t, state_size x n.
   * @param observations o_t (agents concatenated), observation_size x n.
   * @param actions u_t (agents concatenated), action_size x n.
   * @param rewards r_t, n values (a row or a column).
   * @param next_states s_{t+1}, state_size x n.
   * @param next_observations o_{t+1}, observation_size x n.
   * @param dones n values: non-zero where s_{t+1} is a true terminal state. A time-limit
   *        truncation is not terminal and must be 0 here, so that the critic bootstraps.
   * @param features phi(s_t), feature_size x n.
   * @param fragment_descriptors fd_t, fragment_descriptor_size x n (any shape with no
   *        elements is accepted when that size is 0).
   * @param episode_descriptor the episode's descriptor, episode_descriptor_size values,
   *        stored with every step.
   *
   * If `n` exceeds the capacity only the last `capacity()` steps are kept.
   * @throws DimensionError naming the first argument whose shape does not match.
   */
  void add_episode(const Eigen::Ref<const MatrixX<T>>& states,
                   const Eigen::Ref<const MatrixX<T>>& observations,
                   const Eigen::Ref<const MatrixX<T>>& actions,
                   const Eigen::Ref<const MatrixX<T>>& rewards,
                   const Eigen::Ref<const MatrixX<T>>& next_states,
                   const Eigen::Ref<const MatrixX<T>>& next_observations,
                   const Eigen::Ref<const MatrixX<T>>& dones,
                   const Eigen::Ref<const MatrixX<T>>& features,
                   const Eigen::Ref<const MatrixX<T>>& fragment_descriptors,
                   const Eigen::Ref<const VectorX<T>>& episode_descriptor) {
    const auto n = static_cast<std::size_t>(actions.cols());
    check_matrix("states", states, layout_.state_size, n);
    check_matrix("observations", observations, layout_.observation_size, n);
    check_matrix("actions", actions, layout_.action_size, n);
    check_vector("rewards", rewards, n);
    check_matrix("next_states", next_states, layout_.state_size, n);
    check_matrix("next_observations", next_observations, layout_.observation_size, n);
    check_vector("dones", dones, n);
    check_matrix("features", features, layout_.feature_size, n);
    if (!(layout_.fragment_descriptor_size == 0 && fragment_descriptors.size() == 0)) {
      check_matrix("fragment_descriptors", fragment_descriptors,
                   layout_.fragment_descriptor_size, n);
    }
    detail_check("episode_descriptor", static_cast<std::size_t>(episode_descriptor.size()),
                 layout_.episode_descriptor_size);
    if (n == 0) return;

    // Steps older than the capacity would be overwritten within this call: skip them.
    const std::size_t first = n > capacity_ ? n - capacity_ : 0;
    reserve(std::min(capacity_, size_ + (n - first)));
    for (std::size_t t = first; t < n; ++t) {
      const auto c = static_cast<Eigen::Index>(head_);
      const auto tt = static_cast<Eigen::Index>(t);
      storage_[kState].col(c) = states.col(tt);
      storage_[kObs].col(c) = observations.col(tt);
      storage_[kAction].col(c) = actions.col(tt);
      storage_[kReward](0, c) = element(rewards, tt);
      storage_[kNextState].col(c) = next_states.col(tt);
      storage_[kNextObs].col(c) = next_observations.col(tt);
      storage_[kDone](0, c) = element(dones, tt) != T(0) ? T(1) : T(0);
      storage_[kFeature].col(c) = features.col(tt);
      if (layout_.fragment_descriptor_size > 0) {
        storage_[kFragment].col(c) = fragment_descriptors.col(tt);
      }
      storage_[kEpisode].col(c) = episode_descriptor;
      head_ = (head_ + 1) % capacity_;
      size_ = std::min(size_ + 1, capacity_);
    }
    total_added_ += n;
  }

  /**
   * @brief Appends one episode recorded by a rollout (env::Transitions).
   *
   * Accepts any type shaped like env::Transitions: sizes `steps, state_size,
   * observation_size, action_size, feature_size` and contiguous float arrays `states,
   * observations, actions, rewards, next_states, next_observations, dones, features`, each
   * column-major with one step per column. The arrays are viewed in place, not copied twice.
   *
   * @tparam Tr the transitions type.
   * @param tr the episode's transitions.
   * @param fragment_descriptors fd_t per step, fragment_descriptor_size x steps (empty when
   *        that size is 0).
   * @param episode_descriptor the episode's descriptor, episode_descriptor_size values.
   * @throws DimensionError when a size disagrees with the layout or an array with its size.
   */
  template <class Tr>
    requires requires(const Tr& tr) {
      { tr.steps } -> std::convertible_to<std::size_t>;
      { tr.state_size } -> std::convertible_to<std::size_t>;
      { tr.observation_size } -> std::convertible_to<std::size_t>;
      { tr.action_size } -> std::convertible_to<std::size_t>;
      { tr.feature_size } -> std::convertible_to<std::size_t>;
      { tr.states.data() } -> std::convertible_to<const T*>;
      { tr.observations.data() } -> std::convertible_to<const T*>;
      { tr.actions.data() } -> std::convertible_to<const T*>;
      { tr.rewards.data() } -> std::convertible_to<const T*>;
      { tr.next_states.data() } -> std::convertible_to<const T*>;
      { tr.next_observations.data() } -> std::convertible_to<const T*>;
      { tr.dones.data() } -> std::convertible_to<const T*>;
      { tr.features.data() } -> std::convertible_to<const T*>;
    }
  void add_episode(const Tr& tr, const Eigen::Ref<const MatrixX<T>>& fragment_descriptors,
                   const Eigen::Ref<const VectorX<T>>& episode_descriptor) {
    const std::size_t n = tr.steps;
    auto view_of = [n](const auto& a, std::size_t rows, const char* what) {
      if (static_cast<std::size_t>(a.size()) != rows * n) {
        throw DimensionError(std::string("ReplayBuffer::add_episode: transitions.") + what +
                             " holds " + std::to_string(a.size()) + " values, expected " +
                             std::to_string(rows) + " x " + std::to_string(n));
      }
      return ConstMatrixMap<T>(a.data(), static_cast<Eigen::Index>(rows),
                               static_cast<Eigen::Index>(n));
    };
    add_episode(view_of(tr.states, tr.state_size, "states"),
                view_of(tr.observations, tr.observation_size, "observations"),
                view_of(tr.actions, tr.action_size, "actions"),
                view_of(tr.rewards, 1, "rewards"),
                view_of(tr.next_states, tr.state_size, "next_states"),
                view_of(tr.next_observations, tr.observation_size, "next_observations"),
                view_of(tr.dones, 1, "dones"), view_of(tr.features, tr.feature_size, "features"),
                fragment_descriptors, episode_descriptor);
  }

  /**
   * @brief Fills `out` with `n` transitions drawn uniformly with replacement.
   *
   * Allocates only when `out` does not yet have the shape for `n` transitions.
   * @param out the batch to fill (reshaped if needed).
   * @param n number of transitions.
   * @param rng the stream that picks the slots; the only source of randomness.
   * @throws ConfigError when the buffer is empty.
   */
  void sample(Batch<T>& out, std::size_t n, Rng& rng) const { sample(out, n, rng, Fields::all); }

  /**
   * @brief Samples as sample(out, n, rng) does (the same slots for the same stream), and
   * copies only the given fields; the others of `out` keep whatever they held.
   * @param out the batch to fill. @param n number of transitions. @param rng picks the slots.
   * @param fields the fields copied.
   * @throws ConfigError when the buffer is empty.
   */
  void sample(Batch<T>& out, std::size_t n, Rng& rng, Fields fields) const {
    if (size_ == 0) throw ConfigError("ReplayBuffer::sample: the buffer is empty");
    out.resize(layout_, n);
    for (std::size_t j = 0; j < n; ++j) {
      out.slots[j] = static_cast<std::size_t>(rng.uniform_int(size_));
    }
    fill(out, fields);
  }

  /**
   * @brief Fills `out` with the transitions at the given slots (in order).
   * @param slots slot indices, each below size().
   * @param out the batch to fill.
   * @throws DimensionError when a slot is not below size().
   */
  void gather(const std::vector<std::size_t>& slots, Batch<T>& out) const {
    for (auto s : slots) {
      if (s >= size_) {
        throw DimensionError("ReplayBuffer::gather: slot " + std::to_string(s) +
                             " is not below size " + std::to_string(size_));
      }
    }
    out.resize(layout_, slots.size());
    std::copy(slots.begin(), slots.end(), out.slots.begin());
    fill(out);
  }

  // Read-only views of the stored fields, one slot per column (slot order, not age).

  /// Global states s, one slot per column (slot order, not age).
  [[nodiscard]] auto states() const { return view(kState); }
  /// Observations o.
  [[nodiscard]] auto observations() const { return view(kObs); }
  /// Joint actions u.
  [[nodiscard]] auto actions() const { return view(kAction); }
  /// Rewards r (1 x size).
  [[nodiscard]] auto rewards() const { return view(kReward); }
  /// Next states s'.
  [[nodiscard]] auto next_states() const { return view(kNextState); }
  /// Next observations o'.
  [[nodiscard]] auto next_observations() const { return view(kNextObs); }
  /// Terminal flags (1 x size, values 0 or 1).
  [[nodiscard]] auto dones() const { return view(kDone); }
  /// Features phi(s_t).
  [[nodiscard]] auto features() const { return view(kFeature); }
  /// Fragment descriptors fd_t.
  [[nodiscard]] auto fragment_descriptors() const { return view(kFragment); }
  /// Episode descriptors.
  [[nodiscard]] auto episode_descriptors() const { return view(kEpisode); }

  /// Removes every transition (keeps the allocated storage).
  void clear() noexcept {
    size_ = 0;
    head_ = 0;
  }

  /**
   * @brief Writes the buffer as one `rl.replay_buffer` record (see miqd/io/record.hpp):
   * scalar width, layout, capacity, ring position, then the stored rows of each field.
   * @param os the stream to write to.
   * @throws FormatError when the stream fails.
   */
  void save(std::ostream& os) const {
    io::BinaryWriter header;
    header.put<std::uint64_t>(sizeof(T));
    for (auto r : layout_array(layout_)) header.put<std::uint64_t>(r);
    header.put<std::uint64_t>(capacity_);
    header.put<std::uint64_t>(size_);
    header.put<std::uint64_t>(head_);
    header.put<std::uint64_t>(total_added_);
    if constexpr (io::detail::stored_as_is<T>) {
      // The fields' first size_ columns are contiguous in their storage: the record is
      // written from them, without a copy of the buffer (which can be gigabytes).
      std::array<std::span<const std::uint8_t>, 1 + kFields> pieces{};
      pieces[0] = header.bytes();
      for (std::size_t f = 0; f < kFields; ++f) {
        pieces[1 + f] = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(storage_[f].data()),
                                                      rows_[f] * size_ * sizeof(T));
      }
      io::write_record(os, kRecord, kVersion, pieces);
    } else {
      io::RecordWriter w(kRecord, kVersion);
      w.put_bytes(header.bytes());
      for (std::size_t f = 0; f < kFields; ++f) w.put_array(std::span<const T>(storage_[f].data(), rows_[f] * size_));
      w.write(os);
    }
  }

  /**
   * @brief Reads a buffer written by save().
   * @param is the stream to read from.
   * @return the buffer, with the saved layout, capacity, contents and ring position.
   * @throws FormatError naming the record on a wrong header, truncated data, an
   *         inconsistent ring or a checksum mismatch.
   */
  [[nodiscard]] static ReplayBuffer load(std::istream& is) {
    if constexpr (io::detail::stored_as_is<T>) {
      if (is.tellg() != std::streampos(-1)) return load_in_place(is);
    }
    // A stream that cannot tell its position (a pipe): the record is read whole, in
    // bounded chunks, and then copied into the storage.
    io::RecordReader r = io::read_record(is, kRecord, kVersion);
    ReplayBuffer buf = from_header(r, r.remaining() - std::min<std::size_t>(r.remaining(), 11 * sizeof(std::uint64_t)));
    for (std::size_t f = 0; f < kFields; ++f) {
      r.get_array(std::span<T>(buf.storage_[f].data(), buf.rows_[f] * buf.size_));
    }
    r.expect_end();
    return buf;
  }

 private:
  static constexpr const char* kRecord = "rl.replay_buffer";

  // load() from a seekable stream on a host whose bytes are the stored ones: the header,
  // then each field's columns read straight into the storage with the CRC-32 computed as
  // they arrive, so the record is never copied in memory. The stream must hold the
  // payload the header announces before any of it is allocated (a corrupt length cannot
  // make the reader allocate more than the file has).
  static ReplayBuffer load_in_place(std::istream& is) {
    io::detail::StreamSource src(is);
    std::vector<std::uint8_t> frame, head;
    const std::size_t n = io::detail::read_record_header(src, kRecord, kVersion, frame);
    const std::size_t header_bytes = std::min<std::size_t>(n, 11 * sizeof(std::uint64_t));
    if (const std::size_t got = src.read(head, header_bytes); got != header_bytes) {
      throw io::detail::record_truncated(kRecord, n, got);
    }
    const std::streampos at = is.tellg();
    is.seekg(0, std::ios::end);
    const std::streamoff left = is.tellg() - at;
    is.seekg(at);
    if (!is || left < 0 || static_cast<std::uint64_t>(left) < n - header_bytes) {
      throw io::detail::record_truncated(kRecord, n, header_bytes + static_cast<std::size_t>(std::max<std::streamoff>(left, 0)));
    }
    io::BinaryReader r(head, "record '" + std::string(kRecord) + "'");
    ReplayBuffer buf = from_header(r, n - header_bytes);
    std::uint32_t crc = io::crc32(head, io::crc32(frame));
    std::size_t done = header_bytes;
    for (std::size_t f = 0; f < kFields; ++f) {
      const std::size_t bytes = buf.rows_[f] * buf.size_ * sizeof(T);
      char* data = reinterpret_cast<char*>(buf.storage_[f].data());
      is.read(data, static_cast<std::streamsize>(bytes));
      const auto got = static_cast<std::size_t>(is.gcount());
      if (got != bytes) throw io::detail::record_truncated(kRecord, n, done + got);
      crc = io::crc32(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(data), bytes), crc);
      done += bytes;
    }
    io::detail::check_record_crc(src, kRecord, crc);
    return buf;
  }

  // The buffer a record's header describes, with room for its transitions (not yet read),
  // after checking the header and that `payload_left` bytes are exactly those transitions.
  static ReplayBuffer from_header(io::BinaryReader& r, std::size_t payload_left) {
    if (const auto s = r.get<std::uint64_t>(); s != sizeof(T)) {
      throw r.error("scalar size " + std::to_string(s) + " does not match this buffer type's " +
                    std::to_string(sizeof(T)));
    }
    std::array<std::uint64_t, 6> sizes{};
    for (auto& s : sizes) s = r.get<std::uint64_t>();
    const ReplayBufferLayout layout{sizes[0], sizes[1], sizes[2], sizes[3], sizes[4], sizes[5]};
    const auto capacity = r.get<std::uint64_t>();
    const auto size = r.get<std::uint64_t>();
    const auto head = r.get<std::uint64_t>();
    const auto total = r.get<std::uint64_t>();
    if (layout.action_size == 0 || capacity == 0 || size > capacity || head >= capacity ||
        (size < capacity && head != size) || total < size) {
      throw r.error("inconsistent header (capacity " + std::to_string(capacity) + ", size " +
                    std::to_string(size) + ", head " + std::to_string(head) + ")");
    }
    ReplayBuffer buf(layout, static_cast<std::size_t>(capacity));  // allocates no slot yet
    // The stored rows must be exactly what is left, checked before the slots are allocated.
    std::uint64_t per_slot = 0;
    for (auto rows : buf.rows_) per_slot += rows;
    if (size > payload_left / (per_slot * sizeof(T)) || size * per_slot * sizeof(T) != payload_left) {
      throw r.error(std::to_string(size) + " transitions of " + std::to_string(per_slot) +
                    " values do not match the " + std::to_string(payload_left) + " bytes stored");
    }
    buf.reserve(static_cast<std::size_t>(size));
    buf.size_ = static_cast<std::size_t>(size);
    buf.head_ = static_cast<std::size_t>(head);
    buf.total_added_ = total;
    return buf;
  }

  enum Field : std::size_t {
    kState, kObs, kAction, kReward, kNextState, kNextObs, kDone, kFeature, kFragment,
    kEpisode, kFields
  };
  static_assert(static_cast<std::uint32_t>(Fields::all) == (1u << kFields) - 1,
                "rl::Fields has one bit per stored field, in storage order");
  static constexpr std::uint64_t kVersion = 1;

  static std::array<std::uint64_t, 6> layout_array(const ReplayBufferLayout& l) {
    return {l.state_size,   l.observation_size,          l.action_size,
            l.feature_size, l.fragment_descriptor_size, l.episode_descriptor_size};
  }

  // Grows every field to hold at least `n` slots: geometric growth so that a 1e6-capacity
  // buffer is not allocated up front. Growth happens only before the ring first wraps, when
  // the filled slots are exactly [0, size), so conservativeResize keeps them in place.
  void reserve(std::size_t n) {
    if (n <= allocated_) return;
    const std::size_t want = std::min(capacity_, std::max({n, 2 * allocated_, std::size_t{1024}}));
    for (std::size_t f = 0; f < kFields; ++f) {
      storage_[f].conservativeResize(Eigen::NoChange, static_cast<Eigen::Index>(want));
    }
    allocated_ = want;
  }

  auto view(Field f) const { return storage_[f].leftCols(static_cast<Eigen::Index>(size_)); }

  void fill(Batch<T>& out, Fields fields = Fields::all) const {
    std::array<MatrixX<T>*, kFields> dst{&out.states,       &out.observations,
                                         &out.actions,      &out.rewards,
                                         &out.next_states,  &out.next_observations,
                                         &out.dones,        &out.features,
                                         &out.fragment_descriptors, &out.episode_descriptors};
    // The slots are random, so in a full buffer (hundreds of MB) nearly every column is a
    // cache miss. Each field's column of the slot `ahead` places on is requested before
    // the current one is copied, so that the misses overlap instead of following one
    // another; the copies are plain copies of `rows` values (a column of a column-major
    // field is contiguous). In a full buffer of 1e6 transitions a batch draw takes less
    // than half the time of column-by-column copies without the requests (bench_replay).
    constexpr std::size_t ahead = 16;
    constexpr std::size_t line = 64 / sizeof(T);  // values per cache line
    const std::size_t n = out.slots.size();
    for (std::size_t f = 0; f < kFields; ++f) {
      if (rows_[f] == 0 || !holds_field(fields, f)) continue;
      const std::size_t rows = rows_[f];
      const T* from = storage_[f].data();
      T* to = dst[f]->data();
      for (std::size_t j = 0; j < n; ++j) {
        if (j + ahead < n) {
          const T* next = from + out.slots[j + ahead] * rows;
          for (std::size_t r = 0; r < rows; r += line) prefetch(next + r);
        }
        std::copy_n(from + out.slots[j] * rows, rows, to + j * rows);
      }
    }
  }

  // A hint to start loading the cache line at p (no effect on the result).
  static void prefetch(const T* p) noexcept {
#if defined(__GNUC__) || defined(__clang__)
    __builtin_prefetch(p);
#else
    (void)p;
#endif
  }

  static T element(const Eigen::Ref<const MatrixX<T>>& v, Eigen::Index i) {
    return v.rows() == 1 ? v(0, i) : v(i, 0);
  }

  static void detail_check(const char* what, std::size_t got, std::size_t expected) {
    if (got != expected) {
      throw DimensionError(std::string("ReplayBuffer::add_episode: ") + what + " has size " +
                           std::to_string(got) + ", expected " + std::to_string(expected));
    }
  }
  static void check_matrix(const char* what, const Eigen::Ref<const MatrixX<T>>& m,
                           std::size_t rows, std::size_t cols) {
    if (static_cast<std::size_t>(m.rows()) != rows || static_cast<std::size_t>(m.cols()) != cols) {
      throw DimensionError(std::string("ReplayBuffer::add_episode: ") + what + " is " +
                           std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                           ", expected " + std::to_string(rows) + "x" + std::to_string(cols));
    }
  }
  static void check_vector(const char* what, const Eigen::Ref<const MatrixX<T>>& m,
                           std::size_t n) {
    if ((m.rows() != 1 && m.cols() != 1) || static_cast<std::size_t>(m.size()) != n) {
      throw DimensionError(std::string("ReplayBuffer::add_episode: ") + what + " is " +
                           std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                           ", expected " + std::to_string(n) + " values (one per step)");
    }
  }

  ReplayBufferLayout layout_;
  std::size_t capacity_;
  std::array<std::size_t, kFields> rows_{};
  std::array<MatrixX<T>, kFields> storage_;
  std::size_t allocated_ = 0;
  std::size_t size_ = 0;
  std::size_t head_ = 0;
  std::uint64_t total_added_ = 0;
};

}  // namespace miqd::rl
