// MaMuJoCo's step and reset allocate nothing (MuJoCo allocates its mjData with malloc, once,
// at construction). Built only when miqd has MuJoCo.
#ifdef MIQD_HAS_MUJOCO

#include <doctest/doctest.h>

#include <cstddef>
#include <string>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>

#include "env/mujoco/support.hpp"
#include "support/counting_allocator.hpp"
#include "support/seed.hpp"

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;

TEST_CASE("MaMuJoCo::step and reset allocate nothing") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    MaMuJoCo env = make_task(name);
    miqd::Rng rng(miqd::test::seed());
    std::vector<float> u(miqd::test::total_actions(env));
    env.reset(rng);  // warm up
    const std::size_t before = miqd::test::allocations();
    for (int episode = 0; episode < 2; ++episode) {
      env.reset(rng);
      for (int s = 0; s < 30; ++s) {
        for (auto& x : u) x = static_cast<float>(rng.uniform(-1.0, 1.0));
        const auto r = env.step(u);
        REQUIRE(r.valid);
        if (r.terminated) break;
      }
    }
    CHECK(miqd::test::allocations() - before == 0);
  }
}

#endif  // MIQD_HAS_MUJOCO
