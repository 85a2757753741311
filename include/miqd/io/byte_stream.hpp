/**
 * @file
 * @brief Binary streams over byte vectors: ByteOutput writes into a vector the caller then
 * takes, ByteInput reads bytes in place. State saved through `save(std::ostream&)` becomes
 * a checkpoint section, and is loaded back from one, without the copies a
 * std::ostringstream or std::istringstream makes (their buffers, str(), a string made from
 * the bytes): with a replay buffer of gigabytes in the state, each copy is gigabytes.
 *
 * @code{.cpp}
 * miqd::io::ByteCounter count;          // how many bytes the state takes, storing none
 * loop.save(count);
 * miqd::io::ByteOutput out;
 * out.reserve(count.size());            // one allocation: no growth copies either
 * loop.save(out);
 * checkpoint.set("loop", out.take());   // the bytes themselves, moved
 *
 * miqd::io::ByteInput in(checkpoint.get("loop"));
 * loop.load(in);                        // reads the section where it lies
 * @endcode
 */
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <streambuf>
#include <utility>
#include <vector>

namespace miqd::io {

namespace detail {

/// The stream buffer of ByteOutput: appends to a vector. A write that does not fit grows
/// the vector by half its size or to the size needed, whichever is more, so that one large
/// write (a replay buffer's record) is not followed by a doubling of everything before it.
class ByteSink : public std::streambuf {
 public:
  std::vector<std::uint8_t>& bytes() noexcept { return bytes_; }

 protected:
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    const auto byte = static_cast<std::uint8_t>(traits_type::to_char_type(c));
    append(&byte, 1);
    return c;
  }

  std::streamsize xsputn(const char* s, std::streamsize n) override {
    append(reinterpret_cast<const std::uint8_t*>(s), static_cast<std::size_t>(n));
    return n;
  }

 private:
  void append(const std::uint8_t* s, std::size_t n) {
    if (bytes_.capacity() - bytes_.size() < n) bytes_.reserve(std::max(bytes_.size() + n, bytes_.size() * 3 / 2));
    bytes_.insert(bytes_.end(), s, s + n);
  }

  std::vector<std::uint8_t> bytes_;
};

/// A stream buffer that gathers small writes in a buffer of its own and hands them on in
/// blocks (pass_on()); a write that does not fit in what is left of the buffer empties it
/// and, when it is at least that large, goes on straight from the caller's memory (a
/// replay buffer's field is not copied through the buffer). Once pass_on() has failed the
/// stream goes bad.
class BlockSink : public std::streambuf {
 public:
  BlockSink(const BlockSink&) = delete;
  BlockSink& operator=(const BlockSink&) = delete;

 protected:
  explicit BlockSink(std::size_t capacity) : buffer_(capacity) { setp(buffer_.data(), buffer_.data() + buffer_.size()); }

  /// Hands `n` bytes on; false when that failed.
  virtual bool pass_on(const char* s, std::size_t n) = 0;

  /// Hands the buffered bytes on and empties the buffer; false when that failed.
  bool drain() {
    const bool ok = pass_on(pbase(), static_cast<std::size_t>(pptr() - pbase()));
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return ok;
  }

  /// Whether `n` bytes fit in what is left of the buffer.
  [[nodiscard]] bool fits(std::size_t n) const noexcept { return n < static_cast<std::size_t>(epptr() - pptr()); }

  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }

  std::streamsize xsputn(const char* s, std::streamsize n) override {
    const auto size = static_cast<std::size_t>(n);
    if (fits(size)) {
      std::copy(s, s + n, pptr());
      pbump(static_cast<int>(n));
      return n;
    }
    if (!drain()) return 0;
    if (size < buffer_.size()) return xsputn(s, n);
    return pass_on(s, size) ? n : 0;
  }

  int sync() override { return drain() ? 0 : -1; }

 private:
  std::vector<char> buffer_;
};

/// The stream buffer of ByteCounter: counts what is written and keeps nothing.
class CountingSink : public std::streambuf {
 public:
  [[nodiscard]] std::size_t count() const noexcept { return count_; }

 protected:
  int_type overflow(int_type c) override {
    if (!traits_type::eq_int_type(c, traits_type::eof())) ++count_;
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* /*s*/, std::streamsize n) override {
    count_ += static_cast<std::size_t>(n);
    return n;
  }

 private:
  std::size_t count_ = 0;
};

/// The stream buffer of ByteInput: the get area is the bytes themselves; seeking (which
/// the emitters' loaders use to look ahead) moves within them.
class ByteSource : public std::streambuf {
 public:
  explicit ByteSource(std::span<const std::uint8_t> bytes) {
    // The get area is only read: std::streambuf declares it over non-const chars.
    char* begin = const_cast<char*>(reinterpret_cast<const char*>(bytes.data()));
    setg(begin, begin, begin + bytes.size());
  }

 protected:
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override {
    if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
    const off_type base = dir == std::ios_base::beg   ? 0
                          : dir == std::ios_base::cur ? off_type(gptr() - eback())
                                                      : off_type(egptr() - eback());
    const off_type to = base + off;
    if (to < 0 || to > off_type(egptr() - eback())) return pos_type(off_type(-1));
    setg(eback(), eback() + to, egptr());
    return pos_type(to);
  }

  pos_type seekpos(pos_type pos, std::ios_base::openmode which) override {
    return seekoff(off_type(pos), std::ios_base::beg, which);
  }
};

/// Owns the sink before the std::ostream base that writes to it is built (base-from-member).
struct ByteSinkHolder {
  ByteSink sink;
};

/// Owns the counter before the std::ostream base that writes to it is built.
struct CountingSinkHolder {
  CountingSink counter;
};

/// Owns the source before the std::istream base that reads from it is built.
struct ByteSourceHolder {
  explicit ByteSourceHolder(std::span<const std::uint8_t> bytes) : source(bytes) {}
  ByteSource source;
};

}  // namespace detail

/// A binary std::ostream over a byte vector (see the file comment). Not copyable or movable.
class ByteOutput : private detail::ByteSinkHolder, public std::ostream {
 public:
  /// An empty stream.
  ByteOutput() : std::ostream(&sink) {}
  ByteOutput(const ByteOutput&) = delete;
  ByteOutput& operator=(const ByteOutput&) = delete;

  /// Room for `n` more bytes before the next allocation.
  void reserve(std::size_t n) { sink.bytes().reserve(sink.bytes().size() + n); }
  /// Bytes written so far.
  [[nodiscard]] std::size_t size() noexcept { return sink.bytes().size(); }
  /// Moves the bytes out, leaving the stream empty (and usable).
  [[nodiscard]] std::vector<std::uint8_t> take() noexcept { return std::exchange(sink.bytes(), {}); }
};

/// A std::ostream that only counts the bytes written to it: the size a ByteOutput will
/// need, so that it is allocated once (a vector that grows holds its old and new storage
/// at once, 2.5 times the state for a moment). Not copyable or movable.
class ByteCounter : private detail::CountingSinkHolder, public std::ostream {
 public:
  /// A count of zero.
  ByteCounter() : std::ostream(&counter) {}
  ByteCounter(const ByteCounter&) = delete;
  ByteCounter& operator=(const ByteCounter&) = delete;
  /// Bytes written so far.
  [[nodiscard]] std::size_t size() const noexcept { return counter.count(); }
};

/// A binary std::istream over bytes it does not own (see the file comment); they must
/// outlive it. Seeking works within them. Not copyable or movable.
class ByteInput : private detail::ByteSourceHolder, public std::istream {
 public:
  /// A stream that reads `bytes`, from their first.
  explicit ByteInput(std::span<const std::uint8_t> bytes) : detail::ByteSourceHolder(bytes), std::istream(&source) {}
  ByteInput(const ByteInput&) = delete;
  ByteInput& operator=(const ByteInput&) = delete;
};

}  // namespace miqd::io
