// Rewards, resets, feet contacts and termination of the MaMuJoCo tasks, recomputed from
// the simulation state with the Gymnasium v4 formulas.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>

#include "env/mujoco/support.hpp"
#include "support/seed.hpp"

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;
using miqd::env::mujoco::TaskOptions;

namespace {

// Forward position as Gymnasium v4 reads it, computed here from mjData directly.
double forward_position(const MaMuJoCo& e) {
  const mjModel* m = e.model().get();
  const mjData& d = e.data();
  switch (e.robot()) {
    case miqd::env::mujoco::Robot::half_cheetah:
    case miqd::env::mujoco::Robot::walker2d:
      return d.qpos[0];
    case miqd::env::mujoco::Robot::ant:
      return d.xpos[3 * 1];  // body 1 = torso
    case miqd::env::mujoco::Robot::humanoid: {
      double mx = 0.0, mass = 0.0;
      for (int b = 0; b < m->nbody; ++b) {
        mx += m->body_mass[b] * d.xipos[3 * b];
        mass += m->body_mass[b];
      }
      return mx / mass;
    }
  }
  return 0.0;
}

// The geom of each foot, as the documentation of MaMuJoCo::features() lists them.
const char* foot_geom(miqd::env::mujoco::Robot robot, std::size_t f) {
  using miqd::env::mujoco::Robot;
  static constexpr const char* ant[] = {"left_ankle_geom", "right_ankle_geom", "third_ankle_geom",
                                        "fourth_ankle_geom"};
  switch (robot) {
    case Robot::half_cheetah:
      return f == 0 ? "bfoot" : "ffoot";
    case Robot::walker2d:
      return f == 0 ? "foot_geom" : "foot_left_geom";
    case Robot::ant:
      return ant[f];
    case Robot::humanoid:
      return f == 0 ? "right_foot" : "left_foot";
  }
  return "";
}

}  // namespace

TEST_CASE("rewards equal the v4 formulas recomputed from logged positions") {
  struct R {
    const char* task;
    double forward_w, ctrl_w, healthy, ctrl_scale;
  };
  for (const R& r :
       {R{"halfcheetah-2x3", 1.0, 0.1, 0.0, 1.0}, R{"ant-4x2", 1.0, 0.5, 1.0, 1.0},
        R{"walker2d-2x3", 1.0, 1e-3, 1.0, 1.0}, R{"humanoid-9x8", 1.25, 0.1, 5.0, 0.4}}) {
    for (float a : {0.0f, 0.5f}) {
      CAPTURE(r.task);
      CAPTURE(a);
      MaMuJoCo e = make_task(r.task);
      miqd::Rng rng(miqd::test::seed());
      e.reset(rng);
      const auto u = miqd::test::constant_action(e, a);
      const double ctrl = a * r.ctrl_scale;
      const double ctrl_cost = r.ctrl_w * static_cast<double>(u.size()) * ctrl * ctrl;
      double moved = 0.0;
      for (int s = 0; s < 30; ++s) {
        const double before = forward_position(e);
        const auto res = e.step(u);
        REQUIRE(res.valid);
        const double after = forward_position(e);
        const double expect = r.forward_w * (after - before) / e.dt() + r.healthy - ctrl_cost;
        CHECK(res.reward == doctest::Approx(expect).epsilon(1e-12));
        moved += std::abs(after - before);
        if (res.terminated) break;
      }
      CHECK(moved > 1e-3);  // the velocity term was exercised
    }
  }
}

TEST_CASE("reset is deterministic by seed, different seeds differ, noise stays in range") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    MaMuJoCo a = make_task(name);
    MaMuJoCo b = make_task(name);
    miqd::Rng r1(miqd::test::seed()), r2(miqd::test::seed()), r3(miqd::test::seed() + 1);
    a.reset(r1);
    b.reset(r2);
    const auto qa = miqd::test::qpos_of(a);
    CHECK(qa == miqd::test::qpos_of(b));
    CHECK(miqd::test::qvel_of(a) == miqd::test::qvel_of(b));
    b.reset(r3);
    CHECK(qa != miqd::test::qpos_of(b));
    const mjModel* m = a.model().get();
    const double s = (a.robot() == miqd::env::mujoco::Robot::walker2d)   ? 5e-3
                     : (a.robot() == miqd::env::mujoco::Robot::humanoid) ? 1e-2
                                                                         : 0.1;
    for (int i = 0; i < m->nq; ++i)
      CHECK(std::abs(qa[static_cast<std::size_t>(i)] - m->qpos0[i]) <= s);
    CHECK(a.data().time == 0.0);
  }
  // Walker2d and Humanoid draw qvel uniformly in [-s, s]; HalfCheetah draws s N(0, 1),
  // which leaves [-s, s] for about a third of its components.
  MaMuJoCo w = make_task("walker2d-2x3");
  miqd::Rng rw(7);
  w.reset(rw);
  for (double v : miqd::test::qvel_of(w)) CHECK(std::abs(v) <= 5e-3);
  MaMuJoCo h = make_task("halfcheetah-2x3");
  int outside = 0;
  for (int k = 0; k < 20; ++k) {
    miqd::Rng rh(100 + static_cast<std::uint64_t>(k));
    h.reset(rh);
    for (double v : miqd::test::qvel_of(h)) outside += std::abs(v) > 0.1;
  }
  CHECK(outside > 20);  // 180 draws, about 57 expected outside one sigma
  // Overriding the noise with 0 gives qpos0 and rest exactly.
  TaskOptions quiet;
  quiet.reset_noise_scale = 0.0;
  MaMuJoCo z = make_task("ant-2x4", quiet);
  miqd::Rng rz(1);
  z.reset(rz);
  const mjModel* m = z.model().get();
  for (int i = 0; i < m->nq; ++i) CHECK(z.data().qpos[i] == m->qpos0[i]);
  for (double v : miqd::test::qvel_of(z)) CHECK(v == 0.0);
}

TEST_CASE("a robot dropped from the air reports no foot contact until it lands") {
  for (auto name : miqd::env::mujoco::task_names()) {
    CAPTURE(std::string(name));
    MaMuJoCo e = make_task(name);
    miqd::Rng rng(miqd::test::seed());
    e.reset(rng);
    auto q = miqd::test::qpos_of(e);
    const int z = (e.robot() == miqd::env::mujoco::Robot::ant ||
                   e.robot() == miqd::env::mujoco::Robot::humanoid)
                      ? 2
                      : 1;
    q[static_cast<std::size_t>(z)] += 1.0;  // one metre higher
    e.set_state(q, miqd::test::qvel_of(e));
    for (float c : e.features()) CHECK(c == 0.0f);
    // Free fall of one metre takes sqrt(2 / 9.81) = 0.45 s: nothing can touch before 0.4 s.
    const auto u = miqd::test::constant_action(e, 0.0f);
    const int flight = static_cast<int>(0.4 / e.dt());
    const mjModel* m = e.model().get();
    int first_contact = -1;
    for (int s = 0; s < 3 * flight && first_contact < 0; ++s) {
      const auto r = e.step(u);
      REQUIRE(r.valid);
      for (float c : e.features()) {
        if (c != 0.0f && first_contact < 0) first_contact = s;
      }
    }
    CHECK(first_contact >= flight);
    REQUIRE(first_contact >= 0);
    // The flag agrees with the geometry: a flagged foot's lowest point lies within the
    // contact margin above (or below) the floor.
    for (std::size_t f = 0; f < e.feature_size(); ++f) {
      if (e.features()[f] == 0.0f) continue;
      const int g = mj_name2id(m, mjOBJ_GEOM, foot_geom(e.robot(), f));
      REQUIRE(g >= 0);
      CHECK(miqd::test::lowest_point(m, e.data(), g) < m->geom_margin[g] + 0.02);
    }
  }
}

TEST_CASE("standing robots touch with their feet even inside a positive margin") {
  // After 20 zero-action steps every robot rests on the floor (Ant: contact distance +0.0098
  // inside its 0.01 margin), so a "dist <= 0" test would miss them.
  TaskOptions quiet;
  quiet.reset_noise_scale = 0.0;
  MaMuJoCo ant = make_task("ant-4x2", quiet);
  miqd::Rng rng(1);
  ant.reset(rng);
  const auto u = miqd::test::constant_action(ant, 0.0f);
  for (int s = 0; s < 20; ++s) ant.step(u);
  for (float c : ant.features()) CHECK(c == 1.0f);
  bool positive = false;
  for (int c = 0; c < ant.data().ncon; ++c) positive = positive || ant.data().contact[c].dist > 0;
  CHECK(positive);
  MaMuJoCo hc = make_task("halfcheetah-2x3", quiet);
  hc.reset(rng);
  const auto uh = miqd::test::constant_action(hc, 0.0f);
  for (int s = 0; s < 20; ++s) hc.step(uh);
  CHECK(hc.features()[0] == 1.0f);
  CHECK(hc.features()[1] == 1.0f);
}

TEST_CASE("Walker2d, Humanoid and Ant terminate when unhealthy; HalfCheetah never") {
  SUBCASE("Walker2d falls under zero action") {
    MaMuJoCo e = make_task("walker2d-2x3");
    miqd::Rng rng(miqd::test::seed());
    e.reset(rng);
    const auto u = miqd::test::constant_action(e, 0.0f);
    int end = -1;
    for (int s = 0; s < 400 && end < 0; ++s) {
      const auto r = e.step(u);
      REQUIRE(r.valid);
      const double z = e.data().qpos[1], pitch = e.data().qpos[2];
      const bool healthy = 0.8 < z && z < 2.0 && -1.0 < pitch && pitch < 1.0;
      CHECK(r.terminated == !healthy);
      if (r.terminated) end = s;
    }
    CHECK(end > 10);
  }
  SUBCASE("Humanoid collapses under zero action") {
    MaMuJoCo e = make_task("humanoid-9x8");
    miqd::Rng rng(miqd::test::seed());
    e.reset(rng);
    const auto u = miqd::test::constant_action(e, 0.0f);
    int end = -1;
    for (int s = 0; s < 200 && end < 0; ++s) {
      const auto r = e.step(u);
      const double z = e.data().qpos[2];
      CHECK(r.terminated == !(1.0 < z && z < 2.0));
      if (r.terminated) end = s;
    }
    CHECK(end > 5);
    CHECK(end < 100);
  }
  SUBCASE("Ant above the healthy height range") {
    MaMuJoCo e = make_task("ant-2x4");
    miqd::Rng rng(miqd::test::seed());
    e.reset(rng);
    const auto u = miqd::test::constant_action(e, 0.0f);
    CHECK_FALSE(e.step(u).terminated);
    auto q = miqd::test::qpos_of(e);
    q[2] = 3.0;
    e.set_state(q, miqd::test::qvel_of(e));
    const double before = forward_position(e);
    const auto r = e.step(u);
    CHECK(r.terminated);
    CHECK(r.valid);
    // v4 pays the healthy reward on the terminating step too.
    CHECK(r.reward == doctest::Approx((forward_position(e) - before) / e.dt() + 1.0));
  }
  SUBCASE("HalfCheetah") {
    MaMuJoCo e = make_task("halfcheetah-6x1");
    miqd::Rng rng(miqd::test::seed());
    e.reset(rng);
    const auto u = miqd::test::constant_action(e, 1.0f);
    for (int s = 0; s < 100; ++s) CHECK_FALSE(e.step(u).terminated);
  }
}
