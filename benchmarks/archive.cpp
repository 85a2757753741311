// Archive kernels: batch insertion (paper eq. 4), uniform sampling and k-nearest elites, for
// a 32x32 grid and a 1024-cell CVT, beside a plain-memcpy reference that copies the same
// accepted solutions into the same cells (the memory floor of an insert).
//
// The "pyribs case" repeats the measurement made on the Python peer (pyribs 0.8.3
// GridArchive.add: 32x32 grid, 2-D descriptors, 1500-float solutions, batches of 256 with
// random fitness): 0.54-0.97 M inserts/s in float64 and 0.75-1.44 M/s in float32 once full,
// 0.50-0.85 M/s over all 600 batches (shared/facts/machine-performance.md, row 4). The
// summary printed after the run divides our rates by those figures and our copy rate by
// the memcpy reference's.
#include <benchmark/benchmark.h>

#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/rng.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <numeric>
#include <string>
#include <vector>

namespace {

using miqd::archive::Cvt;
using miqd::archive::CvtParams;
using miqd::archive::Grid;
using miqd::archive::GridParams;
using miqd::archive::InsertStatus;

constexpr std::size_t kBatch = 256;
constexpr std::size_t kBatches = 600;  // as the pyribs measurement

// Random candidates: one solution buffer shared by every batch (its content does not matter
// to the archive) and per-batch fitness and descriptors.
struct Stream {
  std::vector<float> solutions;
  std::vector<double> fitness;      // kBatches x kBatch
  std::vector<float> descriptors;   // kBatches x kBatch x 2
  explicit Stream(std::size_t solution_size, std::uint64_t seed = 1) {
    miqd::Rng rng(seed);
    solutions.resize(kBatch * solution_size);
    for (auto& x : solutions) x = static_cast<float>(rng.normal());
    fitness.resize(kBatches * kBatch);
    for (auto& f : fitness) f = rng.uniform();
    descriptors.resize(kBatches * kBatch * 2);
    for (auto& d : descriptors) d = static_cast<float>(rng.uniform());
  }
  std::span<const double> fit(std::size_t b) const {
    return std::span<const double>(fitness).subspan((b % kBatches) * kBatch, kBatch);
  }
  std::span<const float> desc(std::size_t b) const {
    return std::span<const float>(descriptors).subspan((b % kBatches) * kBatch * 2, kBatch * 2);
  }
};

Grid make_grid(std::size_t solution_size) {
  return Grid(GridParams{.cells_per_dim = {32, 32}, .lower = {}, .upper = {}}, solution_size);
}

const miqd::archive::CvtTessellation& cvt_1024() {
  // Built once per process (50,000 samples as QDax / PGA-ME) and copied into each archive.
  static const miqd::archive::CvtTessellation t(
      CvtParams{.num_cells = 1024, .dims = 2, .lower = {}, .upper = {}, .num_samples = 50000,
                .kmeans_iterations = 30, .seed = 1});
  return t;
}

template <class A>
void fill(A& archive, const Stream& s) {
  std::vector<InsertStatus> status(kBatch);
  for (std::size_t b = 0; b < kBatches; ++b) archive.add(s.solutions, s.fit(b), s.desc(b), status);
}

// 600 batches from an empty archive, as pyribs' "over all 600 batches" figure.
void BM_GridInsert_600Batches(benchmark::State& state) {
  const auto solution_size = static_cast<std::size_t>(state.range(0));
  const Stream s(solution_size);
  Grid archive = make_grid(solution_size);
  std::vector<InsertStatus> status(kBatch);
  for (auto _ : state) {
    archive.clear();
    for (std::size_t b = 0; b < kBatches; ++b) {
      archive.add(s.solutions, s.fit(b), s.desc(b), status);
    }
    benchmark::DoNotOptimize(archive.size());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatches * kBatch));
}

// Archive full after warm-up, then batches of random fitness (pyribs' "once full" figure).
template <class A>
void insert_full(benchmark::State& state, A archive, const Stream& s) {
  fill(archive, s);
  std::vector<InsertStatus> status(kBatch);
  std::size_t b = 0;
  miqd::Rng rng(7);
  std::vector<double> fitness(kBatch);
  for (auto _ : state) {
    // Fresh random fitness each batch, so some candidates keep improving.
    state.PauseTiming();
    for (auto& f : fitness) f = rng.uniform();
    state.ResumeTiming();
    archive.add(s.solutions, fitness, s.desc(b++), status);
    benchmark::DoNotOptimize(status.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
  state.counters["fill"] = static_cast<double>(archive.size()) / static_cast<double>(archive.capacity());
}

void BM_GridInsert_Full(benchmark::State& state) {
  const auto solution_size = static_cast<std::size_t>(state.range(0));
  const Stream s(solution_size);
  insert_full(state, make_grid(solution_size), s);
}

void BM_CvtInsert_Full(benchmark::State& state) {
  const auto solution_size = static_cast<std::size_t>(state.range(0));
  const Stream s(solution_size);
  insert_full(state, Cvt(cvt_1024(), solution_size), s);
}

// Every candidate improves: 256 distinct cells per batch and rising fitness, so each add
// copies 256 whole solutions. Bytes processed = bytes of accepted solutions copied.
struct AllImprove {
  std::vector<float> descriptors;  // 4 batches x 256 distinct cells covering the grid
  explicit AllImprove(std::uint64_t seed) {
    std::vector<std::size_t> cells(1024);
    std::iota(cells.begin(), cells.end(), std::size_t{0});
    miqd::Rng rng(seed);
    std::shuffle(cells.begin(), cells.end(), rng);
    descriptors.resize(1024 * 2);
    for (std::size_t i = 0; i < 1024; ++i) {
      descriptors[i * 2] = (static_cast<float>(cells[i] / 32) + 0.5f) / 32.0f;
      descriptors[i * 2 + 1] = (static_cast<float>(cells[i] % 32) + 0.5f) / 32.0f;
    }
  }
  std::span<const float> desc(std::size_t b) const {
    return std::span<const float>(descriptors).subspan((b % 4) * kBatch * 2, kBatch * 2);
  }
};

void BM_GridInsert_AllImprove(benchmark::State& state) {
  const auto solution_size = static_cast<std::size_t>(state.range(0));
  const Stream s(solution_size);
  const AllImprove pattern(3);
  Grid archive = make_grid(solution_size);
  std::vector<InsertStatus> status(kBatch);
  std::vector<double> fitness(kBatch, 0.0);
  std::size_t b = 0;
  for (auto _ : state) {
    for (auto& f : fitness) f = static_cast<double>(b + 1);
    const auto counts = archive.add(s.solutions, fitness, pattern.desc(b), status);
    if (b >= 4 && counts.improved != kBatch) state.SkipWithError("not every candidate improved");
    ++b;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * kBatch * solution_size * sizeof(float)));
}

// The floor: memcpy the same 256 solutions into the same cells of a plain array.
void BM_MemcpyReference(benchmark::State& state) {
  const auto solution_size = static_cast<std::size_t>(state.range(0));
  const Stream s(solution_size);
  const AllImprove pattern(3);
  std::vector<float> store(1024 * solution_size, 0.0f);
  const Grid grid = make_grid(1);
  std::vector<std::size_t> cells(1024);
  for (std::size_t i = 0; i < 1024; ++i) {
    cells[i] = grid.cell_of(std::span<const float>(pattern.descriptors).subspan(i * 2, 2));
  }
  std::size_t b = 0;
  for (auto _ : state) {
    const std::size_t* c = cells.data() + (b++ % 4) * kBatch;
    for (std::size_t i = 0; i < kBatch; ++i) {
      std::memcpy(store.data() + c[i] * solution_size, s.solutions.data() + i * solution_size,
                  solution_size * sizeof(float));
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
  state.SetBytesProcessed(
      static_cast<std::int64_t>(state.iterations() * kBatch * solution_size * sizeof(float)));
}

template <class A>
void sample(benchmark::State& state, const A& archive) {
  miqd::Rng rng(11);
  std::vector<std::size_t> out(kBatch);
  for (auto _ : state) {
    archive.sample(rng, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kBatch));
}

void BM_GridSample(benchmark::State& state) {
  const Stream s(1);
  Grid archive = make_grid(1);
  fill(archive, s);
  sample(state, archive);
}

void BM_CvtSample(benchmark::State& state) {
  const Stream s(1);
  Cvt archive(cvt_1024(), 1);
  fill(archive, s);
  sample(state, archive);
}

template <class A>
void nearest(benchmark::State& state, const A& archive) {
  const auto k = static_cast<std::size_t>(state.range(0));
  miqd::Rng rng(13);
  std::vector<float> queries(2 * 1024);
  for (auto& q : queries) q = static_cast<float>(rng.uniform());
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = archive.nearest(std::span<const float>(queries).subspan((i++ % 1024) * 2, 2), k);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.counters["elites"] = static_cast<double>(archive.size());
}

void BM_GridNearest(benchmark::State& state) {
  const Stream s(1);
  Grid archive = make_grid(1);
  fill(archive, s);
  nearest(state, archive);
}

void BM_CvtNearest(benchmark::State& state) {
  const Stream s(1);
  Cvt archive(cvt_1024(), 1);
  fill(archive, s);
  nearest(state, archive);
}

void BM_CvtCellOf(benchmark::State& state) {
  const auto& t = cvt_1024();
  const Stream s(1);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t.cell_of(s.desc(0).subspan((i++ % kBatch) * 2, 2)));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void BM_CvtBuild(benchmark::State& state) {
  for (auto _ : state) {
    miqd::archive::CvtTessellation t(CvtParams{.num_cells = 1024, .dims = 2, .lower = {},
                                               .upper = {}, .num_samples = 50000,
                                               .kmeans_iterations = 30, .seed = 2});
    benchmark::DoNotOptimize(t.centroids().data());
  }
}

BENCHMARK(BM_GridInsert_600Batches)->Arg(1500)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GridInsert_Full)->Arg(1500)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CvtInsert_Full)->Arg(1500)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GridInsert_AllImprove)->Arg(1500)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MemcpyReference)->Arg(1500)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GridSample);
BENCHMARK(BM_CvtSample);
BENCHMARK(BM_GridNearest)->Arg(1)->Arg(10);
BENCHMARK(BM_CvtNearest)->Arg(1)->Arg(10);
BENCHMARK(BM_CvtCellOf);
BENCHMARK(BM_CvtBuild)->Iterations(1)->Unit(benchmark::kMillisecond);

// Console output plus a record of each run's rates, for the summary.
class Recorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      if (r.error_occurred || r.run_type != Run::RT_Iteration) continue;
      const auto items = r.counters.find("items_per_second");
      const auto bytes = r.counters.find("bytes_per_second");
      if (items != r.counters.end()) items_[r.benchmark_name()] = items->second.value;
      if (bytes != r.counters.end()) bytes_[r.benchmark_name()] = bytes->second.value;
    }
  }
  double items(const std::string& n) const { return items_.count(n) ? items_.at(n) : 0.0; }
  double bytes(const std::string& n) const { return bytes_.count(n) ? bytes_.at(n) : 0.0; }

 private:
  std::map<std::string, double> items_, bytes_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Recorder rec;
  benchmark::RunSpecifiedBenchmarks(&rec);
  benchmark::Shutdown();

  std::printf("\nSummary (ratios; pyribs 0.8.3 GridArchive.add on this machine kind, same case)\n");
  const auto vs_pyribs = [&](const char* name, const char* label, double lo, double hi) {
    const double r = rec.items(name);
    if (r <= 0) return;
    std::printf("  %-44s %8.2f M cand/s = %5.1f-%5.1fx pyribs (%.2f-%.2f M/s)\n", label, r / 1e6,
                r / (hi * 1e6), r / (lo * 1e6), lo, hi);
  };
  vs_pyribs("BM_GridInsert_Full/1500", "grid 32x32, 1500 floats, full, random fitness", 0.54, 1.44);
  vs_pyribs("BM_GridInsert_600Batches/1500", "grid 32x32, 1500 floats, 600 batches from empty",
            0.50, 0.85);
  vs_pyribs("BM_GridInsert_AllImprove/1500", "grid 32x32, 1500 floats, every candidate improves",
            0.255, 0.669);
  vs_pyribs("BM_CvtInsert_Full/1500", "CVT 1024 cells, 1500 floats, full (pyribs grid figure)",
            0.54, 1.44);
  std::printf("  (rates use CPU time; on a loaded machine the wall time is longer)\n");
  for (const char* n : {"1500", "10000"}) {
    const double ours = rec.bytes(std::string("BM_GridInsert_AllImprove/") + n);
    const double ref = rec.bytes(std::string("BM_MemcpyReference/") + n);
    if (ours > 0 && ref > 0) {
      std::printf("  all-improve insert, %5s floats: %6.1f GB/s of accepted solutions copied, "
                  "memcpy reference %6.1f GB/s: %.2f of the floor\n",
                  n, ours / 1e9, ref / 1e9, ours / ref);
    }
  }
  return 0;
}
