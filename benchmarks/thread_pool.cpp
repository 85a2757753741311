// Short loops one after another on a 2-thread pool, as a critic's training runs them: a
// few tens of microseconds of serial work (the batch draw, the TD targets' arithmetic),
// then a loop of two tasks (the two heads) of W microseconds each. The pool with its
// default spin (its background thread watches for the next loop before it sleeps, and the
// caller for the end of one) against the same pool with spin 0, which sleeps at once and
// is woken through its condition variable each time (the library's pool before).
//
// Ideal time per round: gap + W. The summary prints what each pool adds to it, and the
// ratio of the two rounds' times.
#include <benchmark/benchmark.h>

#include <miqd/parallel/thread_pool.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::microseconds;

constexpr long kGapUs = 20;  // serial work between two loops

// Busy work for `us` microseconds (not a sleep: the thread keeps its core, as a product
// would).
void busy(long us) {
  const auto until = Clock::now() + microseconds(us);
  while (Clock::now() < until) benchmark::ClobberMemory();
}

// range(0): the task length W in microseconds; range(1): the pool's spin in microseconds.
void BM_Rounds(benchmark::State& state) {
  const long work = state.range(0);
  miqd::parallel::ThreadPool pool(2, microseconds(state.range(1)));
  for (auto _ : state) {
    busy(kGapUs);
    pool.parallel_for(2, [&](std::size_t, std::size_t) { busy(work); });
  }
}

// Records each run's real time per round for the summary.
class Summary : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration) us_[r.benchmark_name()] = r.GetAdjustedRealTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print() const {
    std::printf("\nRounds of %ld us serial work then 2 tasks of W us on 2 threads: time added to gap + W\n",
                kGapUs);
    std::printf("  %6s %18s %18s %8s\n", "W (us)", "default spin (us)", "no spin (us)", "ratio");
    const std::string spin = std::to_string(miqd::parallel::ThreadPool::default_spin.count());
    for (const char* w : {"10", "100", "500"}) {
      const auto with = us_.find(std::string("pool/rounds/") + w + "/" + spin + "/real_time");
      const auto without = us_.find(std::string("pool/rounds/") + w + "/0/real_time");
      if (with == us_.end() || without == us_.end()) continue;
      const double ideal = static_cast<double>(kGapUs) + std::stod(w);
      std::printf("  %6s %18.1f %18.1f %7.2fx\n", w, with->second - ideal, without->second - ideal,
                  without->second / with->second);
    }
  }

 private:
  std::map<std::string, double> us_;
};

}  // namespace

BENCHMARK(BM_Rounds)
    ->Name("pool/rounds")
    ->ArgsProduct({{10, 100, 500}, {0, miqd::parallel::ThreadPool::default_spin.count()}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Summary summary;
  benchmark::RunSpecifiedBenchmarks(&summary);
  summary.print();
  benchmark::Shutdown();
  return 0;
}
