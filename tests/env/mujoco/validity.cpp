// Invalid inputs and silent MuJoCo repairs, copies, task lookup and model loading.
#include <doctest/doctest.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>

#include "env/mujoco/support.hpp"
#include "support/seed.hpp"

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;
using miqd::env::mujoco::TaskOptions;

TEST_CASE("a NaN or infinite action gives an invalid step naming the agent, unsimulated") {
  MaMuJoCo e = make_task("ant-4x2");
  miqd::Rng rng(miqd::test::seed());
  e.reset(rng);
  auto u = miqd::test::constant_action(e, 0.1f);
  const double t = e.data().time;
  u[3] = std::numeric_limits<float>::quiet_NaN();  // agent 1, component 1
  const auto r = e.step(u);
  CHECK_FALSE(r.valid);
  CHECK(r.terminated);
  CHECK(r.reward == 0.0);
  CHECK(r.problem.find("NaN") != std::string::npos);
  CHECK(r.problem.find("agent 1") != std::string::npos);
  CHECK(e.data().time == t);
  u[3] = std::numeric_limits<float>::infinity();
  const auto r2 = e.step(u);
  CHECK_FALSE(r2.valid);
  CHECK(r2.problem.find("infinite") != std::string::npos);
  u[3] = 0.1f;
  CHECK(e.step(u).valid);
}

TEST_CASE("MuJoCo's bad-number warnings make the step invalid") {
  SUBCASE("a huge but finite action is clamped by MuJoCo, and still costs its square") {
    MaMuJoCo e = make_task("halfcheetah-2x3");
    miqd::Rng rng(1);
    e.reset(rng);
    MaMuJoCo f = e;
    auto u = miqd::test::constant_action(e, 0.0f);
    auto one = u;
    u[0] = 1e10f;
    one[0] = 1.0f;
    const auto r = e.step(u);
    const auto r1 = f.step(one);
    CHECK(r.valid);
    CHECK(miqd::test::qpos_of(e) == miqd::test::qpos_of(f));  // same force as u = 1
    CHECK(r.reward == doctest::Approx(r1.reward + 0.1 - 0.1 * 1e20));
  }
  SUBCASE("a huge velocity (MuJoCo resets mjData silently)") {
    // MuJoCo would print the warning and append it to MUJOCO_LOG.TXT in the working
    // directory; a no-op handler keeps the test quiet (restored below).
    auto* previous = mju_user_warning;
    mju_user_warning = [](const char*) {};
    MaMuJoCo e = make_task("walker2d-2x3");
    miqd::Rng rng(1);
    e.reset(rng);
    auto v = miqd::test::qvel_of(e);
    v[4] = 1e12;
    e.set_state(miqd::test::qpos_of(e), v);
    const auto r = e.step(miqd::test::constant_action(e, 0.0f));
    CHECK_FALSE(r.valid);
    CHECK(r.problem.find("BADQVEL") != std::string::npos);
    // A reset clears the counters: the next episode is valid again.
    e.reset(rng);
    CHECK(e.step(miqd::test::constant_action(e, 0.0f)).valid);
    mju_user_warning = previous;
  }
}

TEST_CASE("wrong action sizes and bad states throw") {
  MaMuJoCo e = make_task("walker2d-2x3");
  std::vector<float> u(5, 0.0f);
  CHECK_THROWS_AS(e.step(u), miqd::DimensionError);
  u.resize(7);
  CHECK_THROWS_AS(e.step(u), miqd::DimensionError);
  auto q = miqd::test::qpos_of(e);
  auto v = miqd::test::qvel_of(e);
  CHECK_THROWS_AS(e.set_state(std::span<const double>(q).first(3), v), miqd::DimensionError);
  q[0] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(e.set_state(q, v), miqd::NumericError);
  CHECK_THROWS_AS((void)e.observation(2), std::out_of_range);
}

TEST_CASE("copies share the model, evolve independently and reproduce the original exactly") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    MaMuJoCo a = make_task(name);
    miqd::Rng rng(miqd::test::seed());
    a.reset(rng);
    MaMuJoCo b = a;
    CHECK(b.model().get() == a.model().get());
    CHECK(&b.data() != &a.data());
    // Stepping the copy leaves the original untouched.
    const auto q0 = miqd::test::qpos_of(a);
    const auto u = miqd::test::constant_action(a, 0.4f);
    for (int s = 0; s < 10; ++s) b.step(u);
    CHECK(miqd::test::qpos_of(a) == q0);
    // Same actions from the same state: bit-identical trajectories.
    MaMuJoCo c = a;
    miqd::Rng noise(9);
    for (int s = 0; s < 40; ++s) {
      std::vector<float> w(u.size());
      for (auto& x : w) x = static_cast<float>(noise.uniform(-1.0, 1.0));
      const auto ra = a.step(w);
      const auto rc = c.step(w);
      REQUIRE(ra.reward == rc.reward);
      REQUIRE(ra.terminated == rc.terminated);
    }
    for (std::size_t i = 0; i < a.num_agents(); ++i) {
      const auto oa = a.observation(i), oc = c.observation(i);
      CHECK(std::vector<float>(oa.begin(), oa.end()) == std::vector<float>(oc.begin(), oc.end()));
    }
    const auto sa = a.state(), sc = c.state();
    CHECK(std::vector<float>(sa.begin(), sa.end()) == std::vector<float>(sc.begin(), sc.end()));
    CHECK(miqd::test::qvel_of(a) == miqd::test::qvel_of(c));
    // Copy assignment replaces the state too.
    b = a;
    CHECK(miqd::test::qpos_of(b) == miqd::test::qpos_of(a));
  }
}

TEST_CASE("unknown task names, bad options and malformed models are reported") {
  try {
    (void)make_task("hopper-3x1");
    FAIL("no exception");
  } catch (const miqd::ConfigError& e) {
    const std::string what = e.what();
    CHECK(what.find("hopper-3x1") != std::string::npos);
    CHECK(what.find("halfcheetah-2x3") != std::string::npos);
    CHECK(what.find("humanoid-9x8") != std::string::npos);
  }
  TaskOptions zero;
  zero.episode_length = 0;
  CHECK_THROWS_AS(make_task("ant-2x4", zero), miqd::ConfigError);
  TaskOptions bad_noise;
  bad_noise.reset_noise_scale = -1.0;
  CHECK_THROWS_AS(make_task("ant-2x4", bad_noise), miqd::ConfigError);
  try {
    (void)miqd::env::mujoco::load_model_from_string("<mujoco><worldbody><body>", "broken.xml");
    FAIL("no exception");
  } catch (const miqd::FormatError& e) {
    const std::string what = e.what();
    CHECK(what.find("broken.xml") != std::string::npos);
    CHECK(what.find("XML") != std::string::npos);  // MuJoCo's own parser message
  }
  TaskOptions missing;
  missing.model_path = "/nonexistent/cheetah.xml";
  CHECK_THROWS_AS(make_task("halfcheetah-2x3", missing), miqd::FormatError);
}

TEST_CASE("a user model file with the same structure reproduces the built-in model") {
  const std::string path = "miqd_test_walker2d.xml";
  {
    std::ofstream out(path);
    out << miqd::env::mujoco::models::walker2d_xml;
  }
  TaskOptions file;
  file.model_path = path;
  MaMuJoCo a = make_task("walker2d-2x3", file);
  MaMuJoCo b = make_task("walker2d-2x3");
  std::remove(path.c_str());
  miqd::Rng r1(5), r2(5);
  a.reset(r1);
  b.reset(r2);
  const auto u = miqd::test::constant_action(a, 0.3f);
  for (int s = 0; s < 20; ++s) CHECK(a.step(u).reward == b.step(u).reward);
  // A model without the expected joints is refused with the joint's name.
  const std::string bad = "miqd_test_bad.xml";
  {
    std::ofstream out(bad);
    out << miqd::env::mujoco::models::half_cheetah_xml;
  }
  file.model_path = bad;
  try {
    (void)make_task("walker2d-2x3", file);
    FAIL("no exception");
  } catch (const miqd::ConfigError& e) {
    CHECK(std::string(e.what()).find("thigh_joint") != std::string::npos);
  }
  std::remove(bad.c_str());
}

TEST_SUITE("slow") {
  TEST_CASE("full episodes of random actions stay valid and finite on every task") {
    for (auto name : miqd::env::mujoco::task_names()) {
      CAPTURE(std::string(name));
      MaMuJoCo e = make_task(name);
      miqd::Rng rng(miqd::test::seed());
      std::vector<float> u(miqd::test::total_actions(e));
      std::size_t steps = 0;
      while (steps < e.max_episode_steps()) {
        e.reset(rng);
        for (std::size_t s = 0; s < e.max_episode_steps(); ++s, ++steps) {
          for (auto& x : u) x = static_cast<float>(rng.uniform(-1.0, 1.0));
          const auto r = e.step(u);
          REQUIRE(r.valid);
          REQUIRE(std::isfinite(r.reward));
          for (float c : e.features()) REQUIRE((c == 0.0f || c == 1.0f));
          if (r.terminated) break;
        }
      }
    }
  }
}
