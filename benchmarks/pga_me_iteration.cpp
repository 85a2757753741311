// Where one PGA-MAP-Elites (MA) iteration spends its time on halfcheetah-2x3, with the
// published budget per iteration: evaluation of a batch of B = 8 teams (1000-step episodes,
// transitions recorded), 300 MATD3 critic steps (batch 256, 256-256 critics, greedy actor
// every 2nd step) and the policy-gradient variation of B/2 - 1 = 3 parents (100 steps
// each, batch 256), on 1 and 2 threads. Critic training is one sequential chain of
// dependent updates; on a pool the twin critic's two heads are two tasks of each step
// (rl::Matd3 on a pool), while batch sampling and the greedy-actor steps stay on the
// caller. Evaluation and the PG offspring are independent per team and spread over the
// pool. bench_iteration_phases times whole iterations of every gradient algorithm.
//
// Run: build/release/benchmarks/bench_pga_me_iteration
// (GLIBC_TUNABLES=glibc.malloc.trim_threshold=268435456 steadies the timings.)
#include <benchmark/benchmark.h>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/evaluator.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/variation/policy_gradient.hpp>

#include <memory>
#include <vector>

namespace {

constexpr std::size_t kBatch = 8;
constexpr std::size_t kPgOffspring = kBatch / 2 - 1;
constexpr std::size_t kEpisode = 1000;

struct Setup {
  miqd::env::mujoco::MaMuJoCo env = miqd::env::mujoco::make_task("halfcheetah-2x3", options());
  miqd::nn::TeamLayout layout = make_layout(env);
  miqd::MatrixX<float> teams;
  std::unique_ptr<miqd::rl::ReplayBuffer<float>> buffer;

  static miqd::env::mujoco::TaskOptions options() {
    miqd::env::mujoco::TaskOptions o;
    o.episode_length = kEpisode;
    return o;
  }

  static miqd::nn::TeamLayout make_layout(const miqd::env::mujoco::MaMuJoCo& e) {
    std::vector<std::size_t> obs, act;
    for (std::size_t i = 0; i < e.num_agents(); ++i) {
      obs.push_back(e.observation_size(i));
      act.push_back(e.action_size(i));
    }
    return miqd::nn::TeamLayout::actors(obs, act, {64, 64});
  }

  Setup() {
    miqd::Rng rng(1);
    teams.resize(static_cast<Eigen::Index>(layout.num_parameters()), kBatch);
    for (std::size_t j = 0; j < kBatch; ++j) {
      miqd::nn::init_team_uniform_fan_in(
          layout, std::span<float>(teams.col(static_cast<Eigen::Index>(j)).data(), layout.num_parameters()),
          rng, 1.7320508075688772);
    }
    miqd::rl::ReplayBufferLayout bl;
    bl.state_size = env.state_size();
    for (std::size_t i = 0; i < env.num_agents(); ++i) {
      bl.observation_size += env.observation_size(i);
      bl.action_size += env.action_size(i);
    }
    bl.feature_size = env.feature_size();
    buffer = std::make_unique<miqd::rl::ReplayBuffer<float>>(bl, 100000);
    // Fill the buffer with the batch's own transitions, as after the initial evaluations.
    miqd::parallel::Evaluator<miqd::env::mujoco::MaMuJoCo> evaluator(env, 1);
    auto results = evaluate(evaluator, rng);
    for (const auto& r : results) buffer->add_episode(r.transitions, miqd::MatrixX<float>(), miqd::VectorX<float>());
  }

  std::vector<miqd::env::EpisodeResult> evaluate(miqd::parallel::Evaluator<miqd::env::mujoco::MaMuJoCo>& ev,
                                                 const miqd::Rng& rng) {
    miqd::env::RolloutOptions options;
    options.record_transitions = true;
    return ev.evaluate(
        kBatch,
        [&](std::size_t j) {
          return miqd::nn::TeamPolicy<float>(
              layout, std::span<const float>(teams.col(static_cast<Eigen::Index>(j)).data(), layout.num_parameters()));
        },
        rng, options);
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

void BM_Evaluation(benchmark::State& state) {
  auto& s = setup();
  miqd::parallel::Evaluator<miqd::env::mujoco::MaMuJoCo> evaluator(s.env, static_cast<std::size_t>(state.range(0)));
  miqd::Rng rng(2);
  for (auto _ : state) {
    auto results = s.evaluate(evaluator, rng);
    benchmark::DoNotOptimize(results.data());
  }
  state.counters["env_steps/s"] =
      benchmark::Counter(static_cast<double>(kBatch * kEpisode), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_CriticTraining(benchmark::State& state) {
  auto& s = setup();
  miqd::Rng rng(3);
  miqd::rl::Matd3<float> matd3(s.env.state_size(), s.layout, {}, rng);
  miqd::parallel::ThreadPool pool(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    auto stats = matd3.train(*s.buffer, 300, rng, pool);
    benchmark::DoNotOptimize(stats.critic_loss);
  }
  state.counters["critic_steps/s"] = benchmark::Counter(300, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PgVariation(benchmark::State& state) {
  auto& s = setup();
  miqd::Rng rng(4);
  miqd::rl::Matd3<float> matd3(s.env.state_size(), s.layout, {}, rng);
  miqd::variation::PolicyGradient<float> pg(s.layout);
  miqd::parallel::ThreadPool pool(static_cast<std::size_t>(state.range(0)));
  miqd::MatrixX<float> parents = s.teams.leftCols(kPgOffspring), children = parents;
  for (auto _ : state) {
    pg.apply_batch(rng, parents, children, matd3.critic(), *s.buffer, pool);
    benchmark::DoNotOptimize(children.data());
  }
  state.counters["offspring/s"] = benchmark::Counter(kPgOffspring, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_Evaluation)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CriticTraining)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PgVariation)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
