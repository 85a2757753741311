// What miqd-run writes into its output folder: metrics.csv and the checkpoint's metric history (so that a resumed run rewrites the same metrics.csv).
#pragma once

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <miqd/algorithm/phase_times.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/csv.hpp>
#include <miqd/io/file.hpp>

#include <fcntl.h>
#include <unistd.h>

namespace run {

/// Replaces a text file atomically (see miqd::io::write_file_atomic); throws
/// miqd::io::IoError naming the file when any step fails.
inline void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  miqd::io::write_file_atomic(path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                                                   text.size()));
}

/// The iteration of metrics.csv's last complete row (a line cut short by a kill is not
/// counted), or nothing when the file is missing or holds no row.
inline std::optional<std::size_t> last_logged_iteration(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return std::nullopt;
  std::optional<std::size_t> last;
  std::string line;
  bool header = true;
  for (int ch = std::fgetc(f); ch != EOF; ch = std::fgetc(f)) {
    if (ch != '\n') {
      line += static_cast<char>(ch);
      continue;
    }
    if (!header) {
      std::size_t it = 0;
      const auto [p, ec] = std::from_chars(line.data(), line.data() + line.size(), it);
      if (ec == std::errc() && p != line.data() && *p == ',') last = it;
    }
    header = false;
    line.clear();
  }
  (void)std::fclose(f);
  return last;
}

/// What one emitter's offspring did in one iteration (metrics.csv's per-emitter columns),
/// and how its learning went: the mean TD loss of its critic over the iteration's critic
/// steps (gradient emitters) and its intrinsic estimate (MIQD: MINE's mean estimate of
/// I(s, u; fd) in nats over the same steps), NaN where the emitter has none.
struct EmitterRow {
  std::uint64_t offspring = 0, added = 0, improved = 0;
  double critic_loss = std::numeric_limits<double>::quiet_NaN();
  double intrinsic = std::numeric_limits<double>::quiet_NaN();
};

/// One metrics.csv row.
struct Row {
  std::uint64_t iteration = 0, evaluations = 0, added = 0, improved = 0, invalid = 0;
  double qd_score = 0, coverage = 0, max_fitness = 0, seconds = 0;
  std::vector<EmitterRow> emitters{};  ///< empty for the initialisation (no emitter's teams)
  miqd::algorithm::PhaseTimes phases{};  ///< where the iteration's time went
};

template <class Stats = miqd::algorithm::IterationStats>
Row to_row(const Stats& s, double seconds) {
  Row r{s.iteration, s.evaluations, s.added, s.improved, s.invalid,
        s.metrics.qd_score, s.metrics.coverage, s.metrics.max_fitness, seconds, {}, {}};
  if constexpr (requires { s.phases; }) r.phases = s.phases;
  // Per-emitter counts where the loop reports them (IterationStats::per_emitter); a loop
  // without them leaves the emitter columns at 0.
  if constexpr (requires { s.per_emitter; })
    for (const auto& e : s.per_emitter) r.emitters.push_back({e.offspring, e.added, e.improved});
  return r;
}

/// Records each emitter's learning diagnostics of the iteration just run into `row` (see
/// EmitterRow): a gradient emitter's last_stats().critic_loss, and last_stats().intrinsic
/// where its intrinsic reward trains (MINE's estimate for MIQD).
template <class Algo>
void add_learning(Row& row, Algo& algo) {
  std::size_t k = 0;
  std::apply(
      [&](const auto&... e) {
        (
            [&] {
              if (k < row.emitters.size()) {
                auto& out = row.emitters[k];
                if constexpr (requires { e.last_stats().critic_loss; }) out.critic_loss = e.last_stats().critic_loss;
                if constexpr (requires { std::decay_t<decltype(e)>::intrinsic_trains; }) {
                  if constexpr (std::decay_t<decltype(e)>::intrinsic_trains) out.intrinsic = e.last_stats().intrinsic;
                }
              }
              ++k;
            }(),
            ...);
      },
      algo.emitters());
}

/// The rows as the checkpoint's "metrics" section: the nine scalars of every row, then the
/// per-emitter counts of every row, then the per-emitter learning diagnostics of every row,
/// then the number of phases and every row's phase times. Checkpoints written before the
/// per-emitter counts, diagnostics or phase times existed end earlier, and still load
/// (with none: phase times of 0).
inline void put_rows(miqd::io::BinaryWriter& w, const std::vector<Row>& rows) {
  w.put<std::uint64_t>(rows.size());
  for (const auto& r : rows) {
    w.put(r.iteration); w.put(r.evaluations); w.put(r.added); w.put(r.improved); w.put(r.invalid);
    w.put(r.qd_score); w.put(r.coverage); w.put(r.max_fitness); w.put(r.seconds);
  }
  for (const auto& r : rows) {
    w.put<std::uint64_t>(r.emitters.size());
    for (const auto& e : r.emitters) { w.put(e.offspring); w.put(e.added); w.put(e.improved); }
  }
  for (const auto& r : rows)
    for (const auto& e : r.emitters) { w.put(e.critic_loss); w.put(e.intrinsic); }
  w.put<std::uint64_t>(miqd::algorithm::num_phases);
  for (const auto& r : rows)
    for (const double t : r.phases.seconds) w.put(t);
}

inline std::vector<Row> get_rows(miqd::io::BinaryReader& r) {
  std::vector<Row> rows(r.get<std::uint64_t>());
  for (auto& x : rows) {
    x.iteration = r.get<std::uint64_t>(); x.evaluations = r.get<std::uint64_t>();
    x.added = r.get<std::uint64_t>(); x.improved = r.get<std::uint64_t>();
    x.invalid = r.get<std::uint64_t>(); x.qd_score = r.get<double>();
    x.coverage = r.get<double>(); x.max_fitness = r.get<double>(); x.seconds = r.get<double>();
  }
  if (r.at_end()) return rows;
  for (auto& x : rows) {
    // Bounded by the bytes left (three counts of 8 bytes each), so a damaged count cannot
    // ask for a huge allocation.
    const auto k = r.get<std::uint64_t>();
    if (k > r.remaining() / 24) throw miqd::FormatError("checkpoint metrics: bad emitter count " + std::to_string(k));
    x.emitters.resize(static_cast<std::size_t>(k));
    for (auto& e : x.emitters) {
      e.offspring = r.get<std::uint64_t>(); e.added = r.get<std::uint64_t>(); e.improved = r.get<std::uint64_t>();
    }
  }
  if (r.at_end()) return rows;
  for (auto& x : rows)
    for (auto& e : x.emitters) { e.critic_loss = r.get<double>(); e.intrinsic = r.get<double>(); }
  if (r.at_end()) return rows;
  // Phases this program does not know (a later version's) are skipped; missing ones stay 0.
  const auto phases = r.get<std::uint64_t>();
  if (phases > r.remaining() / 8) throw miqd::FormatError("checkpoint metrics: bad phase count " + std::to_string(phases));
  for (auto& x : rows)
    for (std::uint64_t i = 0; i < phases; ++i) {
      const double t = r.get<double>();
      if (i < miqd::algorithm::num_phases) x.phases.seconds[static_cast<std::size_t>(i)] = t;
    }
  return rows;
}

/**
 * metrics.csv through the library's CsvWriter: one row per iteration, flushed as soon as
 * the iteration ends. Columns: iteration, evaluations, qd_score, coverage, max_fitness,
 * added, improved, invalid, then per emitter k (in the algorithm's bundle order)
 * emitterK_offspring, emitterK_added, emitterK_improved, emitterK_critic_loss,
 * emitterK_intrinsic (EmitterRow; empty-as-NaN fields where the emitter has no critic or
 * intrinsic estimate), then the timings: time_<phase> for every algorithm::Phase (seconds
 * of the iteration in that phase, algorithm::phase_names) and the wall-clock seconds since
 * the run started. The timings come last, from the first time_ column on, so that tools
 * comparing runs can drop them. rewrite() replaces the file atomically
 * with the given history (a fresh start, or a resume from the checkpoint's history, which
 * drops rows logged after that checkpoint); append() adds one row.
 */
class MetricsCsv {
 public:
  MetricsCsv(std::filesystem::path path, std::size_t emitters) : path_(std::move(path)) {
    columns_ = {"iteration", "evaluations", "qd_score", "coverage", "max_fitness", "added", "improved", "invalid"};
    for (std::size_t k = 0; k < emitters; ++k)
      for (const char* what : {"offspring", "added", "improved", "critic_loss", "intrinsic"})
        columns_.push_back("emitter" + std::to_string(k) + "_" + what);
    for (const auto name : miqd::algorithm::phase_names) columns_.push_back("time_" + std::string(name));
    columns_.push_back("seconds");
  }

  void rewrite(const std::vector<Row>& rows) {
    writer_.reset();
    const std::filesystem::path tmp = path_.string() + ".tmp";
    {
      miqd::io::CsvWriter w(tmp, columns_);
      for (const auto& r : rows) w.write_row(values(r));
    }
    // On disk before it replaces the old file, and the rename itself durable: a power loss
    // leaves the old history or the new one, as for every file of the folder.
    if (const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC); fd >= 0) {
      const bool synced = ::fsync(fd) == 0;
      (void)::close(fd);
      if (!synced) throw miqd::io::IoError("cannot fsync " + tmp.string() + ": " + std::strerror(errno));
    }
    std::filesystem::rename(tmp, path_);
    miqd::io::detail::fsync_dir(path_.parent_path());
    writer_.emplace(path_, columns_, miqd::io::CsvWriter::Mode::append);
  }

  void append(const Row& r) { writer_->write_row(values(r)); }

  /// The column names, in file order.
  [[nodiscard]] const std::vector<std::string>& columns() const noexcept { return columns_; }

  /// The values of `r` as its line of the file holds them (Python's Algorithm.step() gives
  /// the same row as a dict).
  [[nodiscard]] std::vector<double> values(const Row& r) const {
    auto d = [](std::uint64_t v) { return static_cast<double>(v); };
    std::vector<double> v = {d(r.iteration), d(r.evaluations), r.qd_score, r.coverage, r.max_fitness,
                             d(r.added), d(r.improved), d(r.invalid)};
    // The initialisation's random teams belong to no emitter: its per-emitter fields are 0.
    const std::size_t emitters = (columns_.size() - 9 - miqd::algorithm::num_phases) / 5;
    for (std::size_t k = 0; k < emitters; ++k) {
      const EmitterRow e = k < r.emitters.size() ? r.emitters[k] : EmitterRow{};
      v.insert(v.end(), {d(e.offspring), d(e.added), d(e.improved), e.critic_loss, e.intrinsic});
    }
    // Microseconds for the phases (some take less than a millisecond), milliseconds for
    // the run's clock.
    for (const double t : r.phases.seconds) v.push_back(std::round(t * 1e6) / 1e6);
    v.push_back(std::round(r.seconds * 1000.0) / 1000.0);
    return v;
  }

 private:
  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::optional<miqd::io::CsvWriter> writer_;
};

}  // namespace run
