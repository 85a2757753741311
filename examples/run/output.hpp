// What miqd-run writes into its output folder: metrics.csv, archive.png, curves.png and the
// checkpoint (with the metric history, so that a resumed run rewrites the same files).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/curves.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/heatmap.hpp>

namespace run {

/// Replaces a text file atomically (see miqd::io::write_file_atomic); throws
/// miqd::io::IoError naming the file when any step fails.
inline void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  miqd::io::write_file_atomic(path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                                                   text.size()));
}

/// One metrics.csv row.
struct Row {
  std::uint64_t iteration = 0, evaluations = 0, added = 0, improved = 0, invalid = 0;
  double qd_score = 0, coverage = 0, max_fitness = 0, seconds = 0;
};

inline Row to_row(const miqd::algorithm::IterationStats& s, double seconds) {
  return Row{s.iteration, s.evaluations, s.added, s.improved, s.invalid,
             s.metrics.qd_score, s.metrics.coverage, s.metrics.max_fitness, seconds};
}

inline void put_rows(miqd::io::BinaryWriter& w, const std::vector<Row>& rows) {
  w.put<std::uint64_t>(rows.size());
  for (const auto& r : rows) {
    w.put(r.iteration); w.put(r.evaluations); w.put(r.added); w.put(r.improved); w.put(r.invalid);
    w.put(r.qd_score); w.put(r.coverage); w.put(r.max_fitness); w.put(r.seconds);
  }
}

inline std::vector<Row> get_rows(miqd::io::BinaryReader& r) {
  std::vector<Row> rows(r.get<std::uint64_t>());
  for (auto& x : rows) {
    x.iteration = r.get<std::uint64_t>(); x.evaluations = r.get<std::uint64_t>();
    x.added = r.get<std::uint64_t>(); x.improved = r.get<std::uint64_t>();
    x.invalid = r.get<std::uint64_t>(); x.qd_score = r.get<double>();
    x.coverage = r.get<double>(); x.max_fitness = r.get<double>(); x.seconds = r.get<double>();
  }
  return rows;
}

/// Rewrites metrics.csv from the whole history (cheap: one row per iteration), atomically:
/// a kill at any moment leaves the previous complete file or the new one, never a truncated
/// one.
inline void write_metrics_csv(const std::filesystem::path& path, const std::vector<Row>& rows) {
  std::string out = "iteration,evaluations,qd_score,coverage,max_fitness,added,improved,invalid,seconds\n";
  char line[512];
  for (const auto& r : rows) {
    std::snprintf(line, sizeof line, "%llu,%llu,%.17g,%.17g,%.17g,%llu,%llu,%llu,%.3f\n",
                  static_cast<unsigned long long>(r.iteration),
                  static_cast<unsigned long long>(r.evaluations), r.qd_score, r.coverage,
                  r.max_fitness, static_cast<unsigned long long>(r.added),
                  static_cast<unsigned long long>(r.improved),
                  static_cast<unsigned long long>(r.invalid), r.seconds);
    out += line;
  }
  write_text_atomic(path, out);
}

inline void write_curves(const std::filesystem::path& path, const std::vector<Row>& rows,
                         const std::string& title) {
  std::vector<double> x, qd, cov, best;
  for (const auto& r : rows) {
    x.push_back(static_cast<double>(r.iteration));
    qd.push_back(r.qd_score);
    cov.push_back(r.coverage);
    best.push_back(std::isfinite(r.max_fitness) ? r.max_fitness
                                                : std::numeric_limits<double>::quiet_NaN());
  }
  miqd::io::CurvesOptions options;
  options.title = title;
  miqd::io::write_qd_curves_png(path, x, qd, cov, best, options);
}

/**
 * Archive picture in the style of the MIQD paper's Figure 4. Elites are binned on a regular
 * grid over the descriptor box: for a grid archive the archive's own cells (so the picture
 * is the archive), for a CVT archive `cvt_bins` bins per dimension, each showing the best
 * elite whose descriptor falls in it. Descriptors with more than two dimensions are drawn
 * as nested 2-D grids (see miqd::io::render_heatmap).
 */
template <class Archive>
void write_archive_png(const std::filesystem::path& path, const Archive& archive,
                       std::vector<int> bins, const std::string& title,
                       const std::vector<std::string>& axis_names) {
  const std::size_t dims = archive.descriptor_size();
  std::vector<double> lower(dims, 0.0), upper(dims, 1.0);
  std::size_t cells = 1;
  for (int b : bins) cells *= static_cast<std::size_t>(b);
  std::vector<double> values(cells, std::numeric_limits<double>::quiet_NaN());
  for (auto cell : archive.occupied_cells()) {
    const auto d = archive.descriptor(cell);
    std::size_t index = 0;
    for (std::size_t k = 0; k < dims; ++k) {
      const double u = (d[k] - lower[k]) / (upper[k] - lower[k]);
      long i = static_cast<long>(std::floor(u * bins[k]));
      i = std::clamp(i, 0L, static_cast<long>(bins[k]) - 1);
      index = index * static_cast<std::size_t>(bins[k]) + static_cast<std::size_t>(i);
    }
    const double f = archive.fitness(cell);
    if (std::isnan(values[index]) || f > values[index]) values[index] = f;
  }
  miqd::io::HeatmapOptions options;
  options.title = title;
  options.axis_names = axis_names;
  miqd::io::write_heatmap_png(path, values, bins, lower, upper, options);
}

}  // namespace run
