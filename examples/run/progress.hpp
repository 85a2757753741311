/**
 * @file
 * @brief A one-line terminal progress bar with percentage, elapsed time, ETA and caller
 * fields, and a plain-line mode for logs.
 *
 * On a terminal the bar redraws itself in place with '\\r', at most once per
 * `min_interval_s` (0.1 s by default) and only when its text changed, so a fast loop does
 * not spend its time printing. Where the output is not a terminal (CI logs, files, `tee`),
 * carriage returns would pile up into one unreadable line, so the plain mode instead
 * prints a complete line at the first update (showing that the run started), each time
 * progress crosses another multiple of `plain_step_percent` (10 % by default), and at the
 * end; with an unknown total it prints every update.
 *
 * The clock is a parameter (seconds as a double, from any monotonic origin) so tests can
 * drive time by hand; the default is std::chrono::steady_clock.
 *
 * ETA is the elapsed time scaled by the remaining fraction, elapsed * (total - done) /
 * done: the mean rate so far, which is steadier than a recent-window rate for QD loops,
 * whose iterations cost about the same throughout.
 */
#pragma once

#include "format.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <functional>
#include <iostream>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

namespace miqd::io {

/// @brief How a ProgressBar writes.
enum class ProgressStyle {
  automatic,  ///< terminal mode when the output is a terminal, plain otherwise
  terminal,   ///< redraw one line in place with '\\r'
  plain,      ///< print a full line every plain_step_percent
};

/// @brief Options of ProgressBar.
struct ProgressOptions {
  std::string label{};                         ///< printed before the bar (e.g. the task name)
  int bar_width = 30;                          ///< characters inside the brackets (0: no bar)
  ProgressStyle style = ProgressStyle::automatic;  ///< terminal or plain, see ProgressStyle
  double min_interval_s = 0.1;                 ///< terminal mode: least time between redraws
  double plain_step_percent = 10.0;            ///< plain mode: print each time progress crosses a multiple
};

/// @brief A clock for ProgressBar: seconds since any fixed origin, never decreasing.
using ProgressClock = std::function<double()>;

/// @brief The default ProgressClock: std::chrono::steady_clock in seconds.
inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/**
 * @brief Builds a "name=value" field list for the progress line ("qd=1.235e+05 cov=0.31
 * max=812"), values with 4 significant digits.
 * @param fields pairs of name and value.
 * @return the names and values separated by spaces.
 */
inline std::string progress_fields(const std::vector<std::pair<std::string, double>>& fields) {
  std::string s;
  for (const auto& [name, value] : fields) {
    if (!s.empty()) s += ' ';
    s += name;
    s += '=';
    s += format_number(value, 4);
  }
  return s;
}

/**
 * @brief The text of a progress line (no '\\r' or '\\n'), e.g.
 * `miqd [#########---------]  45.0% 450/1000 elapsed 1:23 eta 1:41 qd=123.4 cov=0.31`.
 *
 * @param label      prefix; omitted when empty.
 * @param done       units finished.
 * @param total      units in all; 0 means unknown (no bar, percentage or ETA).
 * @param elapsed_s  seconds since the start.
 * @param fields     caller text appended at the end; omitted when empty.
 * @param bar_width  characters inside the brackets; 0 leaves the bar out.
 * @return the line.
 */
inline std::string format_progress(std::string_view label, std::size_t done, std::size_t total, double elapsed_s,
                                   std::string_view fields = {}, int bar_width = 30) {
  std::string s;
  if (!label.empty()) {
    s += label;
    s += ' ';
  }
  char buf[64];
  if (total > 0) {
    const double frac = std::min(1.0, static_cast<double>(done) / static_cast<double>(total));
    if (bar_width > 0) {
      const int filled = static_cast<int>(std::floor(frac * bar_width));
      s += '[';
      s.append(static_cast<std::size_t>(filled), '#');
      s.append(static_cast<std::size_t>(bar_width - filled), '-');
      s += "] ";
    }
    std::snprintf(buf, sizeof buf, "%5.1f%% %zu/%zu", 100.0 * frac, done, total);
    s += buf;
  } else {
    std::snprintf(buf, sizeof buf, "%zu", done);
    s += buf;
  }
  s += " elapsed ";
  s += format_duration(elapsed_s);
  if (total > 0) {
    s += " eta ";
    if (done >= total) s += format_duration(0.0);
    else if (done == 0) s += format_duration(-1.0);
    else s += format_duration(elapsed_s * static_cast<double>(total - done) / static_cast<double>(done));
  }
  if (!fields.empty()) {
    s += ' ';
    s += fields;
  }
  return s;
}

/**
 * @brief A progress display for a loop of known (or unknown) length.
 *
 * @code{.cpp}
 * miqd::io::ProgressBar bar(iterations, stderr, {.label = "halfcheetah"});
 * for (std::size_t it = 1; it <= iterations; ++it) {
 *   step();
 *   bar.update(it, miqd::io::progress_fields({{"qd", qd}, {"cov", cov}, {"max", best}}));
 * }
 * bar.finish();
 * @endcode
 */
class ProgressBar {
 public:
  /**
   * @brief A bar writing to a C stream; automatic style checks whether it is a terminal.
   * @param total    units in all (0: unknown).
   * @param out      the stream (e.g. stderr); must outlive the bar.
   * @param options  style and sizes.
   * @param clock    time source (seconds).
   */
  ProgressBar(std::size_t total, std::FILE* out, ProgressOptions options = {}, ProgressClock clock = steady_seconds)
      : total_(total), options_(std::move(options)), clock_(std::move(clock)) {
    write_ = [out](std::string_view s) {
      (void)std::fwrite(s.data(), 1, s.size(), out);
      (void)std::fflush(out);
    };
    terminal_ = resolve(out);
    start_ = clock_();
  }

  /**
   * @brief A bar writing to a C++ stream; automatic style treats std::cout and std::cerr
   * like their file descriptors and any other stream as not a terminal.
   * @param total    units in all (0: unknown).
   * @param out      the stream; must outlive the bar.
   * @param options  style and sizes.
   * @param clock    time source (seconds).
   */
  ProgressBar(std::size_t total, std::ostream& out, ProgressOptions options = {}, ProgressClock clock = steady_seconds)
      : total_(total), options_(std::move(options)), clock_(std::move(clock)) {
    write_ = [&out](std::string_view s) {
      out.write(s.data(), static_cast<std::streamsize>(s.size()));
      out.flush();
    };
    std::FILE* same = &out == &std::cout ? stdout : (&out == &std::cerr || &out == &std::clog) ? stderr : nullptr;
    terminal_ = resolve(same);
    start_ = clock_();
  }

  /**
   * @brief Reports progress; draws if the style's rules say so (see the file comment).
   * @param done    units finished so far.
   * @param fields  caller text for the end of the line (e.g. from progress_fields()).
   */
  void update(std::size_t done, std::string_view fields = {}) {
    const double now = clock_();
    done_ = done;
    fields_.assign(fields);
    if (terminal_) {
      if (drawn_ && now - last_draw_ < options_.min_interval_s) return;
      const std::string text = line_at(now);
      if (drawn_ && text == last_text_) return;
      draw_terminal(text);
      last_draw_ = now;
    } else {
      const long bucket = plain_bucket(done);
      if (bucket <= last_bucket_) return;
      last_bucket_ = bucket;
      last_text_ = line_at(now);
      write_(last_text_ + "\n");
    }
  }

  /**
   * @brief Draws the final state and ends the line (in plain mode, unless the last line
   * printed is identical). Further calls do nothing.
   * @param fields caller text for the end of the line; empty keeps the last fields given.
   */
  void finish(std::string_view fields = {}) {
    if (finished_) return;
    finished_ = true;
    if (!fields.empty()) fields_.assign(fields);
    const std::string text = line_at(clock_());
    if (terminal_) {
      draw_terminal(text);
      write_("\n");
    } else if (text != last_text_) {  // the last step's line may already say it all
      write_(text + "\n");
    }
  }

  /// @brief The line as it would be drawn now (for callers that log it elsewhere).
  std::string line() const { return line_at(clock_()); }
  /// @brief Whether the bar redraws in place (terminal style) rather than printing lines.
  bool is_terminal() const noexcept { return terminal_; }

 private:
  bool resolve(std::FILE* f) const {
    if (options_.style != ProgressStyle::automatic) return options_.style == ProgressStyle::terminal;
#if defined(__unix__) || defined(__APPLE__)
    return f != nullptr && ::isatty(::fileno(f)) == 1;
#else
    (void)f;
    return false;
#endif
  }

  std::string line_at(double now) const {
    return format_progress(options_.label, done_, total_, now - start_, fields_, options_.bar_width);
  }

  /// Plain mode: which multiple of plain_step_percent the progress has reached; with an
  /// unknown total, every update counts as a new step.
  long plain_bucket(std::size_t done) const {
    if (total_ == 0) return last_bucket_ + 1;
    const double pct = 100.0 * static_cast<double>(std::min(done, total_)) / static_cast<double>(total_);
    const double step = options_.plain_step_percent > 0 ? options_.plain_step_percent : 10.0;
    return static_cast<long>(std::floor(pct / step + 1e-9));
  }

  void draw_terminal(const std::string& text) {
    std::string out = "\r" + text;
    // Blank out what is left of a longer previous line.
    if (text.size() < last_text_.size()) out.append(last_text_.size() - text.size(), ' ');
    write_(out);
    last_text_ = text;
    drawn_ = true;
  }

  std::size_t total_;
  ProgressOptions options_;
  ProgressClock clock_;
  std::function<void(std::string_view)> write_;
  bool terminal_ = false;
  double start_ = 0.0;
  double last_draw_ = 0.0;
  bool drawn_ = false;
  bool finished_ = false;
  long last_bucket_ = -1;
  std::size_t done_ = 0;
  std::string fields_;
  std::string last_text_;
};

}  // namespace miqd::io
