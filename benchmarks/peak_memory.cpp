// Peak memory of whole runs: every alias of miqd-run on halfcheetah-2x3 and humanoid-9x8,
// run for 100 iterations as a user runs them (miqd-run's defaults otherwise: 8 teams per
// iteration, 64 initial teams, 250-step episodes, a checkpoint every 20 iterations), each
// a child process whose peak resident set (wait4's ru_maxrss) is the measurement.
//
// Next to it, in the same run, the reference: miqd-run's own memory model
// (examples/run/memory.hpp, the estimate it refuses oversized runs with) evaluated at the
// size this run reached: the archive at full capacity, the replay buffer holding every
// transition the run evaluated (episodes x episode length, capped at its capacity), the
// teams and episodes in flight. `rss/model` above 1 is memory the model does not know
// about (the program and MuJoCo, buffers' growth headroom, checkpoint copies); a large
// value is a finding.
//
// Flags (before Google Benchmark's own):
//   --iterations=N       QD iterations per run (default 100)
//   --episode_length=N   steps per episode (default: miqd-run's, 250)
//   --tasks=a,b          (default halfcheetah-2x3,humanoid-9x8)
//   --algos=a,b          (default map-elites,pga-me,qd-pg,dcg-me,miqd)
//   --threads=N          miqd-run's --threads (default 2)
//   --miqd_run=PATH      the program (default: ../examples/miqd-run next to this one)
// Each run writes its folder under a fresh directory in $TMPDIR (or /tmp), removed after.
//
// Run: build/release/benchmarks/bench_peak_memory
// With the defaults on 2 cores the whole program takes about half an hour; a shorter
// check: --iterations=10 --tasks=halfcheetah-2x3.
#include <benchmark/benchmark.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include "run/config.hpp"
#include "run/memory.hpp"

namespace {

namespace fs = std::filesystem;

struct Options {
  std::size_t iterations = 100;
  std::size_t episode_length = run::Config{}.episode_length;  // miqd-run's default
  std::size_t threads = 2;
  std::vector<std::string> tasks = {"halfcheetah-2x3", "humanoid-9x8"};
  std::vector<std::string> algos = {"map-elites", "pga-me", "qd-pg", "dcg-me", "miqd"};
  std::string miqd_run;
};

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// Takes this program's own flags out of argv, leaving Google Benchmark's.
Options parse(int& argc, char** argv) {
  Options o;
  o.miqd_run = (fs::read_symlink("/proc/self/exe").parent_path() / ".." / "examples" / "miqd-run").string();
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      const std::string prefix = std::string("--") + name + "=";
      return a.rfind(prefix, 0) == 0 ? argv[i] + prefix.size() : nullptr;
    };
    auto count = [&](const char* name, const char* v) {
      char* end = nullptr;
      const unsigned long long n = std::strtoull(v, &end, 10);
      if (*v == '\0' || *end != '\0' || n == 0) {
        throw std::invalid_argument(std::string("--") + name + ": expected a positive integer, got '" + v + "'");
      }
      return static_cast<std::size_t>(n);
    };
    if (const char* v = value("iterations")) o.iterations = count("iterations", v);
    else if (const char* v = value("episode_length")) o.episode_length = count("episode_length", v);
    else if (const char* v = value("threads")) o.threads = count("threads", v);
    else if (const char* v = value("tasks")) o.tasks = split(v);
    else if (const char* v = value("algos")) o.algos = split(v);
    else if (const char* v = value("miqd_run")) o.miqd_run = v;
    else argv[kept++] = argv[i];
  }
  argc = kept;
  return o;
}

// The `evaluations` column of the last row of a run's metrics.csv (cumulative episodes).
std::size_t evaluations_of(const fs::path& metrics) {
  std::ifstream in(metrics);
  std::string header, line, last;
  if (!std::getline(in, header)) throw std::runtime_error("no header in " + metrics.string());
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::vector<std::string> names, values;
  for (std::stringstream h(header); std::getline(h, line, ',');) names.push_back(line);
  for (std::stringstream v(last); std::getline(v, line, ',');) values.push_back(line);
  for (std::size_t i = 0; i < names.size() && i < values.size(); ++i)
    if (names[i] == "evaluations") return static_cast<std::size_t>(std::stoull(values[i]));
  throw std::runtime_error("no evaluations column in " + metrics.string());
}

// miqd-run's memory model at the size the run reached (see the file's comment).
std::uint64_t model_bytes(const Options& o, const std::string& task, const std::string& algo,
                          std::size_t evaluations) {
  miqd::env::mujoco::TaskOptions options;
  options.episode_length = o.episode_length;
  const auto env = miqd::env::mujoco::make_task(task, options);
  // miqd-run's defaults: the 'auto' archive, the batch, the initial teams, the actors.
  const run::Config defaults;
  const run::ArchiveShape shape = run::parse_archive(defaults.archive, env.feature_size());
  const std::size_t held =
      std::min<std::size_t>(miqd::rl::ReplayBuffer<>::default_capacity, evaluations * o.episode_length);
  const auto in = run::memory_inputs(env, algo, run::archive_cells(shape.cells, shape.cvt), shape.cvt, defaults.batch,
                                     defaults.init_teams, o.episode_length, defaults.params.loop.actor_hidden, held);
  return run::estimate_memory(in).total();
}

void run_one(benchmark::State& state, const Options& o, const std::string& task, const std::string& algo) {
  for (auto _ : state) {
    char pattern[] = "/tmp/miqd-peak-XXXXXX";
    const char* tmp = std::getenv("TMPDIR");
    std::string base = tmp && *tmp ? std::string(tmp) + "/miqd-peak-XXXXXX" : pattern;
    if (mkdtemp(base.data()) == nullptr) {
      state.SkipWithError("cannot make a temporary directory");
      return;
    }
    const fs::path dir = base, out = dir / "run";
    const std::vector<std::string> args = {o.miqd_run,   "--task",       task,
                                           "--algo",     algo,           "--seed",
                                           "1",          "--iterations", std::to_string(o.iterations),
                                           "--episode-length", std::to_string(o.episode_length),
                                           "--threads",  std::to_string(o.threads),
                                           "--out",      out.string()};
    const auto start = std::chrono::steady_clock::now();
    const pid_t child = fork();
    if (child == 0) {
      const std::string log = (dir / "log").string();
      std::FILE* f = std::freopen(log.c_str(), "w", stdout);
      if (f != nullptr) dup2(fileno(stdout), STDERR_FILENO);
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      std::_Exit(127);
    }
    int status = 0;
    rusage usage{};
    const pid_t waited = child > 0 ? wait4(child, &status, 0, &usage) : -1;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (waited != child || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::ifstream log(dir / "log");
      std::stringstream text;
      text << log.rdbuf();
      const std::string tail = text.str().size() > 400 ? text.str().substr(text.str().size() - 400) : text.str();
      fs::remove_all(dir);
      state.SkipWithError(("miqd-run failed (" + o.miqd_run + "): " + tail).c_str());
      return;
    }
    const std::size_t evaluations = evaluations_of(out / "metrics.csv");
    fs::remove_all(dir);
    state.SetIterationTime(seconds);
    const double rss = static_cast<double>(usage.ru_maxrss) * 1024.0;  // ru_maxrss is in KiB on Linux
    const double model = static_cast<double>(model_bytes(o, task, algo, evaluations));
    state.counters["peak_rss_MiB"] = rss / (1024.0 * 1024.0);
    state.counters["model_MiB"] = model / (1024.0 * 1024.0);
    state.counters["rss/model"] = rss / model;
    state.counters["episodes"] = static_cast<double>(evaluations);
  }
}

// The console table as usual, then one line per run: task, alias, peak, model, ratio.
class Summary : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& run : runs) {
      if (run.error_occurred) continue;
      std::map<std::string, double> c;
      for (const auto& [name, counter] : run.counters) c[name] = counter.value;
      rows_.push_back({run.run_name.function_name, c["peak_rss_MiB"], c["model_MiB"], c["rss/model"],
                       run.real_accumulated_time / static_cast<double>(std::max<benchmark::IterationCount>(run.iterations, 1))});
    }
  }
  void print(const Options& o) const {
    std::printf("\nPeak resident set of %zu-iteration runs (%zu-step episodes, --threads %zu) against "
                "miqd-run's memory model at the run's size\n",
                o.iterations, o.episode_length, o.threads);
    std::printf("  %-30s %12s %12s %9s %9s\n", "run", "peak MiB", "model MiB", "rss/model", "seconds");
    for (const auto& r : rows_) {
      std::printf("  %-30s %12.1f %12.1f %9.2f %9.1f\n", r.name.c_str(), r.rss, r.model, r.ratio, r.seconds);
    }
  }

 private:
  struct Row {
    std::string name;
    double rss, model, ratio, seconds;
  };
  std::vector<Row> rows_;
};

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    options = parse(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_peak_memory: %s\n", e.what());
    return 2;
  }
  if (access(options.miqd_run.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "bench_peak_memory: no miqd-run at %s (build the examples, or pass --miqd_run=PATH)\n",
                 options.miqd_run.c_str());
    return 2;
  }
  for (const auto& task : options.tasks) {
    for (const auto& algo : options.algos) {
      benchmark::RegisterBenchmark((task + "/" + algo).c_str(),
                                   [=](benchmark::State& state) { run_one(state, options, task, algo); })
          ->Iterations(1)
          ->UseManualTime()
          ->Unit(benchmark::kSecond);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Summary reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print(options);
  benchmark::Shutdown();
  return 0;
}
