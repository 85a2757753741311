/**
 * @file
 * @brief render::VideoWriter: RGB frames to an MP4 (H.264) or an animated GIF, encoded by
 * an ffmpeg process that reads them from a pipe.
 */
#pragma once

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <ctime>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::render {

/// @brief The container a VideoWriter writes.
enum class VideoFormat {
  mp4,  ///< H.264 in MP4 (yuv420p, so that browsers and players read it); even sizes
  gif,  ///< an animated GIF with a palette made for the video (ffmpeg's palettegen)
};

/// @brief The format a file name asks for: ".gif" is a GIF, anything else MP4.
inline VideoFormat video_format_of(const std::filesystem::path& file) {
  return file.extension() == ".gif" ? VideoFormat::gif : VideoFormat::mp4;
}

/**
 * @brief Writes frames of one size to a video file through ffmpeg.
 *
 * @code{.cpp}
 * miqd::render::VideoWriter video("elite.mp4", 480, 480, 20.0);
 * video.write(frame);   // 480 x 480 x 3 bytes, top row first
 * video.close();        // waits for ffmpeg; throws when it failed
 * @endcode
 *
 * The file appears complete or not at all: ffmpeg writes a temporary file beside it, which
 * close() renames. The destructor of an unclosed writer stops ffmpeg and removes the
 * temporary file (an exception left the video unfinished).
 */
class VideoWriter {
 public:
  /**
   * @brief Starts ffmpeg.
   * @param file the video file (its extension picks the format unless `format` is given).
   * @param width, height frame size in pixels (even for MP4).
   * @param fps frames per second (> 0).
   * @param ffmpeg the ffmpeg program (a name searched on PATH, or a path).
   * @throws miqd::ConfigError on a bad size or rate; miqd::Error when ffmpeg cannot start.
   */
  VideoWriter(std::filesystem::path file, int width, int height, double fps, std::string ffmpeg = "ffmpeg")
      : VideoWriter(file, width, height, fps, video_format_of(file), std::move(ffmpeg)) {}

  /// @brief As above, with the format given.
  VideoWriter(std::filesystem::path file, int width, int height, double fps, VideoFormat format,
              std::string ffmpeg = "ffmpeg")
      : file_(std::move(file)), width_(width), height_(height) {
    if (width < 2 || height < 2) throw ConfigError("video: frames must be at least 2 x 2 pixels");
    if (format == VideoFormat::mp4 && (width % 2 != 0 || height % 2 != 0)) {
      throw ConfigError("video: an MP4 needs an even width and height, got " + std::to_string(width) + " x " +
                        std::to_string(height));
    }
    if (!(fps > 0.0) || fps > 1000.0) throw ConfigError("video: fps must be in (0, 1000], got " + std::to_string(fps));
    temporary_ = file_;
    temporary_ += format == VideoFormat::gif ? ".part.gif" : ".part.mp4";
    const std::string size = std::to_string(width) + "x" + std::to_string(height);
    char rate[32];
    std::snprintf(rate, sizeof rate, "%.6g", fps);
    std::vector<std::string> args = {ffmpeg, "-nostdin", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt",
                                     "rgb24", "-s", size, "-r", rate, "-i", "pipe:0"};
    if (format == VideoFormat::mp4) {
      for (const char* a : {"-c:v", "libx264", "-preset", "fast", "-crf", "20", "-pix_fmt", "yuv420p", "-movflags",
                            "+faststart"})
        args.emplace_back(a);
    } else {
      args.emplace_back("-vf");
      args.emplace_back("split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse");
    }
    args.push_back(temporary_.string());
    start(args);
  }

  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  ~VideoWriter() {
    if (pid_ <= 0) return;
    if (pipe_ >= 0) ::close(pipe_);
    ::kill(pid_, SIGTERM);
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    std::error_code ec;
    std::filesystem::remove(temporary_, ec);
  }

  /**
   * @brief Appends one frame.
   * @param rgb width x height x 3 bytes, top row first.
   * @throws miqd::DimensionError on a frame of another size; miqd::Error when ffmpeg has
   *         stopped reading (its own message follows on stderr).
   */
  void write(std::span<const unsigned char> rgb) {
    miqd::detail::check_size("video: frame", rgb.size(), static_cast<std::size_t>(width_) * height_ * 3);
    if (pipe_ < 0) throw Error("video: " + file_.string() + " is closed");
    // A write to a pipe whose reader died raises SIGPIPE, which ends the process by default.
    // It is blocked on this thread for the write (and a pending one taken back), so that a
    // failed ffmpeg is an exception, without touching the process's signal handlers.
    sigset_t pipe_signal, previous;
    sigemptyset(&pipe_signal);
    sigaddset(&pipe_signal, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_signal, &previous);
    std::size_t done = 0;
    int error = 0;
    while (done < rgb.size()) {
      const ssize_t n = ::write(pipe_, rgb.data() + done, rgb.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        error = n < 0 ? errno : EIO;
        break;
      }
      done += static_cast<std::size_t>(n);
    }
    if (error == EPIPE) {
      const timespec now{0, 0};
      sigtimedwait(&pipe_signal, nullptr, &now);
    }
    pthread_sigmask(SIG_SETMASK, &previous, nullptr);
    if (error != 0) {
      throw Error("video: ffmpeg stopped reading frames for " + file_.string() + " (" + std::strerror(error) + ")");
    }
    ++frames_;
  }

  /**
   * @brief Ends the video: waits for ffmpeg and moves the finished file into place.
   * @throws miqd::Error when ffmpeg failed (the file is then not written).
   */
  void close() {
    if (pid_ <= 0) return;
    ::close(pipe_);
    pipe_ = -1;
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::error_code ec;
      std::filesystem::remove(temporary_, ec);
      throw Error("video: ffmpeg failed to write " + file_.string() + " (exit status " +
                  std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
    }
    std::filesystem::rename(temporary_, file_);
  }

  /// @brief Frames written so far.
  [[nodiscard]] std::size_t frames() const noexcept { return frames_; }
  /// @brief The video file.
  [[nodiscard]] const std::filesystem::path& file() const noexcept { return file_; }

 private:
  void start(const std::vector<std::string>& args) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) throw Error(std::string("video: pipe failed: ") + std::strerror(errno));
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[0], 0);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int rc = ::posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), ::environ);  // <unistd.h> (glibc, _GNU_SOURCE)
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[0]);
    if (rc != 0) {
      ::close(fds[1]);
      pid_ = -1;
      throw Error("video: could not start " + args[0] + " (" + std::strerror(rc) +
                  "); install Debian's ffmpeg to write videos");
    }
    pipe_ = fds[1];
  }

  std::filesystem::path file_;
  std::filesystem::path temporary_;
  int width_ = 0;
  int height_ = 0;
  pid_t pid_ = -1;
  int pipe_ = -1;
  std::size_t frames_ = 0;
};

}  // namespace miqd::render
