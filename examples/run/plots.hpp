// archive.png and curves.png of a run folder, drawn by scripts/miqd_plot.py (matplotlib)
// in a child process: the run never waits for a picture except the last one, and never
// fails because pictures cannot be made (it says once how to get them instead).
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

#ifndef MIQD_PLOT_SCRIPT
// Set by examples/CMakeLists.txt to the source tree's scripts/miqd_plot.py.
#define MIQD_PLOT_SCRIPT "scripts/miqd_plot.py"
#endif
#ifndef MIQD_PYTHON
// Set by examples/CMakeLists.txt to the interpreter found when CMake configured.
#define MIQD_PYTHON "python3"
#endif

namespace run {

/// Runs `python3 miqd_plot.py RUN` at checkpoints (one at a time, in the background) and
/// once more at the end (waited for). MIQD_PYTHON and MIQD_PLOT_SCRIPT in the environment
/// override the interpreter and the script found at build time.
class Plotter {
 public:
  explicit Plotter(std::filesystem::path run) : run_(std::move(run)) {
    const char* python = std::getenv("MIQD_PYTHON");
    const char* script = std::getenv("MIQD_PLOT_SCRIPT");
    python_ = python != nullptr && *python != '\0' ? python : MIQD_PYTHON;
    script_ = script != nullptr && *script != '\0' ? script : MIQD_PLOT_SCRIPT;
    if (!std::filesystem::exists(script_)) disable("the plot tool " + script_ + " is missing");
  }
  Plotter(const Plotter&) = delete;
  Plotter& operator=(const Plotter&) = delete;
  ~Plotter() { reap(true); }

  /// At a checkpoint: starts a drawing unless the previous one is still running. It runs
  /// at idle priority: the drawing takes about a second of a core, which the run's threads
  /// need, so it gets only the time they leave.
  void update() {
    reap(false);
    if (pid_ < 0) spawn(true);
  }

  /// At the end: waits for a running drawing, then draws the final state and waits.
  /// @return true when the pictures are up to date.
  bool finish() {
    reap(true);
    spawn(false);
    reap(true);
    return enabled_;
  }

 private:
  void disable(const std::string& why) {
    if (!enabled_) return;
    enabled_ = false;
    std::fprintf(stderr,
                 "miqd-run: no archive.png / curves.png: %s. The run goes on; for the pictures install "
                 "matplotlib (Debian: apt-get install python3-matplotlib) and run\n  %s %s %s\n",
                 why.c_str(), python_.c_str(), script_.c_str(), run_.c_str());
  }

  void spawn(bool idle) {
    if (!enabled_) return;
    if (const int rc = start(idle); rc != 0) disable("cannot start " + python_ + " (" + std::string(std::strerror(rc)) + ")");
  }

  // Starts the tool; returns posix_spawnp's error, or 0.
  int start(bool idle) {
    posix_spawn_file_actions_t files;
    posix_spawnattr_t attr;
    posix_spawn_file_actions_init(&files);
    posix_spawnattr_init(&attr);
    // stdout to /dev/null (the tool prints nothing useful there); stderr kept for its errors.
    posix_spawn_file_actions_addopen(&files, 1, "/dev/null", O_WRONLY, 0);
    // Its own process group: a Ctrl-C at the terminal stops miqd-run, which finishes its
    // iteration and draws the final pictures, rather than killing the drawing.
    posix_spawnattr_setpgroup(&attr, 0);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
    std::string arg0 = python_, arg1 = script_, arg2 = run_.string();
    char* argv[] = {arg0.data(), arg1.data(), arg2.data(), nullptr};
    pid_t pid = -1;
    const int rc = posix_spawnp(&pid, python_.c_str(), &files, &attr, argv, environ);
    posix_spawn_file_actions_destroy(&files);
    posix_spawnattr_destroy(&attr);
    if (rc != 0) return rc;
    pid_ = pid;
#ifdef SCHED_IDLE
    // posix_spawn takes only the real-time policies: the child is moved once started (a
    // process may lower its own children's policy; where it may not, the drawing runs as
    // any other process).
    if (idle) {
      const sched_param priority{};  // SCHED_IDLE takes priority 0
      (void)::sched_setscheduler(pid, SCHED_IDLE, &priority);
    }
#else
    (void)idle;
#endif
    return 0;
  }

  /// Collects a finished drawing (or waits for it when `wait`) and reads its exit status.
  void reap(bool wait) {
    if (pid_ < 0) return;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, wait ? 0 : WNOHANG);
    if (r == 0) return;  // still drawing
    pid_ = -1;
    if (r < 0 || !WIFEXITED(status)) {
      disable("the plot tool did not finish");
    } else if (WEXITSTATUS(status) == 3) {
      disable(python_ + " has no matplotlib or numpy");
    } else if (WEXITSTATUS(status) == 127) {
      disable("cannot run " + python_);
    } else if (WEXITSTATUS(status) != 0) {
      disable("the plot tool failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")");
    }
  }

  std::filesystem::path run_;
  std::string python_, script_;
  bool enabled_ = true;
  pid_t pid_ = -1;
};

}  // namespace run
