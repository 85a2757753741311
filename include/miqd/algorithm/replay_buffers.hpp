/**
 * @file
 * @brief algorithm::ReplayBuffers: one replay buffer per layout, shared by the emitters of
 * one loop that store the same transitions.
 */
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include <miqd/rl/replay_buffer.hpp>

namespace miqd::algorithm {

/**
 * @brief One emitter's hold on a replay buffer: the buffer, and whether this emitter is the
 * one that writes it.
 *
 * Every gradient emitter adds every valid episode of a batch to its buffer, so two emitters
 * of one loop on the same environment would store the same transitions twice (QD-PG's
 * quality and diversity emitters: two copies of up to 1e6 transitions). Sharing one buffer
 * keeps one copy; exactly one holder (the writer) adds the episodes and checkpoints the
 * buffer, the others (readers) only sample it.
 */
class ReplayBufferShare {
 public:
  ReplayBufferShare() = default;

  /// A buffer of this emitter's own (no loop to share with): it writes it.
  ReplayBufferShare(const rl::ReplayBufferLayout& layout, std::size_t capacity)
      : entry_(std::make_shared<Entry>(Entry{rl::ReplayBuffer<float>(layout, capacity), 0})), ticket_(0) {}

  /// Whether a buffer is held.
  explicit operator bool() const noexcept { return entry_ != nullptr; }
  /// The buffer (shared with the other holders).
  [[nodiscard]] rl::ReplayBuffer<float>& buffer() const noexcept { return entry_->buffer; }
  /// Whether this holder adds the episodes and checkpoints the buffer.
  [[nodiscard]] bool writes() const noexcept { return entry_->writer == ticket_; }
  /// The references to this buffer: its holders, and the ReplayBuffers that handed it out
  /// (one more) while that registry lives.
  [[nodiscard]] long holders() const noexcept { return entry_.use_count(); }

 private:
  friend class ReplayBuffers;
  struct Entry {
    rl::ReplayBuffer<float> buffer;
    std::size_t writer;  // the ticket of the holder that writes
  };
  ReplayBufferShare(std::shared_ptr<Entry> entry, std::size_t ticket)
      : entry_(std::move(entry)), ticket_(ticket) {}

  std::shared_ptr<Entry> entry_;
  std::size_t ticket_ = 0;
};

/**
 * @brief The replay buffers of one loop (QdLoop owns one and hands it to its emitters'
 * setup() through Context::replay_buffers).
 *
 * acquire() shares a buffer between emitters whose transitions are the same: the same
 * global state, observation, action and feature sizes and the same capacity. An emitter
 * that stores nothing beyond the environment's fields (no fragment and no episode
 * descriptors: PGA-ME's and QD-PG's quality emitter) reads a buffer that also stores
 * descriptors; so the buffer takes the widest such layout, and its writer is the emitter
 * that records the descriptors (QD-PG's diversity emitter, which stores fd_t). Two emitters
 * that both record descriptors keep buffers of their own, since each computes its own.
 *
 * Sharing changes nothing in what an emitter samples: all emitters add the same episodes in
 * the same order, and a batch of a wider layout has the same columns in the fields the
 * reader uses.
 */
class ReplayBuffers {
 public:
  /**
   * @brief A buffer for an emitter that stores `layout`'s transitions, shared where
   * possible (see the class). Call during setup, while the buffers are empty.
   * @param layout the fields this emitter needs. @param capacity its capacity in transitions.
   * @throws Error when a buffer that would be widened already holds transitions.
   */
  ReplayBufferShare acquire(const rl::ReplayBufferLayout& layout, std::size_t capacity) {
    const std::size_t ticket = next_ticket_++;
    for (auto& entry : entries_) {
      const rl::ReplayBufferLayout& held = entry->buffer.layout();
      if (!same_transitions(held, layout) || entry->buffer.capacity() != capacity) continue;
      if (records_nothing_more(layout)) return ReplayBufferShare(entry, ticket);  // a reader
      if (records_nothing_more(held)) {
        // The newcomer records descriptors the buffer lacks: widen it (it is empty) and
        // make the newcomer its writer; the holders so far read it.
        if (entry->buffer.size() != 0) {
          throw Error("ReplayBuffers::acquire: a buffer with transitions cannot be widened");
        }
        entry->buffer = rl::ReplayBuffer<float>(layout, capacity);
        entry->writer = ticket;
        return ReplayBufferShare(entry, ticket);
      }
    }
    entries_.push_back(std::make_shared<ReplayBufferShare::Entry>(
        ReplayBufferShare::Entry{rl::ReplayBuffer<float>(layout, capacity), ticket}));
    return ReplayBufferShare(entries_.back(), ticket);
  }

  /// The number of distinct buffers.
  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }

 private:
  static bool same_transitions(const rl::ReplayBufferLayout& a, const rl::ReplayBufferLayout& b) {
    return a.state_size == b.state_size && a.observation_size == b.observation_size &&
           a.action_size == b.action_size && a.feature_size == b.feature_size;
  }
  static bool records_nothing_more(const rl::ReplayBufferLayout& l) {
    return l.fragment_descriptor_size == 0 && l.episode_descriptor_size == 0;
  }

  std::vector<std::shared_ptr<ReplayBufferShare::Entry>> entries_;
  std::size_t next_ticket_ = 0;
};

}  // namespace miqd::algorithm
