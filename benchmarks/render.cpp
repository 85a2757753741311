// What watching an elite costs: one frame of the renderer (MuJoCo's mjr_render through EGL or
// OSMesa, read back as RGB) at 480 x 480, against the physics of the control step it shows,
// and a whole 1000-step halfcheetah-2x3 episode filmed into an MP4 against the same episode
// unfilmed, in one run.
//
//   render/frame/<task>     one frame of the task's state (Renderer::render)
//   physics/step/<task>     one control step of the same task (MaMuJoCo::step)
//   episode/plain           a 1000-step episode of a random team (env::evaluate)
//   episode/filmed          the same episode through render::Filmed into a VideoWriter
//
// The summary gives frames per second and the filmed/plain time ratio. Mesa's software
// rasteriser (llvmpipe) draws with as many threads as there are cores; LP_NUM_THREADS=1
// measures one core.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/render/film.hpp>
#include <miqd/render/renderer.hpp>
#include <miqd/render/video.hpp>

namespace {

using miqd::env::mujoco::MaMuJoCo;

MaMuJoCo make(const std::string& name, std::size_t length) {
  miqd::env::mujoco::TaskOptions o;
  o.episode_length = length;
  return miqd::env::mujoco::make_task(name, o);
}

std::vector<float> controls(const MaMuJoCo& env, std::size_t t) {
  std::vector<float> u;
  for (std::size_t a = 0; a < env.num_agents(); ++a)
    for (std::size_t k = 0; k < env.action_size(a); ++k) u.push_back(static_cast<float>(std::sin(0.3 * t + k + a)));
  return u;
}

void frame(benchmark::State& state, const std::string& task) {
  auto env = make(task, 1000);
  miqd::render::Renderer renderer(env, {.width = 480, .height = 480});
  std::vector<unsigned char> rgb(renderer.frame_bytes());
  std::size_t t = 0;
  for (auto _ : state) {
    state.PauseTiming();
    env.step(controls(env, t++));  // a new state each frame, as in a video
    state.ResumeTiming();
    renderer.render(env.data(), rgb, "step", std::to_string(t));
    benchmark::DoNotOptimize(rgb.data());
  }
  state.SetLabel(renderer.gl_description());
}

void physics(benchmark::State& state, const std::string& task) {
  auto env = make(task, 1000);
  std::size_t t = 0;
  std::vector<std::vector<float>> u;
  for (std::size_t k = 0; k < 64; ++k) u.push_back(controls(env, k));
  for (auto _ : state) {
    benchmark::DoNotOptimize(env.step(u[t++ % u.size()]));
  }
}

struct Team {
  miqd::nn::TeamLayout layout;
  std::vector<float> params;
};

Team random_team(const MaMuJoCo& env) {
  std::vector<std::size_t> obs, act;
  for (std::size_t a = 0; a < env.num_agents(); ++a) {
    obs.push_back(env.observation_size(a));
    act.push_back(env.action_size(a));
  }
  Team t{miqd::nn::TeamLayout::actors(obs, act), {}};
  miqd::Rng rng(7);
  t.params.resize(t.layout.num_parameters());
  for (auto& p : t.params) p = static_cast<float>(0.2 * rng.normal());
  return t;
}

void episode(benchmark::State& state, bool filmed) {
  auto env = make("halfcheetah-2x3", 1000);
  const Team team = random_team(env);
  miqd::nn::TeamPolicy<float> policy(team.layout, std::span<const float>(team.params));
  const auto file = std::filesystem::temp_directory_path() / "miqd-bench-render.mp4";
  for (auto _ : state) {
    miqd::Rng rng(3);
    if (!filmed) {
      benchmark::DoNotOptimize(miqd::env::evaluate(policy, env, rng, {}).fitness);
      continue;
    }
    miqd::render::Renderer renderer(env, {.width = 480, .height = 480});
    miqd::render::VideoWriter video(file, 480, 480, 1.0 / env.dt());
    miqd::render::Filmed film(env, renderer, 1, [&](std::span<const unsigned char> rgb, const auto&) { video.write(rgb); });
    benchmark::DoNotOptimize(miqd::env::evaluate(policy, film, rng, {}).fitness);
    video.close();
  }
  std::filesystem::remove(file);
}

}  // namespace

int main(int argc, char** argv) {
  for (const std::string task : {"halfcheetah-2x3", "ant-2x4", "walker2d-2x3", "humanoid-9x8"}) {
    benchmark::RegisterBenchmark(("render/frame/" + task).c_str(), frame, task)->Unit(benchmark::kMillisecond)->UseRealTime();
    benchmark::RegisterBenchmark(("physics/step/" + task).c_str(), physics, task)->Unit(benchmark::kMicrosecond)->UseRealTime();
  }
  benchmark::RegisterBenchmark("episode/plain", episode, false)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
  benchmark::RegisterBenchmark("episode/filmed", episode, true)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

  struct Collect : benchmark::ConsoleReporter {
    std::map<std::string, double> real;  // seconds per iteration
    void ReportRuns(const std::vector<Run>& runs) override {
      for (const auto& r : runs) real[r.benchmark_name()] = r.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      ConsoleReporter::ReportRuns(runs);
    }
  } reporter;
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  std::printf("\nSummary (480 x 480 frames)\n");
  for (const std::string task : {"halfcheetah-2x3", "ant-2x4", "walker2d-2x3", "humanoid-9x8"}) {
    const auto f = reporter.real.find("render/frame/" + task + "/real_time");
    const auto p = reporter.real.find("physics/step/" + task + "/real_time");
    if (f == reporter.real.end() || p == reporter.real.end()) continue;
    std::printf("  %-16s %6.1f frames/s; a frame costs %5.1f control steps of physics\n", task.c_str(), 1.0 / f->second,
                f->second / p->second);
  }
  const auto plain = reporter.real.find("episode/plain/iterations:3/real_time");
  const auto filmed = reporter.real.find("episode/filmed/iterations:1/real_time");
  if (plain != reporter.real.end() && filmed != reporter.real.end())
    std::printf("  a 1000-step halfcheetah-2x3 episode: %.2f s filmed into an MP4 (1001 frames), %.3f s unfilmed: %.0fx\n",
                filmed->second, plain->second, filmed->second / plain->second);
  benchmark::Shutdown();
}
