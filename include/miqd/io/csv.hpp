/**
 * @file
 * @brief Metrics CSV files: a writer that appends one flushed row of numbers at a time, a
 * reader, and truncation back to a checkpoint's iteration for resumed runs.
 *
 * The format is deliberately plain so that any tool (pandas, R, gnuplot, a spreadsheet)
 * reads it: a header row of column names, then rows of numbers separated by commas, lines
 * ended by '\\n', no quoting (column names may not contain commas, quotes or line breaks).
 * Numbers are written with std::to_chars in their shortest form that reads back to the
 * identical double ("0.1", "812", "1e-300"), so nothing is lost to printing; NaN is written
 * "nan" and infinities "inf" / "-inf"; an empty field reads as NaN.
 *
 * Every row is flushed when written, so a crashed run leaves at worst one partial last
 * line; the reader reports it, and truncate_csv() drops it together with the rows logged
 * after the checkpoint a run resumes from, so the metrics and the archive agree again.
 */
#pragma once

#include <miqd/core/error.hpp>
#include <miqd/io/file.hpp>

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace miqd::io {

namespace detail {

/// Appends the shortest round-trip text of `v`.
inline void append_number(std::string& out, double v) {
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  if (std::isinf(v)) {
    out += v > 0 ? "inf" : "-inf";
    return;
  }
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

/// Splits one line at commas (no quoting in this format).
inline std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> f;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    f.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) return f;
    start = comma + 1;
  }
}

/// Parses one field; empty means NaN. Returns false on malformed text.
inline bool parse_number(std::string_view s, double& v) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  if (s.empty()) {
    v = std::nan("");
    return true;
  }
  const char* first = s.data();
  if (s.front() == '+') ++first;  // from_chars rejects a leading '+', other tools write it
  const auto res = std::from_chars(first, s.data() + s.size(), v);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

struct FileCloser {
  void operator()(std::FILE* f) const noexcept { (void)std::fclose(f); }
};

}  // namespace detail

/// @brief A parsed CSV file: column names and rows of numbers.
struct CsvTable {
  std::vector<std::string> columns{};          ///< header names, in file order
  std::vector<std::vector<double>> rows{};     ///< one vector of columns.size() values per row
  bool partial_last_line = false;              ///< true when the file ended inside a row (dropped)

  /**
   * @brief Index of a column.
   * @param name the column name.
   * @throws miqd::FormatError naming the column and the columns present.
   */
  std::size_t column_index(std::string_view name) const {
    for (std::size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == name) return i;
    std::string have;
    for (const auto& c : columns) have += (have.empty() ? "" : ", ") + c;
    throw FormatError("CSV has no column '" + std::string(name) + "' (columns: " + have + ")");
  }

  /**
   * @brief All values of one column, top to bottom.
   * @param name the column name.
   * @throws miqd::FormatError when there is no such column.
   */
  std::vector<double> column(std::string_view name) const {
    const std::size_t k = column_index(name);
    std::vector<double> v;
    v.reserve(rows.size());
    for (const auto& r : rows) v.push_back(r[k]);
    return v;
  }
};

/**
 * @brief Parses CSV text in the format of the file comment.
 * @param text  the content.
 * @param name  how the data is named in error messages (the file name).
 * @return the table. A last line without its '\\n' (a write cut short) is dropped and
 *         flagged in CsvTable::partial_last_line.
 * @throws miqd::FormatError "<name>:<line>: <defect>" for a missing header, a row with the
 *         wrong number of fields or a field that is not a number.
 */
inline CsvTable parse_csv(std::string_view text, const std::string& name = "CSV") {
  CsvTable t;
  std::size_t pos = 0, line_no = 0;
  bool header = true;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    ++line_no;
    if (nl == std::string_view::npos) {
      t.partial_last_line = true;
      break;
    }
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (header) {
      for (const auto f : detail::split_fields(line)) t.columns.emplace_back(f);
      header = false;
      continue;
    }
    if (line.empty()) continue;
    const auto fields = detail::split_fields(line);
    if (fields.size() != t.columns.size())
      throw FormatError(name + ":" + std::to_string(line_no) + ": " + std::to_string(fields.size()) +
                        " fields, the header has " + std::to_string(t.columns.size()));
    std::vector<double> row(fields.size());
    for (std::size_t k = 0; k < fields.size(); ++k)
      if (!detail::parse_number(fields[k], row[k]))
        throw FormatError(name + ":" + std::to_string(line_no) + ": column '" + t.columns[k] + "' value '" +
                          std::string(fields[k]) + "' is not a number");
    t.rows.push_back(std::move(row));
  }
  if (header) throw FormatError(name + ": no header line");
  return t;
}

/**
 * @brief Reads a CSV file (see parse_csv()).
 * @param path the file.
 * @return the table.
 * @throws miqd::io::IoError when it cannot be read; miqd::FormatError naming the file,
 *         line and defect.
 */
inline CsvTable read_csv(const std::filesystem::path& path) {
  const auto bytes = read_file(path);
  return parse_csv(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path.string());
}

/**
 * @brief Drops every row whose value in `column` is greater than `max_value` (and a partial
 * last line), keeping the header and the other rows byte for byte; the file is rewritten
 * atomically. Used when resuming: rows logged after the checkpoint's iteration would
 * otherwise appear twice.
 * @param path       the CSV file.
 * @param column     the column compared (e.g. "iteration").
 * @param max_value  the largest value kept (e.g. the checkpoint's iteration).
 * @return the number of data rows kept.
 * @throws miqd::io::IoError, or miqd::FormatError when the file is malformed or lacks the
 *         column.
 */
inline std::size_t truncate_csv(const std::filesystem::path& path, std::string_view column, double max_value) {
  const auto bytes = read_file(path);
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  const CsvTable t = parse_csv(text, path.string());  // validates every line first
  const std::size_t k = t.column_index(column);
  std::string out;
  std::size_t pos = 0, row = 0, kept = 0;
  bool header = true;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) break;  // partial last line: dropped
    const std::string_view line = text.substr(pos, nl + 1 - pos);
    pos = nl + 1;
    if (header) {
      out += line;
      header = false;
      continue;
    }
    const std::string_view body = line.substr(0, line.size() - 1);
    if (body.empty() || body == "\r") continue;
    if (t.rows[row++][k] <= max_value) {
      out += line;
      ++kept;
    }
  }
  write_file_atomic(path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(out.data()), out.size()));
  return kept;
}

/**
 * @brief Writes a metrics CSV: a header row, then rows of numbers, each flushed at once.
 *
 * @code{.cpp}
 * miqd::io::CsvWriter csv("out/metrics.csv", {"iteration", "qd_score", "coverage", "max_fitness"});
 * csv.write_row({1000, 12345.6, 0.31, 812.0});
 * // resuming from a checkpoint taken at iteration 800:
 * miqd::io::truncate_csv("out/metrics.csv", "iteration", 800);
 * miqd::io::CsvWriter again("out/metrics.csv", columns, miqd::io::CsvWriter::Mode::append);
 * @endcode
 */
class CsvWriter {
 public:
  /// @brief What to do with an existing file.
  enum class Mode {
    truncate,  ///< start a new file (an existing one is replaced)
    append,    ///< add rows to an existing file whose header must match; create it if absent
  };

  /**
   * @brief Opens the file and writes the header when the file is new or empty.
   * @param path     the CSV file; its folder must exist.
   * @param columns  column names (non-empty; no commas, quotes or line breaks).
   * @param mode     truncate or append.
   * @throws miqd::ConfigError on bad column names; miqd::FormatError when appending to a
   *         file whose header differs; miqd::io::IoError when the file cannot be opened.
   */
  CsvWriter(const std::filesystem::path& path, std::vector<std::string> columns, Mode mode = Mode::truncate)
      : path_(path), columns_(std::move(columns)) {
    if (columns_.empty()) throw ConfigError("CsvWriter: no columns for '" + path.string() + "'");
    for (const auto& c : columns_)
      if (c.empty() || c.find_first_of(",\"\n\r") != std::string::npos)
        throw ConfigError("CsvWriter: column name '" + c + "' must be non-empty without , \" or line breaks");
    std::string header;
    for (std::size_t i = 0; i < columns_.size(); ++i) header += (i ? "," : "") + columns_[i];
    bool need_header = true;
    if (mode == Mode::append && std::filesystem::exists(path) && std::filesystem::file_size(path) > 0) {
      const CsvTable existing = read_csv(path);
      if (existing.columns != columns_)
        throw FormatError("CsvWriter: '" + path.string() + "' has a different header; cannot append");
      if (existing.partial_last_line)
        throw FormatError("CsvWriter: '" + path.string() + "' ends inside a row; run truncate_csv() first");
      need_header = false;
    }
    file_.reset(std::fopen(path.string().c_str(), mode == Mode::append ? "ab" : "wb"));
    if (!file_) throw IoError("cannot open '" + path.string() + "' for writing: " + detail::errno_text(errno));
    if (need_header) write_line(header);
  }

  /**
   * @brief Appends one row and flushes it to the operating system.
   * @param values one value per column.
   * @throws miqd::DimensionError when the count differs from the columns; miqd::io::IoError
   *         when the write fails.
   */
  void write_row(std::span<const double> values) {
    miqd::detail::check_size("CsvWriter::write_row: values", values.size(), columns_.size());
    std::string line;
    line.reserve(values.size() * 12);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (i) line += ',';
      detail::append_number(line, values[i]);
    }
    write_line(line);
    ++rows_;
  }

  /**
   * @brief Appends one row (braced-list overload: `csv.write_row({it, qd, cov, best})`).
   * @param values one value per column.
   */
  void write_row(std::initializer_list<double> values) {
    write_row(std::span<const double>(values.begin(), values.size()));
  }

  /// @brief The column names.
  const std::vector<std::string>& columns() const noexcept { return columns_; }
  /// @brief Rows written by this writer (not counting rows already in an appended file).
  std::size_t rows_written() const noexcept { return rows_; }
  /// @brief The file written.
  const std::filesystem::path& path() const noexcept { return path_; }

 private:
  void write_line(const std::string& line) {
    if (std::fputs(line.c_str(), file_.get()) < 0 || std::fputc('\n', file_.get()) == EOF ||
        std::fflush(file_.get()) != 0)
      throw IoError("cannot write to '" + path_.string() + "': " + detail::errno_text(errno));
  }

  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::unique_ptr<std::FILE, detail::FileCloser> file_;
  std::size_t rows_ = 0;
};

}  // namespace miqd::io
