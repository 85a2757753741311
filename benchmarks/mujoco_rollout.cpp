// Rollout throughput of the MaMuJoCo tasks against the physics engine alone.
//
// For every task, in one program:
//   env/<task>   a full rollout step: each agent's actor (nn::TeamPolicy, the paper's
//                64-64 relu/tanh networks, randomly initialised, so that its actions are
//                random controls) on its observation, then MaMuJoCo::step (controls,
//                physics, reward, health, observation gather, feet contacts);
//   raw/<task>   only mj_step x frame_skip per env step, replaying the controls the env
//                loop produced: the ceiling a rollout can reach.
// each with 1 and 2 threads, every thread stepping its own copy (own mjData, shared model).
// Both loops run the same 1000-step episode from the same initial state, again and again,
// ignoring termination: the physics work is then identical (a fallen robot has more
// contacts and costs more, so different trajectories would not compare), and the
// difference is the environment's and the policy's overhead.
// After the runs a table gives env/raw in CPU time (target >= 0.95; CPU time, because the
// wall clock of a shared machine also counts other programs), the env 2-thread / 1-thread
// wall-clock throughput (target >= 1.8, only reachable with two otherwise idle cores) and
// its CPU-time estimate 2 x (per-thread rate with 2 threads) / (rate with 1 thread), which
// is what two idle cores would give: it exposes contention between the copies (shared
// model, memory bandwidth, false sharing) without the noise of other programs.
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/nn/team.hpp>

namespace {

using miqd::env::mujoco::MaMuJoCo;

constexpr std::size_t kEpisode = 1000;
// Steps per thread and run: whole episodes, so that both loops do the same physics work.
constexpr benchmark::IterationCount kRunSteps = 2 * kEpisode;
// Repetitions of every run; the summary uses their median, robust to a busy machine.
constexpr int kRepeats = 3;

// One task's prototype environment and team parameters, shared read-only by the threads.
struct Task {
  std::string name;
  std::unique_ptr<MaMuJoCo> prototype;
  std::unique_ptr<miqd::nn::TeamLayout> layout;
  std::vector<float> team;
  std::vector<double> qpos0, qvel0;  // initial state of the episode
  std::vector<double> ctrl;          // controls of each step, nu per step
};

// Resets `env` to the episode's start: the same seed every time.
void start_episode(MaMuJoCo& env) {
  miqd::Rng rng(2026);
  env.reset(rng);
}

void bm_raw(benchmark::State& state, const Task* task) {
  const mjModel* m = task->prototype->model().get();
  const int frame_skip = task->prototype->frame_skip();
  miqd::env::mujoco::detail::DataPtr data = miqd::env::mujoco::detail::make_data(m);
  mjData* d = data.get();
  const auto nu = static_cast<std::size_t>(m->nu);
  auto restart = [&] {
    mj_resetData(m, d);
    std::copy(task->qpos0.begin(), task->qpos0.end(), d->qpos);
    std::copy(task->qvel0.begin(), task->qvel0.end(), d->qvel);
    mj_forward(m, d);
  };
  restart();
  std::size_t t = 0;
  for (auto _ : state) {
    std::copy_n(task->ctrl.data() + t * nu, nu, d->ctrl);
    for (int k = 0; k < frame_skip; ++k) mj_step(m, d);
    benchmark::DoNotOptimize(d->qpos[0]);
    if (++t == kEpisode) {
      t = 0;
      restart();
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

// One rollout step: every agent acts on its observation, then the environment steps.
struct Actor {
  miqd::nn::TeamPolicy<float> policy;
  std::vector<std::size_t> offset;
  std::vector<float> action;

  Actor(const Task& task, const MaMuJoCo& env)
      : policy(*task.layout, std::span<const float>(task.team)), offset{0} {
    for (std::size_t i = 0; i < env.num_agents(); ++i) {
      offset.push_back(offset.back() + env.action_size(i));
    }
    action.resize(offset.back());
  }

  miqd::env::StepResult step(MaMuJoCo& env) {
    for (std::size_t i = 0; i < env.num_agents(); ++i) {
      policy.act(i, env.observation(i),
                 std::span<float>(action).subspan(offset[i], offset[i + 1] - offset[i]));
    }
    return env.step(action);
  }
};

void bm_env(benchmark::State& state, const Task* task) {
  MaMuJoCo env = *task->prototype;  // this thread's own copy
  Actor actor(*task, env);
  start_episode(env);
  std::size_t t = 0;
  double total = 0.0;
  for (auto _ : state) {
    const auto r = actor.step(env);
    total += r.reward + env.features()[0];
    if (++t == kEpisode) {
      t = 0;
      start_episode(env);
    }
  }
  benchmark::DoNotOptimize(total);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

// Median of a non-empty list of measurements.
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Console output as usual, plus the rates of every repetition for the summary table.
// Keys are the run names without the aggregate suffix, e.g.
// "env/ant-4x2/iterations:2000/repeats:3/real_time/threads:2".
class Collector : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type != Run::RT_Iteration) continue;  // aggregates are recomputed below
      const std::string key = r.run_name.str();
      const double iterations = static_cast<double>(r.iterations);
      if (r.real_accumulated_time > 0.0) wall[key].push_back(iterations / r.real_accumulated_time);
      if (r.cpu_accumulated_time > 0.0) cpu[key].push_back(iterations / r.cpu_accumulated_time);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  // Median over repetitions of `rates[key]`, 0 when absent.
  static double get(const std::map<std::string, std::vector<double>>& rates,
                    const std::string& key) {
    auto it = rates.find(key);
    return it == rates.end() || it->second.empty() ? 0.0 : median(it->second);
  }
  // Env steps per wall-clock second, all threads together.
  std::map<std::string, std::vector<double>> wall;
  // Env steps per CPU second: iterations and CPU time are both summed over threads, so
  // this is the per-thread rate, whatever the number of threads.
  std::map<std::string, std::vector<double>> cpu;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<Task> tasks;
  for (auto name : miqd::env::mujoco::task_names()) {
    Task t;
    t.name = std::string(name);
    t.prototype = std::make_unique<MaMuJoCo>(name);
    std::vector<std::size_t> obs, act;
    for (std::size_t i = 0; i < t.prototype->num_agents(); ++i) {
      obs.push_back(t.prototype->observation_size(i));
      act.push_back(t.prototype->action_size(i));
    }
    t.layout = std::make_unique<miqd::nn::TeamLayout>(miqd::nn::TeamLayout::actors(obs, act));
    t.team.resize(t.layout->num_parameters());
    miqd::Rng rng(11);
    miqd::nn::init_team_uniform_fan_in(*t.layout, std::span<float>(t.team), rng);
    // Record the episode's controls for the raw loop.
    MaMuJoCo env = *t.prototype;
    Actor actor(t, env);
    start_episode(env);
    const mjData& d = env.data();
    const int nq = env.model()->nq, nv = env.model()->nv, nu = env.model()->nu;
    t.qpos0.assign(d.qpos, d.qpos + nq);
    t.qvel0.assign(d.qvel, d.qvel + nv);
    for (std::size_t s = 0; s < kEpisode; ++s) {
      actor.step(env);
      t.ctrl.insert(t.ctrl.end(), d.ctrl, d.ctrl + nu);
    }
    tasks.push_back(std::move(t));
  }
  for (const Task& t : tasks) {
    for (int threads : {1, 2}) {
      benchmark::RegisterBenchmark(("raw/" + t.name).c_str(), bm_raw, &t)
          ->Threads(threads)
          ->UseRealTime()
          ->Iterations(kRunSteps)
          ->Repetitions(kRepeats);
      benchmark::RegisterBenchmark(("env/" + t.name).c_str(), bm_env, &t)
          ->Threads(threads)
          ->UseRealTime()
          ->Iterations(kRunSteps)
          ->Repetitions(kRepeats);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  std::printf("\n%-16s %11s %11s %8s %11s %11s %10s %10s\n", "task", "raw 1T cpu", "env 1T cpu",
              "env/raw", "env 1T wall", "env 2T wall", "2T/1T wall", "2T/1T cpu");
  for (const Task& t : tasks) {
    auto key = [&](const std::string& kind, int threads) {
      return kind + "/" + t.name + "/iterations:" + std::to_string(kRunSteps) +
             "/repeats:" + std::to_string(kRepeats) +
             "/real_time/threads:" + std::to_string(threads);
    };
    const double r1 = Collector::get(collector.cpu, key("raw", 1));
    const double e1 = Collector::get(collector.cpu, key("env", 1));
    const double c2 = Collector::get(collector.cpu, key("env", 2));
    const double w1 = Collector::get(collector.wall, key("env", 1));
    const double w2 = Collector::get(collector.wall, key("env", 2));
    if (r1 == 0.0 && e1 == 0.0) continue;  // filtered out
    std::printf("%-16s %11.0f %11.0f %8.3f %11.0f %11.0f %10.3f %10.3f\n", t.name.c_str(), r1, e1,
                r1 > 0 ? e1 / r1 : 0.0, w1, w2, w1 > 0 ? w2 / w1 : 0.0,
                e1 > 0 ? 2.0 * c2 / e1 : 0.0);
  }
  std::printf("(env steps per second; raw = mj_step x frame_skip replaying the same controls)\n");
  benchmark::Shutdown();
  return 0;
}
