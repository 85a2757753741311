// A checkpoint of a loop whose state is mostly one replay buffer, on a HalfCheetah 2x3
// layout (98 floats a transition): 100,000 transitions (39 MB) and 1,000,000 (392 MB, the
// full buffer of a paper-length MIQD run, saved every --checkpoint-every iterations).
//
// Three ways, each writing checkpoint.bin (and keeping checkpoint.bin.prev) in a scratch
// folder under the system's temporary directory, fsync included:
// - copied: the reference, how miqd-run saved before: the state is sized into a
//   ByteCounter, saved into a ByteOutput of that size, set as the "loop" section and written
//   with write_checkpoint(), which reads the previous file back to check it before keeping
//   it as .prev;
// - streamed: what miqd-run does: one CheckpointWriter for the run, the loop a
//   StreamedSection written straight into the file, and the writer's own last file kept as
//   .prev on its stamp;
// - streamed, checked: streamed, by a fresh writer each time, so the previous file is read
//   back and checked as in the reference (the share of the stamp alone).
// The summary divides the reference's time per checkpoint by each of the others'.
#include <benchmark/benchmark.h>

#include <miqd/io/binary.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/checkpoint.hpp>
#include <miqd/io/record.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using miqd::rl::ReplayBuffer;
using miqd::rl::ReplayBufferLayout;

constexpr std::size_t kEpisode = 1000;

const ReplayBufferLayout kLayout{.state_size = 17, .observation_size = 24, .action_size = 6,
                                 .feature_size = 2, .fragment_descriptor_size = 2,
                                 .episode_descriptor_size = 0};

/// The loop's state: a full replay buffer, and 2 MB of networks and optimisers.
struct State {
  explicit State(std::size_t size) : buffer(kLayout, size), networks(std::size_t{1} << 19) {
    const auto T = static_cast<Eigen::Index>(kEpisode);
    for (std::size_t e = 0; e < size / kEpisode; ++e) {
      const Eigen::MatrixXf s = Eigen::MatrixXf::Random(17, T), o = Eigen::MatrixXf::Random(24, T);
      const Eigen::MatrixXf u = Eigen::MatrixXf::Random(6, T), r = Eigen::MatrixXf::Random(1, T);
      const Eigen::MatrixXf done = Eigen::MatrixXf::Zero(1, T), phi = Eigen::MatrixXf::Random(2, T);
      const Eigen::MatrixXf fd = Eigen::MatrixXf::Random(2, T);
      const Eigen::VectorXf ed(0);
      buffer.add_episode(s, o, u, r, s, o, done, phi, fd, ed);
    }
    for (std::size_t i = 0; i < networks.size(); ++i) networks[i] = static_cast<float>(i % 977) * 1e-3F;
  }

  void save(std::ostream& os) const {
    miqd::io::RecordWriter w("nn.networks", 1);
    w.put_vector(networks);
    w.write(os);
    buffer.save(os);
  }

  ReplayBuffer<float> buffer;
  std::vector<float> networks;
};

const State& state_of(std::size_t size) {
  static std::map<std::size_t, std::unique_ptr<State>> made;
  auto& s = made[size];
  if (!s) s = std::make_unique<State>(size);
  return *s;
}

/// The sections miqd-run keeps in memory: the run's identity, metrics, elites' origins.
miqd::io::Checkpoint small_sections() {
  miqd::io::Checkpoint ck;
  ck.set("run", std::vector<std::uint8_t>(400, 1));
  ck.set("metrics", std::vector<std::uint8_t>(240000, 2));
  ck.set("origins", std::vector<std::uint8_t>(8200, 3));
  return ck;
}

fs::path scratch(const char* name) {
  const fs::path dir = fs::temp_directory_path() / (std::string("miqd_bench_checkpoint_") + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void BM_Copied(benchmark::State& bench) {
  const State& s = state_of(static_cast<std::size_t>(bench.range(0)));
  const fs::path dir = scratch("copied"), path = dir / "checkpoint.bin";
  auto write = [&] {
    miqd::io::Checkpoint ck = small_sections();
    miqd::io::ByteCounter size;
    s.save(size);
    miqd::io::ByteOutput loop;
    loop.reserve(size.size());
    s.save(loop);
    ck.set("loop", loop.take());
    miqd::io::write_checkpoint(path, ck);
  };
  write();  // a previous file to keep, as in a run
  for (auto _ : bench) write();
  bench.counters["MB"] = static_cast<double>(fs::file_size(path)) * 1e-6;
  fs::remove_all(dir);
}

void streamed(benchmark::State& bench, bool fresh_writer) {
  const State& s = state_of(static_cast<std::size_t>(bench.range(0)));
  const fs::path dir = scratch(fresh_writer ? "checked" : "streamed"), path = dir / "checkpoint.bin";
  const miqd::io::StreamedSection loop{"loop", [&](std::ostream& os) { s.save(os); }};
  miqd::io::CheckpointWriter writer(path);
  writer.write(small_sections(), {&loop, 1});
  for (auto _ : bench) {
    if (fresh_writer) {
      miqd::io::CheckpointWriter(path).write(small_sections(), {&loop, 1});
    } else {
      writer.write(small_sections(), {&loop, 1});
    }
  }
  bench.counters["MB"] = static_cast<double>(fs::file_size(path)) * 1e-6;
  fs::remove_all(dir);
}

void BM_Streamed(benchmark::State& bench) { streamed(bench, false); }
void BM_StreamedChecked(benchmark::State& bench) { streamed(bench, true); }

// Records each run's real time per checkpoint for the summary.
class Summary : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration) seconds_[r.benchmark_name()] = r.GetAdjustedRealTime() * 1e-3;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print() const {
    std::printf("\nOne checkpoint: copied (the reference) / each way\n");
    for (const char* size : {"100000", "1000000"}) {
      auto time = [&](const char* way) {
        const auto it = seconds_.find(std::string("checkpoint/") + way + "/" + size + "/iterations:4/real_time");
        return it == seconds_.end() ? -1.0 : it->second;
      };
      const double copied = time("copied"), ours = time("streamed"), checked = time("streamed_checked");
      if (copied < 0 || ours < 0 || checked < 0) continue;
      std::printf("  %8s transitions: copied %6.3f s, streamed %6.3f s (%.2fx), streamed and checked %6.3f s (%.2fx)\n",
                  size, copied, ours, copied / ours, checked, copied / checked);
    }
  }

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace

BENCHMARK(BM_Copied)->Name("checkpoint/copied")->Arg(100000)->Arg(1000000)->Iterations(4)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Streamed)->Name("checkpoint/streamed")->Arg(100000)->Arg(1000000)->Iterations(4)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreamedChecked)
    ->Name("checkpoint/streamed_checked")
    ->Arg(100000)
    ->Arg(1000000)
    ->Iterations(4)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Summary summary;
  benchmark::RunSpecifiedBenchmarks(&summary);
  summary.print();
  benchmark::Shutdown();
  return 0;
}
