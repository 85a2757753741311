// Writes the seed corpus of the fuzz targets: valid files produced by the library's own
// writers, and truncated copies of them. Run once per format change; the output is
// committed under tests/fuzz/corpus/<target>/.
//   make_corpus <tests/fuzz/corpus>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/checkpoint.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/mlp.hpp>
#include <miqd/nn/serialize.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace {

void put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}

// The file itself, and copies cut to half and to all but its last byte.
void put_with_truncations(const fs::path& dir, const std::string& name, const std::string& bytes) {
  put(dir, name, bytes);
  put(dir, name + "-half", bytes.substr(0, bytes.size() / 2));
  if (!bytes.empty()) put(dir, name + "-short", bytes.substr(0, bytes.size() - 1));
}

std::string text(const std::vector<std::uint8_t>& v) { return {v.begin(), v.end()}; }

template <class A>
std::string archive_bytes(A a, std::size_t n, miqd::Rng& rng) {
  std::vector<float> sol(n * a.solution_size()), desc(n * a.descriptor_size());
  std::vector<double> fit(n);
  for (auto& x : sol) x = static_cast<float>(rng.normal());
  for (auto& x : desc) x = static_cast<float>(rng.uniform(0.0, 1.0));
  for (auto& x : fit) x = rng.normal();
  a.add(sol, fit, desc);
  std::ostringstream os;
  a.write(os);
  return os.str();
}

template <class T>
void networks(const fs::path& dir, const std::string& tag) {
  miqd::nn::Mlp<T> net({3, 4, 2}, {miqd::nn::Activation::tanh, miqd::nn::Activation::identity});
  std::vector<T> p(net.num_parameters());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<T>(0.1 * static_cast<double>(i) - 1.0);
  net.set_parameters(std::span<const T>(p));
  std::ostringstream os;
  miqd::nn::save(os, net);
  put_with_truncations(dir, "mlp-" + tag, os.str());
  miqd::nn::Adam<T> adam(net.num_parameters(), {.lr = 0.01});
  std::vector<T> g(p.size(), T(0.5));
  adam.step(net.parameter_span(), Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>(g.data(), static_cast<Eigen::Index>(g.size())));
  std::ostringstream oa;
  miqd::nn::save(oa, adam);
  put_with_truncations(dir, "adam-" + tag, oa.str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_corpus <corpus folder>\n");
    return 2;
  }
  const fs::path root = argv[1];
  miqd::Rng rng(7);

  miqd::io::Checkpoint ck;
  put_with_truncations(root / "checkpoint", "empty", text(miqd::io::encode_checkpoint(ck)));
  miqd::io::BinaryWriter w;
  w.put<std::uint64_t>(12);
  w.put_vector(std::vector<double>{1.5, -2.0});
  w.put_string("halfcheetah-2x3");
  w.put(true);
  ck.set("loop", w.take());
  ck.set("rng", std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6, 7, 8});
  put_with_truncations(root / "checkpoint", "two-sections", text(miqd::io::encode_checkpoint(ck)));

  using miqd::archive::Cvt;
  using miqd::archive::Grid;
  put_with_truncations(root / "archive", "grid-empty", archive_bytes(Grid({.cells_per_dim = {3, 2}}, 2), 0, rng));
  put_with_truncations(root / "archive", "grid-4x4", archive_bytes(Grid({.cells_per_dim = {4, 4}}, 3), 10, rng));
  put_with_truncations(root / "archive", "cvt-8",
                       archive_bytes(Cvt({.num_cells = 8, .dims = 2, .num_samples = 64, .kmeans_iterations = 3}, 2),
                                     6, rng));

  // Found by fuzz_archive: a CVT header claiming 2^32 cells of 1024 dimensions made the
  // reader allocate 16 TiB of centroids up front. Here with a valid checksum (a fuzzer
  // learns it from the comparison), so only the size check before allocating stops it.
  miqd::io::RecordWriter huge("archive", Cvt::format_version);
  huge.put(static_cast<std::uint32_t>(miqd::archive::CvtTessellation::kind_tag));
  for (const std::uint64_t v : {std::uint64_t{1}, std::uint64_t{1} << 32, std::uint64_t{1024}, std::uint64_t{1} << 32,
                                std::uint64_t{1}, std::uint64_t{7}})
    huge.put(v);  // solution size, cells, dims, samples, k-means iterations, seed
  huge.put_array(std::span<const double>(std::vector<double>(2 * 1024, 0.0)));
  const auto huge_bytes = huge.framed();
  put(root / "archive", "cvt-huge-header", std::string(huge_bytes.begin(), huge_bytes.end()));

  networks<float>(root / "network", "float");
  networks<double>(root / "network", "double");

  const fs::path cfg = root / "config";
  put_with_truncations(cfg, "full.json",
                       R"({"task": "ant-4x2", "algo": "pga-me", "seed": 3, "iterations": 10, "batch": 4,)"
                       R"( "init-teams": 8, "episode-length": 100, "threads": 2, "archive": "cvt:64",)"
                       R"( "out": "runs/a \"b\"", "checkpoint-every": 5, "resume": true})");
  put(cfg, "small.json", R"({"seed": 1, "archive": "grid:8x8"})");
  put(cfg, "flag-archive", "archive=grid:8x4x2");
  put(cfg, "flag-threads", "threads=2");
  put(cfg, "flag-cvt", "archive=cvt:128");
  std::printf("wrote the seed corpus under %s\n", root.string().c_str());
  return 0;
}
