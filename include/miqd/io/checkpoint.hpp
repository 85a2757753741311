/**
 * @file
 * @brief Checkpoints: named binary sections in one file of miqd records, written atomically.
 *
 * A run saves everything it needs to resume (configuration, archive, random streams,
 * networks, replay buffer, iteration counter, ...) as named sections, each an opaque byte
 * payload usually produced with miqd::io::BinaryWriter. The file is a sequence of
 * miqd::io records (miqd/io/record.hpp: magic, name, version, length, payload, CRC-32):
 *
 * | record | payload |
 * |---|---|
 * | `checkpoint`, version 2 | u32 number of sections; per section its name (u64 length, bytes) and its payload size (u64) |
 * | one per section, named as the section, version 1 | the section's payload |
 *
 * So a foreign or future file is refused by the first record's magic or version, a file cut
 * short is detected from the table before any section is parsed (the message names the
 * first section that is missing or incomplete), and a flipped bit fails the CRC-32 of the
 * record that holds it (the message names the section).
 *
 * write_checkpoint() and CheckpointWriter go through miqd::io::write_file_atomic_with(): a
 * crash at any moment leaves either the old or the new checkpoint complete at the path, and
 * the previous one stays available as `<path>.prev`. read_latest_checkpoint() falls back to
 * that file when the newest one is missing or damaged. A CheckpointWriter also takes
 * sections that are written straight into the file (StreamedSection): a loop with replay
 * buffers of hundreds of megabytes is saved without a copy of it in memory, and the file
 * it wrote last is kept as `.prev` without being read back.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/checksum.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/record.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace miqd::io {

/// @brief The checkpoint format version this build writes and reads.
inline constexpr std::uint32_t checkpoint_version = 2;

namespace detail {
inline void check_section_name(std::string_view name) {
  if (name.empty() || name.size() > record_max_name)
    throw ConfigError("Checkpoint: section name must have 1..255 bytes, got " + std::to_string(name.size()));
}
}  // namespace detail

/// @brief One named payload of a checkpoint.
struct CheckpointSection {
  std::string name{};                   ///< unique within the checkpoint, 1..255 bytes
  std::vector<std::uint8_t> payload{};  ///< opaque content, usually from a BinaryWriter

  /// @brief Equality of name and payload.
  friend bool operator==(const CheckpointSection&, const CheckpointSection&) = default;
};

/**
 * @brief An ordered set of named sections: what write_checkpoint() saves and
 * read_checkpoint() returns.
 *
 * @code{.cpp}
 * miqd::io::BinaryWriter w;
 * w.put<std::uint64_t>(iteration);
 * miqd::io::Checkpoint ck;
 * ck.set("loop", w.take());
 * ck.set("archive", archive_bytes);
 * miqd::io::write_checkpoint(out / "checkpoint.bin", ck);
 *
 * auto back = miqd::io::read_checkpoint(out / "checkpoint.bin");
 * auto r = back.reader("loop");
 * iteration = r.get<std::uint64_t>();
 * @endcode
 */
class Checkpoint {
 public:
  /**
   * @brief Adds a section, or replaces the payload of the section with that name.
   * @param name     1..255 bytes.
   * @param payload  the content.
   * @throws miqd::ConfigError when the name is empty or too long.
   */
  void set(std::string name, std::vector<std::uint8_t> payload) {
    detail::check_section_name(name);
    for (auto& s : sections_) {
      if (s.name == name) {
        s.payload = std::move(payload);
        return;
      }
    }
    sections_.push_back({std::move(name), std::move(payload)});
  }

  /// @brief Whether a section of that name exists. @param name the section name.
  bool contains(std::string_view name) const noexcept { return find(name) != nullptr; }

  /**
   * @brief The payload of a section.
   * @param name the section name.
   * @throws miqd::FormatError naming the missing section and those present.
   */
  const std::vector<std::uint8_t>& get(std::string_view name) const {
    if (const CheckpointSection* s = find(name)) return s->payload;
    std::string have;
    for (const auto& s : sections_) have += (have.empty() ? "" : ", ") + s.name;
    throw FormatError("checkpoint has no section '" + std::string(name) + "' (sections: " +
                      (have.empty() ? std::string("none") : have) + ")");
  }

  /**
   * @brief A BinaryReader over a section's payload, whose errors name the section.
   * @param name the section name.
   * @throws miqd::FormatError when the section is missing.
   */
  BinaryReader reader(std::string_view name) const {
    return BinaryReader(get(name), "checkpoint section '" + std::string(name) + "'");
  }

  /// @brief All sections, in insertion (file) order.
  const std::vector<CheckpointSection>& sections() const noexcept { return sections_; }

  /// @brief Equality of names, order and payloads.
  friend bool operator==(const Checkpoint&, const Checkpoint&) = default;

 private:
  const CheckpointSection* find(std::string_view name) const noexcept {
    for (const auto& s : sections_)
      if (s.name == name) return &s;
    return nullptr;
  }
  std::vector<CheckpointSection> sections_;
};

namespace detail {
/// The version of each section's record (the payload is opaque to the container).
inline constexpr std::uint32_t section_version = 1;
/// Bytes of a framed record with this name and payload size (magic, name length, name,
/// version, payload length, payload, CRC-32).
inline std::uint64_t record_size(std::size_t name, std::uint64_t payload) { return 8 + 2 + name + 4 + 8 + payload + 4; }

/// A section as the table lists it.
struct TableEntry {
  std::string_view name;
  std::uint64_t size;
};

/// The framed section table that opens a checkpoint file.
inline std::vector<std::uint8_t> checkpoint_table(std::span<const TableEntry> entries) {
  RecordWriter table("checkpoint", checkpoint_version);
  table.put<std::uint32_t>(static_cast<std::uint32_t>(entries.size()));
  for (const auto& e : entries) {
    table.put_string(e.name);
    table.put<std::uint64_t>(e.size);
  }
  return table.framed();
}

/// The table entries of in-memory sections.
inline std::vector<TableEntry> table_entries(const Checkpoint& checkpoint) {
  std::vector<TableEntry> entries;
  entries.reserve(checkpoint.sections().size());
  for (const auto& s : checkpoint.sections()) entries.push_back({s.name, s.payload.size()});
  return entries;
}
}  // namespace detail

/**
 * @brief Serialises a checkpoint to bytes (the layout in the file comment).
 * @param checkpoint the sections.
 * @return the complete file content.
 */
inline std::vector<std::uint8_t> encode_checkpoint(const Checkpoint& checkpoint) {
  std::vector<std::uint8_t> out = detail::checkpoint_table(detail::table_entries(checkpoint));
  // One allocation for the whole file, then each section framed straight from its payload.
  std::uint64_t total = out.size();
  for (const auto& s : checkpoint.sections()) total += detail::record_size(s.name.size(), s.payload.size());
  out.reserve(static_cast<std::size_t>(total));
  for (const auto& s : checkpoint.sections()) detail::append_record(out, s.name, detail::section_version, s.payload);
  return out;
}

namespace detail {
/// decode_checkpoint()'s checks; the sections go to `out` when it is not null (a caller that
/// only verifies a file does not copy its payloads).
/// `src` holds the file's `file_size` bytes: a span (decode_checkpoint) or a stream
/// (is_valid_checkpoint_file, which checks each section's CRC-32 chunk by chunk).
template <class Source>
void decode_checkpoint_from(Source& src, std::uint64_t file_size, const std::string& name, Checkpoint* out) {
  auto fail = [&](const std::string& what) { return FormatError(name + ": " + what); };
  std::uint64_t table_bytes = 0;
  struct Entry {
    std::string name;
    std::uint64_t size;
  };
  std::vector<Entry> entries;
  try {
    RecordReader table = read_record_from(src, "checkpoint", checkpoint_version);
    table_bytes = record_size(std::string_view("checkpoint").size(), table.remaining());
    const auto count = table.get<std::uint32_t>();
    // Each entry takes at least 17 bytes: checked before the table is reserved.
    if (count > table.remaining() / 17) throw table.error("corrupt section table: " + std::to_string(count) + " sections");
    for (std::uint32_t i = 0; i < count; ++i) {
      std::string section = table.get_string();
      const auto size = table.get<std::uint64_t>();
      if (section.empty() || section.size() > record_max_name)
        throw table.error("corrupt section table: a section name of " + std::to_string(section.size()) + " bytes");
      for (const auto& e : entries)
        if (e.name == section) throw table.error("duplicate section '" + section + "'");
      entries.push_back({std::move(section), size});
    }
    table.expect_end();
  } catch (const FormatError& e) {
    throw fail(e.what());
  }
  // The table says how long the file is: a cut is named by the first section it hits.
  std::uint64_t expected = table_bytes;
  for (const auto& e : entries) {
    if (e.size > (std::uint64_t{1} << 48)) throw fail("corrupt section table: section '" + e.name + "' of " + std::to_string(e.size) + " bytes");
    const std::uint64_t end = expected + record_size(e.name.size(), e.size);
    if (end > file_size)
      throw fail("truncated: " + std::to_string(file_size) + " bytes, and section '" + e.name + "' needs bytes " +
                 std::to_string(expected) + ".." + std::to_string(end) + " (the file was cut short)");
    expected = end;
  }
  if (expected < file_size)
    throw fail("size mismatch: " + std::to_string(file_size) + " bytes, the section table accounts for " +
               std::to_string(expected) + " (trailing data)");
  for (const auto& e : entries) {
    std::vector<std::uint8_t> payload;
    try {
      auto wrong_size = [&](std::size_t held) {
        return FormatError("record '" + e.name + "': holds " + std::to_string(held) + " bytes, the table says " +
                           std::to_string(e.size));
      };
      if (out != nullptr) {
        payload = read_record_payload(src, e.name, section_version);  // kept as read: no second copy
        if (payload.size() != e.size) throw wrong_size(payload.size());
      } else if (const std::size_t held = verify_record_from(src, e.name, section_version); held != e.size) {
        throw wrong_size(held);
      }
    } catch (const FormatError& err) {
      // The record is the section: say "section 'x': ..." once, not "record 'x'" too.
      std::string what = err.what();
      const std::string prefix = "record '" + e.name + "': ";
      if (what.rfind(prefix, 0) == 0) what.erase(0, prefix.size());
      throw fail("section '" + e.name + "': " + what);
    }
    if (out != nullptr) out->set(e.name, std::move(payload));
  }
}
}  // namespace detail

/**
 * @brief Parses and validates checkpoint bytes.
 *
 * Checks, in order: the table record (magic, name, version, CRC-32), the file size the
 * table implies, then each section's record.
 *
 * @param bytes  the file content.
 * @param name   how the data is named in error messages (the file name).
 * @return the sections.
 * @throws miqd::FormatError "<name>: <defect>", the defect being one of: bad magic,
 *         truncated, another version, size mismatch, checksum mismatch (naming the
 *         section), corrupt section table, duplicate section.
 */
inline Checkpoint decode_checkpoint(std::span<const std::uint8_t> bytes, const std::string& name = "checkpoint") {
  Checkpoint ck;
  std::span<const std::uint8_t> rest = bytes;
  detail::SpanSource src(rest);
  detail::decode_checkpoint_from(src, bytes.size(), name, &ck);
  return ck;
}

/**
 * @brief Whether a file holds a valid checkpoint (the checks of decode_checkpoint(), without
 * keeping the sections).
 * @param path the file; a missing file or one that is not a regular file is not valid.
 * @return true when read_checkpoint() would succeed.
 */
inline bool is_valid_checkpoint_file(const std::filesystem::path& path) {
  // The file is read in chunks and not kept: a checkpoint with a large replay buffer is
  // checked without a second copy of it in memory.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;  // opening a FIFO would block
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return false;
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  try {
    detail::StreamSource src(in);
    detail::decode_checkpoint_from(src, size, path.string(), nullptr);
  } catch (const miqd::Error&) {
    return false;
  }
  // The table accounts for the whole file; a file that grew meanwhile has bytes left.
  return in.peek() == std::char_traits<char>::eof();
}

/**
 * @brief A checkpoint section whose payload a function writes straight into the file
 * (CheckpointWriter::write()): a state of hundreds of megabytes, such as a loop and its
 * replay buffers, is saved without a copy of it in memory.
 *
 * The function is called twice per write: first into a miqd::io::ByteCounter, for the size
 * that the section table and the record's header carry before the payload, then into the
 * file. Both calls must write the same number of bytes, as a state saved twice with no
 * change in between does; a write that finds otherwise fails, naming the section, and
 * leaves the previous checkpoint in place.
 *
 * @code{.cpp}
 * const miqd::io::StreamedSection loop{"loop", [&](std::ostream& os) { algo.save(os); }};
 * writer.write(small_sections, {&loop, 1});
 * @endcode
 */
struct StreamedSection {
  std::string name{};                          ///< unique within the checkpoint, 1..255 bytes
  std::function<void(std::ostream&)> write{};  ///< writes the payload into the stream given
};

namespace detail {

/// The stream a StreamedSection writes into: bytes go on to the file's stream, through a
/// buffer of 64 KiB (a write at least that large goes straight on), and are counted and
/// checksummed on the way (the record's CRC-32 continues the one of its header).
class SectionSink : public BlockSink, public ChecksummingSink {
 public:
  SectionSink(std::ostream& out, std::uint32_t crc) : BlockSink(std::size_t{1} << 16), out_(out), crc_(crc) {}

  /// Passes on what is buffered; false when the file's stream failed.
  bool finish() { return drain(); }
  /// Bytes passed on so far.
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  /// CRC-32 of the header and the bytes passed on so far.
  [[nodiscard]] std::uint32_t crc() const noexcept { return crc_; }

  /// A piece whose CRC-32 is known (a replay buffer's field in its record): a large one
  /// goes on with that value combined into the section's, and is not read again.
  bool put_checksummed(std::span<const std::uint8_t> bytes, std::uint32_t crc) override {
    const auto n = static_cast<std::streamsize>(bytes.size());
    if (fits(bytes.size())) return xsputn(reinterpret_cast<const char*>(bytes.data()), n) == n;
    if (!drain()) return false;
    crc_ = crc32_combine(crc_, crc, bytes.size());
    return forward(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }

 protected:
  bool pass_on(const char* s, std::size_t n) override {
    crc_ = crc32(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s), n), crc_);
    return forward(s, n);
  }

 private:
  bool forward(const char* s, std::size_t n) {
    count_ += n;
    out_.write(s, static_cast<std::streamsize>(n));
    return static_cast<bool>(out_);
  }

  std::ostream& out_;
  std::uint32_t crc_;
  std::uint64_t count_ = 0;
};

/// Owns the sink before the std::ostream base that writes to it is built.
struct SectionSinkHolder {
  SectionSinkHolder(std::ostream& out, std::uint32_t crc) : sink(out, crc) {}
  SectionSink sink;
};

/// The binary std::ostream over a SectionSink.
class SectionOutput : private SectionSinkHolder, public std::ostream {
 public:
  SectionOutput(std::ostream& out, std::uint32_t crc) : SectionSinkHolder(out, crc), std::ostream(&sink) {}
  using SectionSinkHolder::sink;
};

inline void put_bytes(std::ostream& os, std::span<const std::uint8_t> bytes) {
  os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace detail

/**
 * @brief Writes the checkpoints of one path, atomically, each keeping the one it replaces
 * as `<path>.prev`; a section may be written straight into the file (StreamedSection).
 *
 * Steps of write(): size the streamed sections (each function into a ByteCounter); write
 * `<path>.tmp`: the section table, each in-memory section framed from its payload, then
 * each streamed section's header, the bytes its function writes (checksummed on their way
 * to the file) and its CRC-32; fsync it; hard-link the current `<path>` (if any) to
 * `<path>.prev`; rename the temporary over `<path>`; fsync the folder. The file holds the
 * bytes encode_checkpoint() gives for the same sections in that order, so
 * read_checkpoint() reads it as any other. On failure the existing checkpoint is untouched.
 *
 * Only a current file that is a valid checkpoint is kept as `<path>.prev`. After
 * read_latest_checkpoint() fell back to `.prev` because `<path>` was damaged (or was a
 * FIFO, say), the damaged file is replaced and `.prev`, then the only good copy, stays. A
 * current file whose miqd::io::FileStamp is the one this writer's last write left is
 * trusted as written; any other is read once and checked (is_valid_checkpoint_file()).
 *
 * @code{.cpp}
 * miqd::io::CheckpointWriter writer(out / "checkpoint.bin");
 * miqd::io::Checkpoint small;
 * small.set("run", run_bytes);
 * const miqd::io::StreamedSection loop{"loop", [&](std::ostream& os) { algo.save(os); }};
 * writer.write(small, {&loop, 1});  // every --checkpoint-every iterations
 * @endcode
 */
class CheckpointWriter {
 public:
  /// @param path the checkpoint file; its folder must exist when write() is called.
  explicit CheckpointWriter(std::filesystem::path path) : path_(std::move(path)) {}

  /// @brief The checkpoint file.
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

  /**
   * @brief Writes a checkpoint of `sections`, then `streamed`, in that order (see the
   * class comment).
   * @param sections  the sections held in memory.
   * @param streamed  the sections written by their functions.
   * @throws miqd::ConfigError when a streamed section's name is empty, too long or taken;
   *         miqd::FormatError naming a streamed section whose function wrote another number
   *         of bytes the second time; miqd::io::IoError when the file system refuses a step;
   *         or what a section's function throws. The current checkpoint is then untouched.
   */
  void write(const Checkpoint& sections, std::span<const StreamedSection> streamed = {}) {
    std::vector<detail::TableEntry> entries = detail::table_entries(sections);
    std::vector<std::uint64_t> sizes;
    for (const auto& s : streamed) {
      detail::check_section_name(s.name);
      for (const auto& e : entries)
        if (e.name == s.name) throw ConfigError("Checkpoint: duplicate section '" + s.name + "'");
      ByteCounter counter;
      s.write(counter);
      sizes.push_back(counter.size());
      entries.push_back({s.name, counter.size()});
    }
    const std::optional<FileStamp> current = file_stamp(path_);
    const bool keep_previous = (current && current == last_written_) || is_valid_checkpoint_file(path_);
    const std::vector<std::uint8_t> table = detail::checkpoint_table(entries);
    write_file_atomic_with(
        path_,
        [&](std::ostream& os) {
          detail::put_bytes(os, table);
          for (const auto& s : sections.sections()) {
            const detail::RecordFrame frame = detail::record_frame(s.name, detail::section_version, s.payload);
            for (const auto* part : {&frame.head, &s.payload, &frame.crc}) detail::put_bytes(os, *part);
          }
          for (std::size_t i = 0; i < streamed.size(); ++i) write_streamed(os, streamed[i], sizes[i]);
        },
        keep_previous);
    last_written_ = file_stamp(path_);
  }

 private:
  static void write_streamed(std::ostream& os, const StreamedSection& section, std::uint64_t size) {
    const std::vector<std::uint8_t> head = detail::record_header(section.name, detail::section_version, size);
    detail::put_bytes(os, head);
    detail::SectionOutput payload(os, crc32(head));
    section.write(payload);
    // When the file's stream failed, write_file_atomic_with() names the cause (a full disk).
    if (!payload.sink.finish() || !os) return;
    if (!payload) throw FormatError("checkpoint section '" + section.name + "': its writer left the stream failed");
    if (payload.sink.count() != size)
      throw FormatError("checkpoint section '" + section.name + "': its writer wrote " +
                        std::to_string(payload.sink.count()) + " bytes into the file after " + std::to_string(size) +
                        " when it was sized (the state changed between the two passes)");
    BinaryWriter crc;
    crc.put<std::uint32_t>(payload.sink.crc());
    detail::put_bytes(os, crc.bytes());
  }

  std::filesystem::path path_;
  std::optional<FileStamp> last_written_;
};

/**
 * @brief Writes a checkpoint atomically, keeping the one it replaces as `<path>.prev`: a
 * CheckpointWriter's write() of in-memory sections, by a writer that has written nothing
 * yet (so the current file is read once and checked before it is kept).
 *
 * @param path        the checkpoint file; its folder must exist.
 * @param checkpoint  the sections.
 * @throws miqd::io::IoError when the file system refuses a step.
 */
inline void write_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint) {
  CheckpointWriter(path).write(checkpoint);
}

/**
 * @brief Reads and validates a checkpoint file.
 * @param path the file.
 * @return the sections.
 * @throws miqd::io::IoError when the file cannot be read; miqd::FormatError naming the file
 *         and the defect (see decode_checkpoint()).
 */
inline Checkpoint read_checkpoint(const std::filesystem::path& path) {
  return decode_checkpoint(read_file(path), path.string());
}

/// @brief What read_latest_checkpoint() found.
struct LatestCheckpoint {
  Checkpoint checkpoint{};         ///< the sections read
  std::filesystem::path source{};  ///< the file they came from: `path` or `path.prev`
  std::string fallback_reason{};   ///< empty, or why `path` itself was not used
};

/**
 * @brief Reads `path`, or `<path>.prev` when `path` is missing or fails validation (e.g. a
 * disk filled up or a file was damaged after it was written).
 * @param path the checkpoint file.
 * @return the sections, where they came from and, after a fallback, why.
 * @throws miqd::FormatError or miqd::io::IoError when neither file is usable; the message
 *         names both defects.
 */
inline LatestCheckpoint read_latest_checkpoint(const std::filesystem::path& path) {
  const std::filesystem::path prev = path.string() + ".prev";
  std::string first_error;
  try {
    return {read_checkpoint(path), path, {}};
  } catch (const miqd::Error& e) {
    first_error = e.what();
  }
  try {
    return {read_checkpoint(prev), prev, first_error};
  } catch (const miqd::Error& e) {
    throw FormatError("no usable checkpoint: " + first_error + "; and " + e.what());
  }
}

}  // namespace miqd::io
