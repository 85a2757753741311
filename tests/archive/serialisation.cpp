#include <doctest/doctest.h>

#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/record.hpp>

#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "support/seed.hpp"

using miqd::archive::Cvt;
using miqd::archive::CvtParams;
using miqd::archive::Grid;
using miqd::archive::GridParams;

namespace {

template <class A>
void fill(A& a, miqd::Rng& rng, std::size_t n) {
  const std::size_t s = a.solution_size(), d = a.descriptor_size();
  std::vector<float> sol(n * s), desc(n * d);
  std::vector<double> fit(n);
  for (auto& x : sol) x = static_cast<float>(rng.normal());
  for (auto& x : desc) x = static_cast<float>(rng.uniform(-0.1, 1.1));
  for (auto& x : fit) x = rng.normal();
  a.add(sol, fit, desc);
}

// Everything observable about an archive's contents.
template <class A>
std::string snapshot(const A& a) {
  std::ostringstream os;
  for (const auto& e : a.elites()) {
    os << e.cell << ':' << e.fitness;
    for (float x : e.descriptor) os << ',' << x;
    for (float x : e.solution) os << ';' << x;
    os << '\n';
  }
  return os.str();
}

template <class A>
std::string bytes_of(const A& a) {
  std::ostringstream os(std::ios::binary);
  a.write(os);
  return os.str();
}

}  // namespace

TEST_CASE("Archive file: grid and CVT round trips keep every elite") {
  miqd::Rng rng(miqd::test::seed());
  Grid g(GridParams{.cells_per_dim = {5, 7}, .lower = {-0.5, 0.0}, .upper = {1.0, 2.0}}, 13);
  fill(g, rng, 60);
  const std::string bytes = bytes_of(g);
  std::istringstream is(bytes, std::ios::binary);
  const Grid back = Grid::read(is);
  CHECK(back.size() == g.size());
  CHECK(back.tessellation() == g.tessellation());
  CHECK(snapshot(back) == snapshot(g));
  CHECK(bytes_of(back) == bytes);
  for (float q : {0.0f, 0.3f, 0.9f}) {
    const std::vector<float> d{q, 2.0f * q};
    CHECK(back.nearest(d, 7) == g.nearest(d, 7));
  }

  Cvt c(CvtParams{.num_cells = 20, .dims = 3, .num_samples = 500, .seed = 9}, 4);
  fill(c, rng, 40);
  std::istringstream cs(bytes_of(c), std::ios::binary);
  Cvt other(CvtParams{.num_cells = 20, .dims = 3, .num_samples = 500, .seed = 9}, 4);
  fill(other, rng, 5);
  other.load(cs);
  CHECK(snapshot(other) == snapshot(c));
  CHECK(other.tessellation() == c.tessellation());
  // Inserting after a load works as in the original.
  miqd::Rng r1 = rng, r2 = rng;
  fill(c, r1, 10);
  fill(other, r2, 10);
  CHECK(snapshot(other) == snapshot(c));
  const std::vector<float> q{0.5f, 0.5f, 0.5f};
  CHECK(other.nearest(q, 5) == c.nearest(q, 5));
}

TEST_CASE("Archive file: truncated or corrupted streams are rejected, archive unchanged") {
  miqd::Rng rng(miqd::test::seed() + 3);
  Grid source(GridParams{.cells_per_dim = {4, 4}}, 6);
  fill(source, rng, 30);
  const std::string bytes = bytes_of(source);
  Grid target(GridParams{.cells_per_dim = {4, 4}}, 6);
  fill(target, rng, 5);
  const std::string before = snapshot(target);
  REQUIRE(before != snapshot(source));

  // Every truncation, from the empty stream to one byte short.
  for (std::size_t len = 0; len < bytes.size(); len += (len < 128 ? 1 : 37)) {
    std::istringstream is(bytes.substr(0, len), std::ios::binary);
    CHECK_THROWS_AS(target.load(is), miqd::FormatError);
  }
  {
    std::istringstream is(bytes.substr(0, bytes.size() - 1), std::ios::binary);
    CHECK_THROWS_AS(target.load(is), miqd::FormatError);
  }
  // Single flipped bytes: magic, header, body (a solution), final checksum.
  for (std::size_t pos : {std::size_t{0}, std::size_t{9}, std::size_t{30}, bytes.size() / 2,
                          bytes.size() - 20, bytes.size() - 1}) {
    std::string bad = bytes;
    bad[pos] = static_cast<char>(bad[pos] ^ 0x10);
    std::istringstream is(bad, std::ios::binary);
    CHECK_THROWS_AS(target.load(is), miqd::FormatError);
  }
  CHECK(snapshot(target) == before);

  // A good stream then loads.
  std::istringstream good(bytes, std::ios::binary);
  target.load(good);
  CHECK(snapshot(target) == snapshot(source));
}

TEST_CASE("Archive file: a CVT header claiming 2^32 x 1024 centroids fails as truncated, allocating nothing") {
  // A record whose checksum is right but whose header lies (a fuzzer finds such inputs: it
  // learns the CRC from the comparison): the reader must see that the payload cannot hold
  // the centroids before it allocates 16 TiB for them.
  miqd::io::RecordWriter w("archive", Cvt::format_version);
  w.put(static_cast<std::uint32_t>(miqd::archive::CvtTessellation::kind_tag));
  w.put<std::uint64_t>(1);                      // solution size
  w.put<std::uint64_t>(std::uint64_t{1} << 32);  // cells
  w.put<std::uint64_t>(1024);                    // dims
  w.put<std::uint64_t>(std::uint64_t{1} << 32);  // samples
  w.put<std::uint64_t>(1);                       // k-means iterations
  w.put<std::uint64_t>(7);                       // seed
  w.put_array(std::span<const double>(std::vector<double>(2 * 1024, 0.0)));
  w.put_array(std::span<const float>(std::vector<float>(1024, 0.5f)));
  std::ostringstream os(std::ios::binary);
  w.write(os);
  std::istringstream is(os.str(), std::ios::binary);
  try {
    (void)Cvt::read(is);
    FAIL("a CVT header claiming more centroids than the record holds was accepted");
  } catch (const miqd::FormatError& e) {
    CHECK(std::string(e.what()).find("record 'archive': truncated: 4398046511104 elements") != std::string::npos);
  }
}

TEST_CASE("Archive: cells x solution size overflowing std::size_t is a ConfigError, not a wrap") {
  // 2^32 cells of 2^32 floats: the product wraps to 0 in 64 bits.
  CHECK_THROWS_AS(Grid(GridParams{.cells_per_dim = {65536, 65536}}, std::size_t{1} << 32), miqd::ConfigError);
}

TEST_CASE("Archive file: wrong shapes and kinds are rejected") {
  miqd::Rng rng(miqd::test::seed() + 4);
  Grid g(GridParams{.cells_per_dim = {4, 4}}, 6);
  fill(g, rng, 10);
  const std::string bytes = bytes_of(g);
  Grid other_size(GridParams{.cells_per_dim = {4, 4}}, 7);
  Grid other_shape(GridParams{.cells_per_dim = {2, 8}}, 6);
  std::istringstream a(bytes, std::ios::binary), b(bytes, std::ios::binary),
      c(bytes, std::ios::binary);
  CHECK_THROWS_AS(other_size.load(a), miqd::DimensionError);
  CHECK_THROWS_AS(other_shape.load(b), miqd::DimensionError);
  CHECK(other_size.empty());
  CHECK_THROWS_AS((void)Cvt::read(c), miqd::FormatError);  // a grid file is not a CVT file
  std::istringstream junk(std::string(200, 'x'), std::ios::binary);
  CHECK_THROWS_AS((void)Grid::read(junk), miqd::FormatError);
}
