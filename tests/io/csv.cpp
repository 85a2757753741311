#include <doctest/doctest.h>

#include <miqd/io/csv.hpp>
#include <miqd/io/file.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "support/seed.hpp"
#include <miqd/core/rng.hpp>

namespace fs = std::filesystem;

namespace {

fs::path scratch_file(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("miqd_test_io_" + name);
  fs::remove(p);
  return p;
}

std::string text_of(const fs::path& p) {
  const auto b = miqd::io::read_file(p);
  return {b.begin(), b.end()};
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

}  // namespace

TEST_CASE("csv: exact text, full-precision round trip, special values") {
  const fs::path p = scratch_file("metrics.csv");
  {
    miqd::io::CsvWriter w(p, {"iteration", "qd_score", "coverage"});
    w.write_row({1, 0.1, 1e-300});
    w.write_row({2, -0.0, std::numeric_limits<double>::quiet_NaN()});
    w.write_row({3, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
    CHECK(w.rows_written() == 3);
    // Flushed per row: the file is complete while the writer is still open.
    CHECK(text_of(p) == "iteration,qd_score,coverage\n1,0.1,1e-300\n2,-0,nan\n3,inf,-inf\n");
    CHECK_THROWS_AS(w.write_row({1, 2}), miqd::DimensionError);
  }
  miqd::Rng rng(miqd::test::seed());
  std::vector<std::vector<double>> rows;
  {
    miqd::io::CsvWriter w(p, {"a", "b"});
    for (int i = 0; i < 200; ++i) {
      // Random bit patterns cover every exponent: the text must give back the same double.
      double x = 0;
      do {
        const std::uint64_t bits = rng();
        std::memcpy(&x, &bits, sizeof x);
      } while (!std::isfinite(x));
      rows.push_back({x, rng.uniform() * 1e6});
      w.write_row(rows.back());
    }
  }
  const auto t = miqd::io::read_csv(p);
  CHECK(t.columns == std::vector<std::string>{"a", "b"});
  REQUIRE(t.rows.size() == rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    CHECK(t.rows[i][0] == rows[i][0]);
    CHECK(t.rows[i][1] == rows[i][1]);
  }
  CHECK_FALSE(t.partial_last_line);
  fs::remove(p);
}

TEST_CASE("csv: parser accepts empty fields, CRLF and '+', rejects malformed rows") {
  const auto t = miqd::io::parse_csv("x,y\r\n1,\r\n+2.5, 3\n");
  REQUIRE(t.rows.size() == 2);
  CHECK(std::isnan(t.rows[0][1]));
  CHECK(t.rows[1][0] == 2.5);
  CHECK(t.rows[1][1] == 3.0);
  CHECK(t.column("x") == std::vector<double>{1.0, 2.5});
  CHECK_THROWS_WITH_AS(t.column_index("z"), doctest::Contains("no column 'z' (columns: x, y)"), miqd::FormatError);
  CHECK_THROWS_WITH_AS(miqd::io::parse_csv("x,y\n1,2,3\n", "m.csv"), doctest::Contains("m.csv:2: 3 fields"),
                       miqd::FormatError);
  CHECK_THROWS_WITH_AS(miqd::io::parse_csv("x\n1\nabc\n", "m.csv"), doctest::Contains("m.csv:3: column 'x' value 'abc'"),
                       miqd::FormatError);
  CHECK_THROWS_AS(miqd::io::parse_csv(""), miqd::FormatError);
  const auto cut = miqd::io::parse_csv("x\n1\n2");
  CHECK(cut.partial_last_line);
  CHECK(cut.rows.size() == 1);
}

TEST_CASE("csv: resuming truncates to the checkpoint's iteration, then appends") {
  const fs::path p = scratch_file("resume.csv");
  const std::vector<std::string> cols = {"iteration", "qd"};
  {
    miqd::io::CsvWriter w(p, cols);
    for (int it = 100; it <= 500; it += 100) w.write_row({static_cast<double>(it), it * 0.5});
  }
  // A crash mid-write left a partial row.
  std::ofstream(p, std::ios::binary | std::ios::app) << "600,3";
  CHECK_THROWS_WITH_AS(miqd::io::CsvWriter(p, cols, miqd::io::CsvWriter::Mode::append),
                       doctest::Contains("ends inside a row"), miqd::FormatError);
  CHECK(miqd::io::truncate_csv(p, "iteration", 300) == 3);
  CHECK(text_of(p) == "iteration,qd\n100,50\n200,100\n300,150\n");
  {
    miqd::io::CsvWriter w(p, cols, miqd::io::CsvWriter::Mode::append);
    w.write_row({400, 7});
  }
  CHECK(text_of(p) == "iteration,qd\n100,50\n200,100\n300,150\n400,7\n");
  CHECK_THROWS_WITH_AS(miqd::io::CsvWriter(p, {"iteration", "coverage"}, miqd::io::CsvWriter::Mode::append),
                       doctest::Contains("different header"), miqd::FormatError);
  CHECK_THROWS_AS(miqd::io::truncate_csv(p, "evaluations", 1), miqd::FormatError);
  // Appending to a file that does not exist yet writes the header.
  fs::remove(p);
  {
    miqd::io::CsvWriter w(p, cols, miqd::io::CsvWriter::Mode::append);
    w.write_row({1, 2});
  }
  CHECK(text_of(p) == "iteration,qd\n1,2\n");
  CHECK_THROWS_AS(miqd::io::CsvWriter(p, {"a,b"}), miqd::ConfigError);
  CHECK_THROWS_AS(miqd::io::CsvWriter(fs::temp_directory_path() / "no_such_dir_miqd" / "x.csv", cols),
                  miqd::io::IoError);
  write_text(p, "iteration,qd\n");
  CHECK(miqd::io::read_csv(p).rows.empty());
  fs::remove(p);
}
