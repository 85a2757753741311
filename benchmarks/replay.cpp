// Batch draws from the replay buffer: ReplayBuffer::sample against a reference that copies
// the same slots column by column through Eigen with no prefetching (the library's code
// before it requested each slot's columns ahead of the copies), on a HalfCheetah 2x3
// layout (S = 17, O = 24, A = 6, F = FD = 2: 98 floats a transition), batches of 256.
//
// Two buffer sizes: 30,000 transitions (about 12 MB, the size bench_iteration_phases'
// short runs reach) and 1,000,000 (392 MB, a full buffer of a paper-length run, where
// nearly every column is a cache miss). The summary divides the reference's time per
// batch by the library's, on the same buffer and slots.
#include <benchmark/benchmark.h>

#include <miqd/core/rng.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

namespace {

using miqd::rl::Batch;
using miqd::rl::ReplayBuffer;
using miqd::rl::ReplayBufferLayout;

constexpr std::size_t kBatch = 256;
constexpr std::size_t kEpisode = 1000;

const ReplayBufferLayout kLayout{.state_size = 17, .observation_size = 24, .action_size = 6,
                                 .feature_size = 2, .fragment_descriptor_size = 2,
                                 .episode_descriptor_size = 0};

// One full buffer per size, filled with distinct random episodes, kept for the whole run.
const ReplayBuffer<float>& buffer(std::size_t size) {
  static std::map<std::size_t, std::unique_ptr<ReplayBuffer<float>>> made;
  auto& b = made[size];
  if (!b) {
    b = std::make_unique<ReplayBuffer<float>>(kLayout, size);
    const auto T = static_cast<Eigen::Index>(kEpisode);
    for (std::size_t e = 0; e < size / kEpisode; ++e) {
      const Eigen::MatrixXf s = Eigen::MatrixXf::Random(17, T), o = Eigen::MatrixXf::Random(24, T);
      const Eigen::MatrixXf u = Eigen::MatrixXf::Random(6, T), r = Eigen::MatrixXf::Random(1, T);
      const Eigen::MatrixXf done = Eigen::MatrixXf::Zero(1, T), phi = Eigen::MatrixXf::Random(2, T);
      const Eigen::MatrixXf fd = Eigen::MatrixXf::Random(2, T);
      const Eigen::VectorXf ed(0);
      b->add_episode(s, o, u, r, s, o, done, phi, fd, ed);
    }
  }
  return *b;
}

void BM_Sample(benchmark::State& state) {
  const auto& b = buffer(static_cast<std::size_t>(state.range(0)));
  miqd::Rng rng(7);
  Batch<float> batch;
  for (auto _ : state) {
    b.sample(batch, kBatch, rng);
    benchmark::DoNotOptimize(batch.states.data());
  }
}

// The same slots (the same stream), gathered column by column through Eigen's views.
void BM_Reference(benchmark::State& state) {
  const auto& b = buffer(static_cast<std::size_t>(state.range(0)));
  miqd::Rng rng(7);
  Batch<float> batch;
  for (auto _ : state) {
    batch.resize(kLayout, kBatch);
    for (std::size_t j = 0; j < kBatch; ++j) batch.slots[j] = static_cast<std::size_t>(rng.uniform_int(b.size()));
    for (std::size_t j = 0; j < kBatch; ++j) {
      const auto c = static_cast<Eigen::Index>(j), slot = static_cast<Eigen::Index>(batch.slots[j]);
      batch.states.col(c) = b.states().col(slot);
      batch.observations.col(c) = b.observations().col(slot);
      batch.actions.col(c) = b.actions().col(slot);
      batch.rewards.col(c) = b.rewards().col(slot);
      batch.next_states.col(c) = b.next_states().col(slot);
      batch.next_observations.col(c) = b.next_observations().col(slot);
      batch.dones.col(c) = b.dones().col(slot);
      batch.features.col(c) = b.features().col(slot);
      batch.fragment_descriptors.col(c) = b.fragment_descriptors().col(slot);
    }
    benchmark::DoNotOptimize(batch.states.data());
  }
}

// Records each run's real time per batch for the summary.
class Summary : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration) seconds_[r.benchmark_name()] = r.GetAdjustedRealTime() * 1e-6;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print() const {
    std::printf("\nBatch of %zu from a full buffer (same slots): reference / ReplayBuffer::sample\n", kBatch);
    for (const char* size : {"30000", "1000000"}) {
      const auto ours = seconds_.find(std::string("replay/sample/") + size + "/real_time");
      const auto ref = seconds_.find(std::string("replay/reference/") + size + "/real_time");
      if (ours == seconds_.end() || ref == seconds_.end()) continue;
      std::printf("  %8s transitions: sample %7.1f us, reference %7.1f us, %.2fx\n", size, ours->second * 1e6,
                  ref->second * 1e6, ref->second / ours->second);
    }
  }

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace

BENCHMARK(BM_Sample)->Name("replay/sample")->Arg(30000)->Arg(1000000)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Reference)->Name("replay/reference")->Arg(30000)->Arg(1000000)->UseRealTime()->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Summary summary;
  benchmark::RunSpecifiedBenchmarks(&summary);
  summary.print();
  benchmark::Shutdown();
  return 0;
}
