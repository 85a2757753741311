/**
 * @file
 * @brief Records: the one binary framing of everything miqd saves (networks, optimisers,
 * critics, replay buffers, archives, intrinsic rewards, variation operators, emitters, the
 * loop, checkpoint files).
 *
 * A record is a named, versioned payload with a CRC-32. Every checkpointable part writes its
 * state as one or more records with a RecordWriter (a miqd::io::BinaryWriter, so every
 * value is little-endian whatever the host) and reads it back with read_record(), which
 * checks the frame before handing out a single byte of the payload. Layout, all integers
 * little-endian:
 *
 * | bytes | field |
 * |---|---|
 * | 8 | magic `MIQDREC` followed by LF (0x0a: a file opened in text mode is caught) |
 * | 2 | length n of the name, 1..255 |
 * | n | name, e.g. `nn.network`, `rl.replay_buffer`, `archive` |
 * | 4 | version of that record's payload layout |
 * | 8 | length L of the payload in bytes |
 * | L | payload, written with miqd::io::BinaryWriter |
 * | 4 | CRC-32 (miqd::io::crc32) of every byte above, from the magic on |
 *
 * What the reader refuses, always with a miqd::FormatError that names the record expected:
 * bytes that are not a record (bad magic), a record of another name (the parts were read in
 * another order, or the file belongs to another algorithm), another version, a frame or
 * payload cut short (with how many bytes were wanted and found), a CRC mismatch (with both
 * values). A valid record of another run's shape (another network width, archive size, ...)
 * is refused by the part that reads it, with a miqd::DimensionError or FormatError that
 * names the record and both shapes. A payload is read in bounded chunks, so a corrupt length
 * in a truncated stream fails at the end of the stream instead of allocating the claimed
 * size.
 *
 * @code{.cpp}
 * // Writing: a part's save().
 * miqd::io::RecordWriter w("rl.twin_critic", 1);
 * w.put<std::uint64_t>(steps);
 * w.put_vector(parameters);
 * w.write(os);
 *
 * // Reading: the matching load(); nothing is changed until the whole record is verified.
 * miqd::io::RecordReader r = miqd::io::read_record(is, "rl.twin_critic", 1);
 * const auto steps = r.get<std::uint64_t>();
 * auto values = r.get_vector<float>();
 * r.expect_end();
 * @endcode
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/checksum.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <ios>
#include <istream>
#include <ostream>
#include <span>
#include <streambuf>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace miqd::io {

namespace detail {

inline constexpr std::uint8_t record_magic[8] = {'M', 'I', 'Q', 'D', 'R', 'E', 'C', '\n'};
inline constexpr std::size_t record_max_name = 255;

inline std::string hex32(std::uint32_t v) {
  static constexpr char digits[] = "0123456789abcdef";
  std::string s = "0x";
  for (int i = 7; i >= 0; --i) s.push_back(digits[(v >> (4 * i)) & 0xfU]);
  return s;
}

inline void check_record_name(std::string_view name) {
  if (name.empty() || name.size() > record_max_name)
    throw ConfigError("miqd::io record name '" + std::string(name) + "': must be 1.." +
                      std::to_string(record_max_name) + " bytes");
}

// The fixed part of a frame before the name: the magic and the name length.
inline constexpr std::size_t record_prefix = 8 + 2;

/// The frame's header (magic, name, version, payload length) of a record.
inline std::vector<std::uint8_t> record_header(std::string_view name, std::uint32_t version, std::uint64_t size) {
  BinaryWriter head;
  head.put_bytes(record_magic);
  head.put<std::uint16_t>(static_cast<std::uint16_t>(name.size()));
  head.put_bytes(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(name.data()), name.size()));
  head.put<std::uint32_t>(version);
  head.put<std::uint64_t>(size);
  return head.take();
}

/// The two ends of a record's frame around its payload: the header before it and the
/// CRC-32 (of header and payload) after it.
struct RecordFrame {
  std::vector<std::uint8_t> head;
  std::vector<std::uint8_t> crc;
};

/// The frame of a record holding `payload`.
inline RecordFrame record_frame(std::string_view name, std::uint32_t version, std::span<const std::uint8_t> payload) {
  RecordFrame frame{record_header(name, version, payload.size()), {}};
  BinaryWriter crc;
  crc.put<std::uint32_t>(crc32(payload, crc32(frame.head)));
  frame.crc = crc.take();
  return frame;
}

/// Appends a whole framed record (header, payload, CRC-32) to `out`; a caller appending
/// several reserves their total first (each call reserves only what it appends).
inline void append_record(std::vector<std::uint8_t>& out, std::string_view name, std::uint32_t version,
                          std::span<const std::uint8_t> payload) {
  const RecordFrame frame = record_frame(name, version, payload);
  if (out.capacity() - out.size() < frame.head.size() + payload.size() + frame.crc.size()) {
    out.reserve(out.size() + frame.head.size() + payload.size() + frame.crc.size());
  }
  out.insert(out.end(), frame.head.begin(), frame.head.end());
  out.insert(out.end(), payload.begin(), payload.end());
  out.insert(out.end(), frame.crc.begin(), frame.crc.end());
}

/// A stream buffer that checksums the bytes passing through it (a checkpoint's section
/// written straight into the file): write_record() hands it each piece of a record with
/// the CRC-32 it computed for the record anyway, and the sink combines that value
/// (crc32_combine()) instead of reading the piece a second time.
/// It is an interface beside std::streambuf: write_record() finds it by a cross-cast.
class ChecksummingSink {
 public:
  /// Writes `bytes`, whose CRC-32 is `crc`; false when the stream below failed.
  virtual bool put_checksummed(std::span<const std::uint8_t> bytes, std::uint32_t crc) = 0;

 protected:
  ChecksummingSink() = default;
  ChecksummingSink(const ChecksummingSink&) = default;
  ChecksummingSink& operator=(const ChecksummingSink&) = default;
  ~ChecksummingSink() = default;
};

/// Owns the payload bytes of a RecordReader; a base class so that it is built before the
/// BinaryReader that views it (base-from-member).
struct RecordBytes {
  std::vector<std::uint8_t> bytes;
};

}  // namespace detail

/**
 * @brief Builds one record: a miqd::io::BinaryWriter for the payload, framed by write().
 *
 * The payload is kept in memory until write(), because the frame carries its length before
 * it; a part that saves a large buffer from its own storage uses write_record() instead,
 * which writes the same record without that copy.
 */
class RecordWriter : public BinaryWriter {
 public:
  /**
   * @param name     what the record holds (1..255 bytes, e.g. `nn.network`); read_record()
   *                 must be asked for the same name.
   * @param version  the payload layout's version, raised whenever the layout changes.
   * @throws miqd::ConfigError on an empty or too long name.
   */
  RecordWriter(std::string_view name, std::uint32_t version) : name_(name), version_(version) {
    detail::check_record_name(name_);
  }

  /// @brief The record's name.
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// @brief The record's version.
  [[nodiscard]] std::uint32_t version() const noexcept { return version_; }

  /**
   * @brief The framed record: header, payload and CRC-32.
   * @return the bytes write() would write.
   */
  [[nodiscard]] std::vector<std::uint8_t> framed() const {
    std::vector<std::uint8_t> out;
    detail::append_record(out, name_, version_, bytes());
    return out;
  }

  /**
   * @brief Writes the framed record to a binary stream (without copying the payload).
   * @param os the stream.
   * @throws miqd::FormatError naming the record when the stream fails.
   */
  void write(std::ostream& os) const {
    const std::vector<std::uint8_t> head = detail::record_header(name_, version_, size());
    BinaryWriter crc;  // not computed for a stream that only counts bytes (write_record())
    const bool counting = dynamic_cast<const detail::CountingSink*>(os.rdbuf()) != nullptr;
    crc.put<std::uint32_t>(counting ? 0 : crc32(bytes(), crc32(head)));
    for (const auto* part : {&head, &bytes(), &crc.bytes()})
      os.write(reinterpret_cast<const char*>(part->data()), static_cast<std::streamsize>(part->size()));
    if (!os) throw FormatError("record '" + name_ + "': writing to the stream failed");
  }

 private:
  std::string name_;
  std::uint32_t version_;
};

/**
 * @brief Writes one record whose payload is the concatenation of `pieces`, straight from
 * them: the bytes RecordWriter would write for the same payload, without a copy of it (a
 * replay buffer saves its fields from its own storage this way). Into a
 * miqd::io::ByteCounter, which keeps no byte, the CRC-32 is not computed: its four bytes
 * are counted all the same.
 * @param os       the stream.
 * @param name     the record's name (1..255 bytes).
 * @param version  the payload layout's version.
 * @param pieces   the payload, in order.
 * @throws miqd::ConfigError on a bad name; miqd::FormatError naming the record when the
 *         stream fails.
 */
inline void write_record(std::ostream& os, std::string_view name, std::uint32_t version,
                         std::span<const std::span<const std::uint8_t>> pieces) {
  detail::check_record_name(name);
  std::uint64_t size = 0;
  for (const auto piece : pieces) size += piece.size();
  const std::vector<std::uint8_t> head = detail::record_header(name, version, size);
  // Each piece is checksummed on its own and the values combined, so that a sink that
  // checksums what it writes takes them as they are. A stream that only counts bytes (a
  // ByteCounter sizing a checkpoint section) gets the record's length without its CRC-32:
  // that pass over a replay buffer would be wasted.
  std::vector<std::uint32_t> piece_crcs(pieces.size());
  std::uint32_t crc = 0;
  if (dynamic_cast<const detail::CountingSink*>(os.rdbuf()) == nullptr) {
    crc = crc32(head);
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      piece_crcs[i] = crc32(pieces[i]);
      crc = crc32_combine(crc, piece_crcs[i], pieces[i].size());
    }
  }
  BinaryWriter tail;
  tail.put<std::uint32_t>(crc);
  os.write(reinterpret_cast<const char*>(head.data()), static_cast<std::streamsize>(head.size()));
  auto* checksumming = dynamic_cast<detail::ChecksummingSink*>(os.rdbuf());
  for (std::size_t i = 0; i < pieces.size() && os; ++i) {
    if (checksumming != nullptr) {
      if (!checksumming->put_checksummed(pieces[i], piece_crcs[i])) os.setstate(std::ios_base::badbit);
    } else {
      os.write(reinterpret_cast<const char*>(pieces[i].data()), static_cast<std::streamsize>(pieces[i].size()));
    }
  }
  os.write(reinterpret_cast<const char*>(tail.bytes().data()), static_cast<std::streamsize>(tail.size()));
  if (!os) throw FormatError("record '" + std::string(name) + "': writing to the stream failed");
}

/**
 * @brief The verified payload of one record, read with the miqd::io::BinaryReader calls.
 *
 * Returned by read_record(); it owns the payload, so it may outlive the stream. Errors of
 * the reads name the record (e.g. `record 'archive': truncated: ...`).
 */
class RecordReader : private detail::RecordBytes, public BinaryReader {
 public:
  /**
   * @param name     the record's name (used in error messages).
   * @param version  the record's version.
   * @param payload  the verified payload.
   */
  RecordReader(std::string name, std::uint32_t version, std::vector<std::uint8_t> payload)
      : detail::RecordBytes{std::move(payload)},
        BinaryReader(std::span<const std::uint8_t>(bytes), "record '" + name + "'"),
        name_(std::move(name)),
        version_(version) {}

  RecordReader(const RecordReader&) = delete;
  RecordReader& operator=(const RecordReader&) = delete;
  /// @brief Moves the payload and the read position (a moved vector keeps its buffer, so
  /// the reader's view stays valid).
  RecordReader(RecordReader&&) noexcept = default;
  RecordReader& operator=(RecordReader&&) = delete;

  /// @brief The record's name.
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// @brief The record's version.
  [[nodiscard]] std::uint32_t version() const noexcept { return version_; }
  /// @brief The whole payload.
  [[nodiscard]] std::span<const std::uint8_t> payload() const noexcept { return bytes; }

 private:
  std::string name_;
  std::uint32_t version_;
};

namespace detail {

// Where read_record_from takes its bytes: a stream or a span, each able to say how many
// bytes are left when a read comes up short.
class StreamSource {
 public:
  explicit StreamSource(std::istream& is) : is_(is) {}
  // Appends exactly n bytes to out; returns how many could be read.
  std::size_t read(std::vector<std::uint8_t>& out, std::size_t n) {
    // Bounded chunks: a corrupt length cannot make the reader allocate it before the stream
    // proves to hold that many bytes.
    constexpr std::size_t chunk = std::size_t{1} << 20;
    std::size_t got = 0;
    while (got < n) {
      const std::size_t k = std::min(chunk, n - got);
      const std::size_t at = out.size();
      out.resize(at + k);
      is_.read(reinterpret_cast<char*>(out.data() + at), static_cast<std::streamsize>(k));
      const auto read = static_cast<std::size_t>(is_.gcount());
      got += read;
      if (read != k) {
        out.resize(at + read);
        break;
      }
    }
    return got;
  }

 private:
  std::istream& is_;
};

class SpanSource {
 public:
  explicit SpanSource(std::span<const std::uint8_t>& bytes) : bytes_(bytes) {}
  std::size_t read(std::vector<std::uint8_t>& out, std::size_t n) {
    const std::size_t k = std::min(n, bytes_.size());
    out.insert(out.end(), bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(k));
    bytes_ = bytes_.subspan(k);
    return k;
  }

 private:
  std::span<const std::uint8_t>& bytes_;
};

// Reads and checks a record's header (magic, name, version, length) into `frame`; returns
// the payload's length.
template <class Source>
std::size_t read_record_header(Source& src, std::string_view name, std::uint32_t version,
                               std::vector<std::uint8_t>& frame) {
  const std::string expected = "record '" + std::string(name) + "'";
  auto fail = [&](const std::string& what) { return FormatError(expected + ": " + what); };
  auto need = [&](std::size_t n, const char* what) {
    const std::size_t got = src.read(frame, n);
    if (got != n)
      throw fail(std::string("truncated: the ") + what + " needs " + std::to_string(n) + " bytes, only " +
                 std::to_string(got) + " left");
  };
  need(record_prefix, "record header");
  if (!std::equal(frame.begin(), frame.begin() + 8, record_magic))
    throw fail("bad magic: these bytes are not a miqd record (another program's file, another "
               "format's version, or a file opened in text mode)");
  const auto name_size = BinaryReader(std::span<const std::uint8_t>(frame).subspan(8)).get<std::uint16_t>();
  if (name_size == 0 || name_size > record_max_name)
    throw fail("corrupt header: a record name of " + std::to_string(name_size) + " bytes");
  need(name_size + 4 + 8, "record header");
  BinaryReader header(std::span<const std::uint8_t>(frame).subspan(record_prefix), expected);
  const auto stored_name = header.get_bytes(name_size);
  const std::string found(stored_name.begin(), stored_name.end());
  const auto stored_version = header.get<std::uint32_t>();
  const auto length = header.get<std::uint64_t>();
  if (found != name)
    throw fail("found record '" + found + "' instead (the state was written by other parts, or in another order)");
  if (stored_version != version)
    throw fail("version " + std::to_string(stored_version) + ", this build reads version " + std::to_string(version));
  if (length > std::uint64_t{1} << 48) throw fail("corrupt header: a payload of " + std::to_string(length) + " bytes");
  return static_cast<std::size_t>(length);
}

// The errors after the header, worded alike for the two readers below.
inline FormatError record_truncated(std::string_view name, std::size_t n, std::size_t got) {
  return FormatError("record '" + std::string(name) + "': truncated (or a corrupt length): the payload needs " +
                     std::to_string(n) + " bytes, only " + std::to_string(got) + " left");
}

template <class Source>
void check_record_crc(Source& src, std::string_view name, std::uint32_t actual) {
  std::vector<std::uint8_t> tail;
  if (src.read(tail, 4) != 4)
    throw FormatError("record '" + std::string(name) + "': truncated: the CRC-32 after the payload is missing");
  const auto stored = BinaryReader(tail).get<std::uint32_t>();
  if (stored != actual)
    throw FormatError("record '" + std::string(name) + "': corrupt data: checksum mismatch (CRC-32 stored " +
                      hex32(stored) + ", computed " + hex32(actual) + ")");
}

// The verified payload of the next record (what read_record_from wraps in a reader).
template <class Source>
std::vector<std::uint8_t> read_record_payload(Source& src, std::string_view name, std::uint32_t version) {
  std::vector<std::uint8_t> frame;
  const std::size_t n = read_record_header(src, name, version, frame);
  std::vector<std::uint8_t> payload;
  if (const std::size_t got = src.read(payload, n); got != n) throw record_truncated(name, n, got);
  check_record_crc(src, name, crc32(payload, crc32(frame)));
  return payload;
}

template <class Source>
RecordReader read_record_from(Source& src, std::string_view name, std::uint32_t version) {
  return RecordReader(std::string(name), version, read_record_payload(src, name, version));
}

// The checks of read_record_from without keeping the payload: its CRC-32 is computed over
// chunks of 1 MiB as they are read. Returns the payload's length.
template <class Source>
std::size_t verify_record_from(Source& src, std::string_view name, std::uint32_t version) {
  std::vector<std::uint8_t> frame;
  const std::size_t n = read_record_header(src, name, version, frame);
  std::uint32_t crc = crc32(frame);
  std::vector<std::uint8_t> chunk;
  for (std::size_t done = 0; done < n;) {
    const std::size_t k = std::min<std::size_t>(std::size_t{1} << 20, n - done);
    chunk.clear();
    const std::size_t got = src.read(chunk, k);
    crc = crc32(chunk, crc);
    done += got;
    if (got != k) throw record_truncated(name, n, done);
  }
  check_record_crc(src, name, crc);
  return n;
}

}  // namespace detail

/**
 * @brief Reads and verifies the next record of a stream.
 * @param is       a binary stream positioned at a record; left after it on success.
 * @param name     the record expected.
 * @param version  the version expected.
 * @return the record's payload, ready to read.
 * @throws miqd::FormatError naming the record on a bad magic, another name or version, a
 *         truncated frame or payload, or a CRC mismatch.
 */
inline RecordReader read_record(std::istream& is, std::string_view name, std::uint32_t version) {
  detail::StreamSource src(is);
  return detail::read_record_from(src, name, version);
}

/**
 * @brief Reads and verifies the record at the front of a byte range, and advances the range
 * past it.
 * @param bytes    the bytes; on success, what follows the record.
 * @param name     the record expected.
 * @param version  the version expected.
 * @return the record's payload, ready to read.
 * @throws miqd::FormatError as read_record(std::istream&, ...) does.
 */
inline RecordReader read_record(std::span<const std::uint8_t>& bytes, std::string_view name, std::uint32_t version) {
  detail::SpanSource src(bytes);
  return detail::read_record_from(src, name, version);
}

}  // namespace miqd::io
