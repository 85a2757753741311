// The shared Environment conformance checks, run on every MaMuJoCo task.
#include <doctest/doctest.h>

#include <string>

#include <miqd/env/mujoco/mamujoco.hpp>

#include "env/conformance.hpp"
#include "support/seed.hpp"

TEST_CASE("every MaMuJoCo task passes the Environment conformance checks") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    miqd::test::check_environment_conformance(miqd::env::mujoco::make_task(name),
                                              miqd::test::seed());
  }
}
