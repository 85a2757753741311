/**
 * @file
 * @brief Whole-file reads and crash-safe (atomic) whole-file writes.
 *
 * write_file_atomic() is what checkpoints, CSV truncation and pictures use so that a
 * reader, or a run resumed after a crash or power loss, never sees a half-written file:
 * the new content goes to a temporary file in the same folder, which is flushed to disk
 * (fsync) and then renamed over the target. POSIX rename() replaces the target atomically,
 * so at every instant the path names either the complete old file or the complete new one.
 * Finally the folder itself is fsync'ed so that the rename survives a power loss.
 *
 * With `keep_previous`, the old file stays reachable as `<path>.prev`: it is hard-linked to
 * that name before the rename (falling back to a rename where the file system has no hard
 * links), so a corrupt or unwanted latest file can be rolled back by hand.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/byte_stream.hpp>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#if defined(__unix__) || defined(__APPLE__)
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
/// @brief 1 where POSIX file calls (fsync, link, rename) are available, else 0.
#define MIQD_IO_POSIX 1
#else
/// @brief 1 where POSIX file calls (fsync, link, rename) are available, else 0.
#define MIQD_IO_POSIX 0
#endif

namespace miqd::io {

/// @brief An operating-system failure while reading or writing a file (the message names the
/// file, the operation and the system's reason).
class IoError : public miqd::Error {
 public:
  /// @param what the message, naming the file, the operation and the reason.
  explicit IoError(const std::string& what) : miqd::Error(what) {}
};

namespace detail {

inline std::string errno_text(int err) { return std::strerror(err); }

#if MIQD_IO_POSIX
/// fsync on a folder so that a rename in it is durable; best effort (some file systems
/// refuse to open folders for this and that is not an error of the write itself).
inline void fsync_dir(const std::filesystem::path& dir) {
  const std::string d = dir.empty() ? std::string(".") : dir.string();
  const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)::fsync(fd);
  (void)::close(fd);
}
#endif

}  // namespace detail

namespace detail {

#if MIQD_IO_POSIX
/// What a stat mode names, in words, for the "not a regular file" message.
inline const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  return "an unknown kind of file";
}

inline IoError not_regular(const std::filesystem::path& path, mode_t mode) {
  return IoError("cannot read '" + path.string() + "': not a regular file (" + file_kind(mode) + ")");
}
#endif

}  // namespace detail

/**
 * @brief Reads a whole file into memory.
 *
 * Only regular files are read: a directory, FIFO, socket or device at the path is refused
 * before it is opened (opening a FIFO blocks until a writer comes, a device may have side
 * effects), and checked again on the opened descriptor in case it was swapped in between.
 *
 * @param path  the file.
 * @return its bytes.
 * @throws miqd::io::IoError when the path is not a regular file or cannot be opened or read.
 */
inline std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
#if MIQD_IO_POSIX
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw IoError("cannot open '" + path.string() + "' for reading: " + detail::errno_text(errno));
  if (!S_ISREG(st.st_mode)) throw detail::not_regular(path, st.st_mode);
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open '" + path.string() + "' for reading: " + detail::errno_text(errno));
  auto fail = [&](const IoError& e) {
    (void)::close(fd);
    return e;
  };
  if (::fstat(fd, &st) != 0) throw fail(IoError("cannot stat '" + path.string() + "': " + detail::errno_text(errno)));
  if (!S_ISREG(st.st_mode)) throw fail(detail::not_regular(path, st.st_mode));
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(st.st_size));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ::ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw fail(IoError("cannot read '" + path.string() + "': " + detail::errno_text(errno)));
    if (n == 0) break;  // shrank while being read: what is there is what a reader gets
    done += static_cast<std::size_t>(n);
  }
  bytes.resize(done);
  (void)::close(fd);
  return bytes;
#else
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw IoError("cannot read '" + path.string() + "': not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "' for reading: " + detail::errno_text(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError("cannot determine the size of '" + path.string() + "'");
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    throw IoError("cannot read '" + path.string() + "': " + detail::errno_text(errno));
  return bytes;
#endif
}

namespace detail {

#if MIQD_IO_POSIX
/// The stream buffer write_file_atomic_with() hands its writer: bytes go to a file
/// descriptor in blocks of 1 MiB (a BlockSink). A failed write() is kept as its errno.
class DescriptorSink : public BlockSink {
 public:
  explicit DescriptorSink(int fd) : BlockSink(std::size_t{1} << 20), fd_(fd) {}

  /// The errno of the write that failed, or 0.
  [[nodiscard]] int error() const noexcept { return error_; }

 protected:
  bool pass_on(const char* s, std::size_t n) override {
    if (error_ != 0) return false;
    while (n > 0) {
      const ::ssize_t k = ::write(fd_, s, n);
      if (k < 0) {
        if (errno == EINTR) continue;
        error_ = errno;
        return false;
      }
      s += k;
      n -= static_cast<std::size_t>(k);
    }
    return true;
  }

 private:
  int fd_;
  int error_ = 0;
};

/// Owns the sink before the std::ostream base that writes to it is built.
struct DescriptorSinkHolder {
  explicit DescriptorSinkHolder(int fd) : sink(fd) {}
  DescriptorSink sink;
};

/// The binary std::ostream over a DescriptorSink.
class DescriptorOutput : private DescriptorSinkHolder, public std::ostream {
 public:
  explicit DescriptorOutput(int fd) : DescriptorSinkHolder(fd), std::ostream(&sink) {}
  /// Writes what is buffered; returns the errno of a failed write, or 0.
  [[nodiscard]] int finish() {
    flush();
    if (sink.error() != 0) return sink.error();
    return good() ? 0 : EIO;
  }
  /// The errno of a write that failed so far, or 0.
  [[nodiscard]] int error() const noexcept { return sink.error(); }
};
#endif

}  // namespace detail

/**
 * @brief Replaces a file's content atomically and durably with what a function writes
 * into a binary stream (see the file comment): the content need not exist in memory.
 *
 * @code{.cpp}
 * miqd::io::write_file_atomic_with("out/state.bin", [&](std::ostream& os) { loop.save(os); });
 * @endcode
 *
 * @param path           the target file; its folder must exist.
 * @param write          writes the new content into the stream it is given (a stream over
 *                       the temporary file); an exception it throws is passed on.
 * @param keep_previous  keep the file being replaced as `<path>.prev` (replacing an older
 *                       `.prev`); nothing happens to `.prev` when `path` does not exist yet.
 * @throws miqd::io::IoError when any step fails, or what `write` throws; the target is then
 *         left untouched and the temporary file is removed.
 */
inline void write_file_atomic_with(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write,
                                   bool keep_previous = false) {
  namespace fs = std::filesystem;
  const fs::path dir = path.parent_path();
  const fs::path tmp = fs::path(path.string() + ".tmp");
  const fs::path prev = fs::path(path.string() + ".prev");
#if MIQD_IO_POSIX
  // A leftover temporary is ours to replace; O_EXCL then guarantees a fresh regular file
  // (opening a FIFO left under that name for writing would block).
  (void)::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create '" + tmp.string() + "': " + detail::errno_text(errno));
  auto discard = [&] {
    (void)::close(fd);
    (void)::unlink(tmp.c_str());
  };
  auto fail = [&](const std::string& what, int err) {
    discard();
    throw IoError(what + " '" + tmp.string() + "': " + detail::errno_text(err));
  };
  int written = 0;
  {
    detail::DescriptorOutput os(fd);
    try {
      write(os);
      written = os.finish();
    } catch (...) {
      // A write the file system refused (a full disk) is the cause of what the writer
      // threw when its stream went bad: that is what the error names.
      if (const int err = os.error(); err != 0) fail("cannot write", err);
      discard();
      throw;
    }
  }
  if (written != 0) fail("cannot write", written);
  if (::fsync(fd) != 0) fail("cannot fsync", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    (void)::unlink(tmp.c_str());
    throw IoError("cannot close '" + tmp.string() + "': " + detail::errno_text(err));
  }
  if (keep_previous) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
      (void)::unlink(prev.c_str());
      // A hard link keeps `path` valid until the final rename; only where links are not
      // supported is the old file moved, leaving a short window with no file at `path`.
      if (::link(path.c_str(), prev.c_str()) != 0 && ::rename(path.c_str(), prev.c_str()) != 0) {
        const int err = errno;
        (void)::unlink(tmp.c_str());
        throw IoError("cannot keep '" + path.string() + "' as '" + prev.string() + "': " + detail::errno_text(err));
      }
    }
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    (void)::unlink(tmp.c_str());
    throw IoError("cannot rename '" + tmp.string() + "' to '" + path.string() + "': " + detail::errno_text(err));
  }
  detail::fsync_dir(dir);
#else
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError("cannot create '" + tmp.string() + "'");
    auto discard = [&] {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
    };
    try {
      write(out);
    } catch (...) {
      discard();
      throw;
    }
    out.flush();
    if (!out) {
      discard();
      throw IoError("cannot write '" + tmp.string() + "'");
    }
  }
  std::error_code ec;
  if (keep_previous && fs::exists(path)) {
    fs::copy_file(path, prev, fs::copy_options::overwrite_existing, ec);
    if (ec) throw IoError("cannot keep '" + path.string() + "' as '" + prev.string() + "': " + ec.message());
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw IoError("cannot rename '" + tmp.string() + "' to '" + path.string() + "': " + ec.message());
  }
#endif
}

/**
 * @brief Replaces a file's content atomically and durably (see the file comment).
 *
 * @code{.cpp}
 * const std::array<std::span<const std::uint8_t>, 2> pieces = {header, payload};
 * miqd::io::write_file_atomic("out/checkpoint.bin", pieces, true);  // old one -> .prev
 * @endcode
 *
 * @param path           the target file; its folder must exist.
 * @param pieces         the new content: the concatenation of these byte ranges, written one
 *                       after the other (a large file need not be assembled in memory).
 * @param keep_previous  keep the file being replaced as `<path>.prev` (replacing an older
 *                       `.prev`); nothing happens to `.prev` when `path` does not exist yet.
 * @throws miqd::io::IoError when any step fails; the target is then left untouched and the
 *         temporary file is removed.
 */
inline void write_file_atomic(const std::filesystem::path& path, std::span<const std::span<const std::uint8_t>> pieces,
                              bool keep_previous = false) {
  write_file_atomic_with(
      path,
      [&](std::ostream& os) {
        for (const auto bytes : pieces)
          os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      },
      keep_previous);
}

/**
 * @brief Replaces a file's content atomically and durably: write_file_atomic() of one piece.
 * @param path           the target file; its folder must exist.
 * @param bytes          the complete new content.
 * @param keep_previous  keep the file being replaced as `<path>.prev`.
 * @throws miqd::io::IoError as the other overload.
 */
inline void write_file_atomic(const std::filesystem::path& path, std::span<const std::uint8_t> bytes,
                              bool keep_previous = false) {
  const std::span<const std::uint8_t> pieces[1] = {bytes};
  write_file_atomic(path, std::span<const std::span<const std::uint8_t>>(pieces), keep_previous);
}

/**
 * @brief What tells one version of a file from another: its device and inode, size, and
 * the times of its last modification and of its last status change (the latter cannot be
 * set back by a user), in nanoseconds.
 *
 * Two stamps of a path that are equal name the same file with the same content, unless it
 * was rewritten in place within one tick of the file system's clock at the same size; a
 * writer that remembers the stamp of what it wrote need not read it back to trust it.
 */
struct FileStamp {
  std::uint64_t device = 0;      ///< st_dev
  std::uint64_t inode = 0;       ///< st_ino
  std::uint64_t size = 0;        ///< st_size, bytes
  std::int64_t modified_ns = 0;  ///< st_mtim
  std::int64_t changed_ns = 0;   ///< st_ctim

  /// @brief Equality of every field.
  friend bool operator==(const FileStamp&, const FileStamp&) = default;
};

/**
 * @brief The stamp of a regular file.
 * @param path the file.
 * @return its stamp; none when it is missing, is not a regular file, or the platform has
 *         no POSIX stat (a caller then reads the file to know what it holds).
 */
inline std::optional<FileStamp> file_stamp(const std::filesystem::path& path) {
#if MIQD_IO_POSIX
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return std::nullopt;
  auto ns = [](const struct timespec& t) { return std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec; };
#if defined(__APPLE__)
  const struct timespec& modified = st.st_mtimespec;
  const struct timespec& changed = st.st_ctimespec;
#else
  const struct timespec& modified = st.st_mtim;
  const struct timespec& changed = st.st_ctim;
#endif
  return FileStamp{static_cast<std::uint64_t>(st.st_dev), static_cast<std::uint64_t>(st.st_ino),
                   static_cast<std::uint64_t>(st.st_size), ns(modified), ns(changed)};
#else
  (void)path;
  return std::nullopt;
#endif
}

}  // namespace miqd::io
