#include <doctest/doctest.h>

#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/npy.hpp>
#include <miqd/nn/team.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "../../examples/run/archive_files.hpp"

namespace fs = std::filesystem;

namespace {

std::string as_text(const std::vector<std::uint8_t>& b) { return {b.begin(), b.end()}; }

// The header the format's specification gives for a dict: magic, version 1.0, the dict's
// length as little-endian uint16, the dict padded with spaces to end in '\n' at a
// multiple of 64 bytes.
std::string spec_header(const std::string& dict) {
  std::string padded = dict;
  while ((10 + padded.size() + 1) % 64 != 0) padded += ' ';
  padded += '\n';
  return std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(padded.size() % 256) +
         static_cast<char>(padded.size() / 256) + padded;
}

}  // namespace

TEST_CASE("npy: header and little-endian data as the format specifies") {
  SUBCASE("2-D float32") {
    const std::vector<float> d = {1.0f, -2.5f, 3.0f, 0.0f, 1e-3f, 7.0f};
    const auto bytes = miqd::io::encode_npy(std::span<const float>(d), std::vector<std::size_t>{2, 3});
    const std::string header = spec_header("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }");
    REQUIRE(header.size() == 128);
    REQUIRE(bytes.size() == header.size() + 24);
    CHECK(as_text(bytes).substr(0, header.size()) == header);
    // -2.5f is 0xC0200000: stored least significant byte first.
    CHECK(bytes[128 + 4] == 0x00);
    CHECK(bytes[128 + 5] == 0x00);
    CHECK(bytes[128 + 6] == 0x20);
    CHECK(bytes[128 + 7] == 0xC0);
  }
  SUBCASE("1-D float64 is a Python 1-tuple") {
    const std::vector<double> d = {1.0, -std::numeric_limits<double>::infinity()};
    const auto bytes = miqd::io::encode_npy(std::span<const double>(d), std::vector<std::size_t>{2});
    const std::string header = spec_header("{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }");
    CHECK(as_text(bytes).substr(0, header.size()) == header);
    // 1.0 is 0x3FF0000000000000, -inf 0xFFF0000000000000.
    CHECK(bytes[header.size() + 7] == 0x3F);
    CHECK(bytes[header.size() + 6] == 0xF0);
    CHECK(bytes[header.size() + 15] == 0xFF);
    CHECK(bytes[header.size() + 14] == 0xF0);
  }
  SUBCASE("empty int64 and a long shape that needs a third 64-byte block") {
    const auto empty = miqd::io::encode_npy(std::span<const std::int64_t>(), std::vector<std::size_t>{0, 7});
    CHECK(as_text(empty) == spec_header("{'descr': '<i8', 'fortran_order': False, 'shape': (0, 7), }"));
    const std::vector<std::size_t> shape(24, 1);  // a 125-character dict
    const std::vector<std::int64_t> one = {-2};
    const auto bytes = miqd::io::encode_npy(std::span<const std::int64_t>(one), shape);
    CHECK(bytes.size() == 192 + 8);
    CHECK(bytes[192] == 0xFE);
    CHECK(bytes[199] == 0xFF);
  }
  SUBCASE("the data must fill the shape") {
    const std::vector<float> d(5);
    CHECK_THROWS_AS(miqd::io::encode_npy(std::span<const float>(d), std::vector<std::size_t>{2, 3}),
                    miqd::DimensionError);
  }
}

TEST_CASE("npy: write_npy replaces the file with the encoded bytes") {
  const fs::path p = fs::temp_directory_path() / "miqd_test_io_array.npy";
  const std::vector<float> d = {1, 2, 3};
  miqd::io::write_npy(p, std::span<const float>(d), {3});
  miqd::io::write_npy(p, std::span<const float>(d), {1, 3});
  CHECK(miqd::io::read_file(p) == miqd::io::encode_npy(std::span<const float>(d), std::vector<std::size_t>{1, 3}));
  // Three elements for a 2 x 2 shape: refused, and the file stays as it was.
  CHECK_THROWS_AS(miqd::io::write_npy(p, std::span<const float>(d), {2, 2}), miqd::DimensionError);
  CHECK(miqd::io::read_file(p) == miqd::io::encode_npy(std::span<const float>(d), std::vector<std::size_t>{1, 3}));
  fs::remove(p);
}

namespace {

// A small two-agent team (3 -> 4 -> 3 -> 2 and 5 -> 4 -> 3 -> 1) in a 3 x 4 grid: cells the
// descriptors name, teams drawn from a seeded stream.
struct Fixture {
  miqd::nn::TeamLayout layout = miqd::nn::TeamLayout::actors({3, 5}, {2, 1}, {4, 3});
  miqd::archive::Grid archive{miqd::archive::GridParams{.cells_per_dim = {3, 4}, .lower = {-1, 0}, .upper = {2, 4}},
                              layout.num_parameters()};
  Fixture() {
    miqd::Rng rng(11);
    const std::vector<float> descriptors = {-0.5f, 0.5f, 1.5f, 3.5f, 0.2f, 2.2f, 1.9f, 0.1f, -0.9f, 3.9f};
    const std::size_t n = descriptors.size() / 2, p = layout.num_parameters();
    std::vector<float> teams(n * p);
    std::vector<double> fitness;
    for (std::size_t j = 0; j < n; ++j) {
      miqd::nn::init_team_uniform_fan_in(layout, std::span<float>(teams.data() + j * p, p), rng, 2.0);
      fitness.push_back(10.0 * static_cast<double>(j) - 17.25);
    }
    archive.add(teams, fitness, descriptors);
  }
};

}  // namespace

TEST_CASE("archive files: the arrays and archive.json a run folder holds") {
  Fixture f;
  const fs::path dir = fs::temp_directory_path() / "miqd_test_io_archive";
  fs::remove_all(dir);
  run::write_archive_folder(dir, f.archive, f.layout, {"coop-point", "map-elites", 5, 9, 99, {"x", "y"}});
  const std::size_t header = 128;  // every dict here needs two 64-byte blocks
  // fitnesses: 12 doubles; descriptors and centroids: 12 x 2 floats; cells: the 5 occupied
  // cells as int64; solutions: 5 x team floats.
  CHECK(fs::file_size(dir / "fitnesses.npy") == header + 12 * 8);
  CHECK(fs::file_size(dir / "descriptors.npy") == header + 24 * 4);
  CHECK(fs::file_size(dir / "centroids.npy") == header + 24 * 4);
  CHECK(fs::file_size(dir / "cells.npy") == header + 5 * 8);
  CHECK(fs::file_size(dir / "solutions.npy") == header + 5 * f.layout.num_parameters() * 4);
  const auto json = miqd::io::read_file(dir / "archive.json");
  const std::string text(json.begin(), json.end());
  CHECK(text.find("\"kind\": \"grid\"") != std::string::npos);
  CHECK(text.find("\"cells_per_dim\": [3, 4]") != std::string::npos);
  CHECK(text.find("\"lower\": [-1, 0]") != std::string::npos);
  CHECK(text.find("\"sizes\": [5, 4, 3, 1], \"activations\": [\"relu\", \"relu\", \"tanh\"]") != std::string::npos);
  CHECK(text.find("\"miqd_version\": \"" MIQD_VERSION_STRING "\"") != std::string::npos);
  fs::remove_all(dir);

  const miqd::archive::Cvt cvt({.num_cells = 6, .dims = 3, .num_samples = 600, .seed = 2}, 4);
  run::write_archive_folder(dir, cvt, miqd::nn::TeamLayout::actors({1}, {1}, {}), {});
  const auto c = miqd::io::read_file(dir / "centroids.npy");
  REQUIRE(c.size() == header + 18 * 4);
  CHECK(std::memcmp(c.data() + header, cvt.tessellation().centroids().data(), 18 * 4) == 0);
  fs::remove_all(dir);
}

// Writes the folder that tests/python/check_archive_numpy.py reads with numpy: the archive
// files, observations per agent and the actions nn::TeamPolicy computes for every elite
// (elites in increasing cell order, as in cells.npy). Runs only when the script asks.
TEST_CASE("archive files: fixture for the numpy check") {
  const char* where = std::getenv("MIQD_ARCHIVE_FIXTURE");
  if (where == nullptr) return;
  Fixture f;
  const fs::path dir = where;
  fs::remove_all(dir);
  run::write_archive_folder(dir / "archive", f.archive, f.layout, {"coop-point", "map-elites", 5, 9, 99, {"x", "y"}});
  std::vector<std::size_t> cells(f.archive.occupied_cells().begin(), f.archive.occupied_cells().end());
  std::sort(cells.begin(), cells.end());
  constexpr std::size_t kObservations = 16;
  miqd::Rng rng(3);
  for (std::size_t a = 0; a < f.layout.num_agents(); ++a) {
    const std::size_t in = f.layout.agent(a).input_size(), out = f.layout.agent(a).output_size();
    std::vector<float> obs(kObservations * in), actions;
    for (auto& x : obs) x = static_cast<float>(3.0 * rng.normal());
    for (const std::size_t cell : cells) {
      miqd::nn::TeamPolicy<float> policy(f.layout, f.archive.solution(cell));
      for (std::size_t i = 0; i < kObservations; ++i) {
        std::vector<float> act(out);
        policy.act(a, std::span<const float>(obs.data() + i * in, in), act);
        actions.insert(actions.end(), act.begin(), act.end());
      }
    }
    miqd::io::write_npy(dir / ("observations_" + std::to_string(a) + ".npy"), std::span<const float>(obs),
                        {kObservations, in});
    miqd::io::write_npy(dir / ("actions_" + std::to_string(a) + ".npy"), std::span<const float>(actions),
                        {cells.size(), kObservations, out});
  }
}
