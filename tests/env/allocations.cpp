// Counts heap allocations to check that a rollout allocates per episode, never per step.
#include <doctest/doctest.h>

#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>

#include <atomic>
#include <cstdlib>
#include <new>

#include "env/test_policies.hpp"

namespace {
std::atomic<std::size_t> g_allocations{0};
}  // namespace

// Replacing the global allocation functions is the only way to observe allocations made
// inside the library; this test executable is the only one that does it. GCC, seeing the
// replacement and its callers in one translation unit, takes the free() in operator
// delete for a mismatch with operator new once both are inlined: a false positive.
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

namespace {

std::size_t allocations_of_episode(std::size_t length, bool record, double noise) {
  miqd::env::CoopPoint env({.terminate_outside = false});
  miqd::test::LinearPolicy team({3, 3}, {1, 1});
  team.biases = {{0.01f}, {-0.01f}};
  miqd::Rng rng(1);
  const miqd::env::RolloutOptions options{
      .episode_length = length, .action_noise = noise, .record_transitions = record};
  const std::size_t before = g_allocations.load();
  {
    const auto result = miqd::env::evaluate(team, env, rng, options);
    REQUIRE(result.steps == length);
  }
  return g_allocations.load() - before;
}

}  // namespace

TEST_CASE("evaluate: allocations do not grow with the episode length") {
  for (const bool record : {false, true}) {
    for (const double noise : {0.0, 0.3}) {
      CAPTURE(record);
      CAPTURE(noise);
      const std::size_t short_episode = allocations_of_episode(5, record, noise);
      const std::size_t long_episode = allocations_of_episode(2000, record, noise);
      CHECK(short_episode == long_episode);
      CHECK(short_episode > 0);  // the counter does see the rollout's own buffers
    }
  }
}
