// MaMuJoCo under the library's rollout (env::evaluate) with a team of actors, and the
// allocation-free step loop.
#include <doctest/doctest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>

#include "support.hpp"
#include "support/seed.hpp"

namespace {
std::atomic<std::size_t> g_allocations{0};
}  // namespace

// Counting replacements of the global allocation functions: the only way to see heap
// allocations made inside the library. (MuJoCo allocates its mjData with malloc, once, at
// construction.) GCC mistakes free() in the replaced delete for a mismatch once inlined.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { ::operator delete(p); }
void operator delete(void* p, std::size_t) noexcept { ::operator delete(p); }
void operator delete[](void* p, std::size_t) noexcept { ::operator delete(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;

using miqd::test::random_team;
using miqd::test::Team;

TEST_CASE("env::evaluate on MaMuJoCo: return and feet-contact descriptor match a manual loop") {
  for (const char* name : {"halfcheetah-2x3", "walker2d-2x3", "ant-4x2"}) {
    CAPTURE(name);
    MaMuJoCo env = make_task(name);
    const Team team = random_team(env, 3);
    miqd::nn::TeamPolicy<float> policy(team.layout, std::span<const float>(team.params));
    miqd::env::RolloutOptions options;
    options.episode_length = 60;
    miqd::Rng rng(miqd::test::seed());
    MaMuJoCo copy = env;
    const auto result = miqd::env::evaluate(policy, env, rng, options);
    REQUIRE(result.valid);
    // The same episode by hand: same reset stream, same actors.
    miqd::Rng rng2(miqd::test::seed());
    copy.reset(rng2);
    std::vector<float> u(miqd::test::total_actions(copy));
    double ret = 0.0;
    std::vector<double> contact(copy.feature_size(), 0.0);
    std::size_t steps = 0;
    bool terminated = false;
    while (steps < options.episode_length && !terminated) {
      std::size_t off = 0;
      for (std::size_t i = 0; i < copy.num_agents(); ++i) {
        policy.act(i, copy.observation(i),
                   std::span<float>(u).subspan(off, copy.action_size(i)));
        off += copy.action_size(i);
      }
      const auto r = copy.step(u);
      ret += r.reward;
      for (std::size_t f = 0; f < contact.size(); ++f) contact[f] += copy.features()[f];
      terminated = r.terminated;
      ++steps;
    }
    CHECK(result.steps == steps);
    CHECK(result.terminated == terminated);
    CHECK(result.fitness == doctest::Approx(ret).epsilon(1e-9));
    REQUIRE(result.descriptor.size() == contact.size());
    for (std::size_t f = 0; f < contact.size(); ++f) {
      CHECK(result.descriptor[f] ==
            doctest::Approx(contact[f] / static_cast<double>(steps)).epsilon(1e-6));
    }
  }
}

TEST_CASE("MaMuJoCo::step and reset allocate nothing") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    MaMuJoCo env = make_task(name);
    miqd::Rng rng(miqd::test::seed());
    std::vector<float> u(miqd::test::total_actions(env));
    env.reset(rng);  // warm up
    const std::size_t before = g_allocations.load();
    for (int episode = 0; episode < 2; ++episode) {
      env.reset(rng);
      for (int s = 0; s < 30; ++s) {
        for (auto& x : u) x = static_cast<float>(rng.uniform(-1.0, 1.0));
        const auto r = env.step(u);
        REQUIRE(r.valid);
        if (r.terminated) break;
      }
    }
    CHECK(g_allocations.load() - before == 0);
  }
}
