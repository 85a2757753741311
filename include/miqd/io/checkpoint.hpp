/**
 * @file
 * @brief Checkpoints: a checksummed container of named binary sections, written atomically.
 *
 * A run saves everything it needs to resume (configuration, archive, random streams,
 * networks, replay buffer, iteration counter, ...) as named sections, each an opaque byte
 * payload usually produced with miqd::io::BinaryWriter. The container adds what makes
 * resuming safe: a magic number and format version (so a foreign or future file is refused
 * with a clear message), the total size (so truncation is detected before anything is
 * parsed) and a CRC-32 over everything (so a flipped bit is detected).
 *
 * File layout, format version 1 (all integers little-endian):
 * | offset | size | content                                                   |
 * |--------|------|-----------------------------------------------------------|
 * | 0      | 8    | magic `MIQDCKPT`                                          |
 * | 8      | 4    | format version (1)                                        |
 * | 12     | 4    | number of sections                                        |
 * | 16     | 8    | total file size in bytes, trailer included                |
 * | 24     | ...  | per section: u16 name length, name, u64 payload length, payload |
 * | end-4  | 4    | CRC-32 (PNG/zlib variant) of every byte before it         |
 *
 * write_checkpoint() goes through miqd::io::write_file_atomic(): a crash at any moment
 * leaves either the old or the new checkpoint complete at the path, and the previous one
 * stays available as `<path>.prev`. read_latest_checkpoint() falls back to that file when
 * the newest one is missing or damaged.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/checksum.hpp>
#include <miqd/io/file.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace miqd::io {

/// @brief The checkpoint format version this build writes and reads.
inline constexpr std::uint32_t checkpoint_version = 1;

/// @brief One named payload of a checkpoint.
struct CheckpointSection {
  std::string name{};                   ///< unique within the checkpoint, 1..65535 bytes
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
   * @param name     1..65535 bytes.
   * @param payload  the content.
   * @throws miqd::ConfigError when the name is empty or too long.
   */
  void set(std::string name, std::vector<std::uint8_t> payload) {
    if (name.empty() || name.size() > 0xFFFF)
      throw ConfigError("Checkpoint: section name must have 1..65535 bytes, got " + std::to_string(name.size()));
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
inline constexpr char checkpoint_magic[8] = {'M', 'I', 'Q', 'D', 'C', 'K', 'P', 'T'};
inline constexpr std::size_t checkpoint_header = 24;
}  // namespace detail

/**
 * @brief Serialises a checkpoint to bytes (the layout in the file comment).
 * @param checkpoint the sections.
 * @return the complete file content.
 */
inline std::vector<std::uint8_t> encode_checkpoint(const Checkpoint& checkpoint) {
  BinaryWriter w;
  w.put_bytes(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(detail::checkpoint_magic), 8));
  w.put<std::uint32_t>(checkpoint_version);
  w.put<std::uint32_t>(static_cast<std::uint32_t>(checkpoint.sections().size()));
  std::uint64_t total = detail::checkpoint_header + 4;
  for (const auto& s : checkpoint.sections()) total += 2 + s.name.size() + 8 + s.payload.size();
  w.put<std::uint64_t>(total);
  for (const auto& s : checkpoint.sections()) {
    w.put<std::uint16_t>(static_cast<std::uint16_t>(s.name.size()));
    w.put_bytes(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.name.data()), s.name.size()));
    w.put<std::uint64_t>(s.payload.size());
    w.put_bytes(s.payload);
  }
  w.put<std::uint32_t>(crc32(w.bytes()));
  return w.take();
}

namespace detail {
/// decode_checkpoint()'s checks; the sections go to `out` when it is not null (a caller that
/// only verifies a file does not copy its payloads).
inline void decode_checkpoint_into(std::span<const std::uint8_t> bytes, const std::string& name, Checkpoint* out) {
  auto fail = [&](const std::string& what) { return FormatError(name + ": " + what); };
  const std::size_t min_size = checkpoint_header + 4;
  if (bytes.size() >= 8 && !std::equal(bytes.begin(), bytes.begin() + 8, checkpoint_magic))
    throw fail("bad magic (not a miqd checkpoint)");
  if (bytes.size() < min_size)
    throw fail("truncated (" + std::to_string(bytes.size()) + " bytes; a checkpoint has at least " +
               std::to_string(min_size) + ")");
  BinaryReader header(bytes.subspan(8, 16), name);
  const auto version = header.get<std::uint32_t>();
  const auto count = header.get<std::uint32_t>();
  const auto total = header.get<std::uint64_t>();
  if (version != checkpoint_version)
    throw fail("unknown format version " + std::to_string(version) + " (this build reads version " +
               std::to_string(checkpoint_version) + ")");
  if (total > bytes.size())
    throw fail("truncated (" + std::to_string(bytes.size()) + " bytes; the header says " + std::to_string(total) + ")");
  if (total < bytes.size())
    throw fail("size mismatch (" + std::to_string(bytes.size()) + " bytes; the header says " + std::to_string(total) +
               ": trailing data)");
  const auto body = bytes.first(bytes.size() - 4);
  const std::uint32_t stored = BinaryReader(bytes.last(4)).get<std::uint32_t>();
  const std::uint32_t actual = crc32(body);
  if (stored != actual) throw fail("checksum mismatch (corrupt data: CRC-32 stored " + std::to_string(stored) +
                                   ", computed " + std::to_string(actual) + ")");
  std::vector<std::string> seen;
  BinaryReader r(body.subspan(checkpoint_header), name + ": section table");
  for (std::uint32_t i = 0; i < count; ++i) {
    const auto name_len = r.get<std::uint16_t>();
    const auto raw_name = r.get_bytes(name_len);
    std::string section(reinterpret_cast<const char*>(raw_name.data()), raw_name.size());
    const auto len = r.get<std::uint64_t>();
    if (len > r.remaining()) throw fail("corrupt section table (section '" + section + "' runs past the end)");
    const auto payload = r.get_bytes(static_cast<std::size_t>(len));
    if (section.empty()) throw fail("corrupt section table (a section has an empty name)");
    if (std::find(seen.begin(), seen.end(), section) != seen.end())
      throw fail("duplicate section '" + section + "'");
    seen.push_back(section);
    if (out != nullptr) out->set(std::move(section), std::vector<std::uint8_t>(payload.begin(), payload.end()));
  }
  r.expect_end();
}
}  // namespace detail

/**
 * @brief Parses and validates checkpoint bytes.
 *
 * Checks, in order: magic, minimum size, format version, declared size against the actual
 * size, CRC-32, then the section table.
 *
 * @param bytes  the file content.
 * @param name   how the data is named in error messages (the file name).
 * @return the sections.
 * @throws miqd::FormatError "<name>: <defect>", the defect being one of: bad magic,
 *         truncated, unknown format version, size mismatch, checksum mismatch, corrupt
 *         section table, duplicate section.
 */
inline Checkpoint decode_checkpoint(std::span<const std::uint8_t> bytes, const std::string& name = "checkpoint") {
  Checkpoint ck;
  detail::decode_checkpoint_into(bytes, name, &ck);
  return ck;
}

/**
 * @brief Whether a file holds a valid checkpoint (the checks of decode_checkpoint(), without
 * keeping the sections).
 * @param path the file; a missing file or one that is not a regular file is not valid.
 * @return true when read_checkpoint() would succeed.
 */
inline bool is_valid_checkpoint_file(const std::filesystem::path& path) {
  try {
    detail::decode_checkpoint_into(read_file(path), path.string(), nullptr);
    return true;
  } catch (const miqd::Error&) {
    return false;
  }
}

/**
 * @brief Writes a checkpoint atomically, keeping the one it replaces as `<path>.prev`.
 *
 * Steps: encode; write `<path>.tmp`; fsync it; hard-link the current `<path>` (if any) to
 * `<path>.prev`; rename the temporary over `<path>`; fsync the folder. On failure the
 * existing checkpoint is untouched.
 *
 * Only a current file that is itself a valid checkpoint is kept as `<path>.prev`. After
 * read_latest_checkpoint() fell back to `.prev` because `<path>` was damaged (or was a
 * FIFO, say), the damaged file is replaced and `.prev`, then the only good copy, stays.
 * The check reads the current file once per write.
 *
 * @param path        the checkpoint file; its folder must exist.
 * @param checkpoint  the sections.
 * @throws miqd::io::IoError when the file system refuses a step.
 */
inline void write_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint) {
  const bool keep_previous = is_valid_checkpoint_file(path);
  write_file_atomic(path, encode_checkpoint(checkpoint), keep_previous);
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
