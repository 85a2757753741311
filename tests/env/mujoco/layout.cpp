// Sizes, partitions and observation layouts of the MaMuJoCo tasks against the reference
// numbers of Multi-Agent MuJoCo and Gymnasium v4.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/task_facts.hpp>

#include "env/mujoco/support.hpp"

using miqd::env::mujoco::make_task;
using miqd::env::mujoco::MaMuJoCo;
using miqd::env::mujoco::TaskOptions;

namespace {

struct Expected {
  const char* name;
  std::vector<std::size_t> obs0, obs1, act;
  std::size_t state, features;
  std::vector<std::vector<int>> actuators;
  int nu;
};

// Per-agent observation sizes with obs_k = 0 and 1, state, feet, and actuator ids in local
// action order (Gymnasium-Robotics' partitions; obs_k = 1 sizes are its published ones).
const std::vector<Expected> expected = {
    {"halfcheetah-2x3", {11, 11}, {12, 12}, {3, 3}, 17, 2, {{0, 1, 2}, {3, 4, 5}}, 6},
    {"halfcheetah-6x1",
     {7, 7, 7, 7, 7, 7},
     {9, 9, 8, 9, 9, 8},
     {1, 1, 1, 1, 1, 1},
     17,
     2,
     {{0}, {1}, {2}, {3}, {4}, {5}},
     6},
    {"ant-2x4", {61, 61}, {63, 63}, {4, 4}, 27, 4, {{2, 3, 4, 5}, {6, 7, 0, 1}}, 8},
    {"ant-4x2",
     {39, 39, 39, 39},
     {42, 42, 42, 42},
     {2, 2, 2, 2},
     27,
     4,
     {{2, 3}, {4, 5}, {6, 7}, {0, 1}},
     8},
    {"walker2d-2x3", {11, 11}, {12, 12}, {3, 3}, 17, 2, {{2, 1, 0}, {5, 4, 3}}, 6},
    {"humanoid-9x8",
     {236, 167},
     {242, 170},
     {9, 8},
     376,
     2,
     {{2, 0, 1, 11, 12, 13, 14, 15, 16}, {3, 5, 4, 6, 7, 9, 8, 10}},
     17},
};

float f(double x) { return static_cast<float>(x); }

}  // namespace

TEST_CASE("every task has the documented sizes and a partition covering each actuator once") {
  REQUIRE(miqd::env::mujoco::task_names().size() == expected.size());
  for (const auto& ex : expected) {
    CAPTURE(ex.name);
    TaskOptions k1;
    k1.obs_k = 1;
    const MaMuJoCo e0 = make_task(ex.name);
    const MaMuJoCo e1 = make_task(ex.name, k1);
    REQUIRE(e0.num_agents() == ex.obs0.size());
    CHECK(e0.model()->nu == ex.nu);
    std::vector<int> cover(static_cast<std::size_t>(ex.nu), 0);
    for (std::size_t i = 0; i < e0.num_agents(); ++i) {
      CAPTURE(i);
      CHECK(e0.observation_size(i) == ex.obs0[i]);
      CHECK(e1.observation_size(i) == ex.obs1[i]);
      CHECK(e0.observation(i).size() == ex.obs0[i]);
      CHECK(e0.action_size(i) == ex.act[i]);
      const auto acts = e0.actuators(i);
      CHECK(std::vector<int>(acts.begin(), acts.end()) == ex.actuators[i]);
      for (int a : acts) ++cover[static_cast<std::size_t>(a)];
    }
    CHECK(std::all_of(cover.begin(), cover.end(), [](int c) { return c == 1; }));
    CHECK(e0.state_size() == ex.state);
    CHECK(e0.state().size() == ex.state);
    CHECK(e0.feature_size() == ex.features);
    CHECK(e0.features().size() == ex.features);
    CHECK(e0.feature_names().size() == ex.features);
    CHECK(e0.max_episode_steps() == 1000);
  }
}

TEST_CASE("the built-in models have the Gymnasium v4 masses, time steps and frame skips") {
  struct M {
    const char* task;
    double mass, timestep;
    int frame_skip, nq, nv;
  };
  for (const M& r :
       {M{"halfcheetah-2x3", 14.0, 0.01, 5, 9, 9}, M{"ant-4x2", 0.91088, 0.01, 5, 15, 14},
        M{"walker2d-2x3", 23.67714, 0.002, 4, 9, 9},
        M{"humanoid-9x8", 42.11603, 0.003, 5, 24, 23}}) {
    CAPTURE(r.task);
    const MaMuJoCo e = make_task(r.task);
    const mjModel* m = e.model().get();
    double mass = 0.0;
    for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
    CHECK(mass == doctest::Approx(r.mass).epsilon(1e-5));
    CHECK(m->opt.timestep == r.timestep);
    CHECK(e.frame_skip() == r.frame_skip);
    CHECK(e.dt() == doctest::Approx(r.timestep * r.frame_skip));
    CHECK(m->nq == r.nq);
    CHECK(m->nv == r.nv);
  }
}

TEST_CASE("HalfCheetah observations gather the agent's joints, neighbours and root entries") {
  TaskOptions k1;
  k1.obs_k = 1;
  MaMuJoCo e = make_task("halfcheetah-2x3", k1);
  miqd::Rng rng(3);
  e.reset(rng);
  const auto u = miqd::test::constant_action(e, 0.3f);
  for (int s = 0; s < 5; ++s) e.step(u);
  const mjData& d = e.data();
  const double* q = d.qpos;
  const double* v = d.qvel;
  // Back leg: bfoot, bshin, bthigh (sorted by name), then the neighbour fthigh's qpos.
  const std::vector<float> back = {f(q[5]), f(v[5]), f(q[4]), f(v[4]), f(q[3]), f(v[3]),
                                   f(q[6]), f(q[1]), f(q[2]), f(v[0]), f(v[1]), f(v[2])};
  const auto o0 = e.observation(0);
  CHECK(std::vector<float>(o0.begin(), o0.end()) == back);
  const std::vector<float> front = {f(q[8]), f(v[8]), f(q[7]), f(v[7]), f(q[6]), f(v[6]),
                                    f(q[3]), f(q[1]), f(q[2]), f(v[0]), f(v[1]), f(v[2])};
  const auto o1 = e.observation(1);
  CHECK(std::vector<float>(o1.begin(), o1.end()) == front);
  // State: qpos[1:], qvel.
  const auto st = e.state();
  for (int i = 0; i < 8; ++i) CHECK(st[static_cast<std::size_t>(i)] == f(q[i + 1]));
  for (int i = 0; i < 9; ++i) CHECK(st[static_cast<std::size_t>(8 + i)] == f(v[i]));
}

TEST_CASE("HalfCheetah 6x1 with obs_k = 1: the foot sees the shin's position") {
  TaskOptions k1;
  k1.obs_k = 1;
  MaMuJoCo e = make_task("halfcheetah-6x1", k1);
  miqd::Rng rng(4);
  e.reset(rng);
  const double* q = e.data().qpos;
  const double* v = e.data().qvel;
  const std::vector<float> bfoot = {f(q[5]), f(v[5]), f(q[4]), f(q[1]),
                                    f(q[2]), f(v[0]), f(v[1]), f(v[2])};
  const auto o = e.observation(2);
  CHECK(std::vector<float>(o.begin(), o.end()) == bfoot);
  // bthigh's neighbours are bshin and fthigh, in name order.
  const auto o0 = e.observation(0);
  CHECK(o0[2] == f(q[4]));
  CHECK(o0[3] == f(q[6]));
}

TEST_CASE("Ant observations carry clipped contact-force rows of the leg bodies") {
  MaMuJoCo e = make_task("ant-2x4");
  miqd::Rng rng(5);
  e.reset(rng);
  const auto u = miqd::test::constant_action(e, 0.0f);
  for (int s = 0; s < 20; ++s) e.step(u);  // standing: feet carry the weight
  const mjData& d = e.data();
  auto cf = [&](int body, int k) { return f(std::clamp(d.cfrc_ext[6 * body + k], -1.0, 1.0)); };
  const auto o = e.observation(0);
  // ankle_1: q8, v7, then the rows of bodies 2, 3, 4.
  CHECK(o[0] == f(d.qpos[8]));
  CHECK(o[1] == f(d.qvel[7]));
  for (int k = 0; k < 6; ++k) CHECK(o[2 + static_cast<std::size_t>(k)] == cf(2, k));
  for (int k = 0; k < 6; ++k) CHECK(o[14 + static_cast<std::size_t>(k)] == cf(4, k));
  // The robot rests on its feet, so mj_rnePostConstraint reported contact forces.
  double load = 0.0;
  for (int k = 0; k < 6 * 14; ++k) load += std::abs(d.cfrc_ext[k]);
  CHECK(load > 0.1);
  // Root entries close every observation: qpos[2..6], qvel[0..5].
  const std::size_t n = o.size();
  for (int i = 0; i < 5; ++i) CHECK(o[n - 11 + static_cast<std::size_t>(i)] == f(d.qpos[2 + i]));
  for (int i = 0; i < 6; ++i) CHECK(o[n - 6 + static_cast<std::size_t>(i)] == f(d.qvel[i]));
  // State: qpos[2:], qvel.
  const auto st = e.state();
  CHECK(st[0] == f(d.qpos[2]));
  CHECK(st[13] == f(d.qvel[0]));
  TaskOptions joints;
  joints.joint_states_only = true;
  CHECK(make_task("ant-2x4", joints).observation_size(0) == 8 + 11);
}

TEST_CASE("Humanoid observations: joint, body-row and actuator-force entries in node order") {
  MaMuJoCo e = make_task("humanoid-9x8");
  miqd::Rng rng(6);
  e.reset(rng);
  const auto u = miqd::test::constant_action(e, 0.2f);
  for (int s = 0; s < 25; ++s) e.step(u);  // the feet touch down by step 20
  const mjData& d = e.data();
  const auto o = e.observation(0);
  // abdomen_x (qpos 9, qvel 8) first: qpos, qvel, cinert of bodies 3, 4, 7, cvel of the same,
  // qfrc_actuator[8], cfrc_ext of the same bodies.
  CHECK(o[0] == f(d.qpos[9]));
  CHECK(o[1] == f(d.qvel[8]));
  for (int k = 0; k < 10; ++k) CHECK(o[2 + static_cast<std::size_t>(k)] == f(d.cinert[30 + k]));
  for (int k = 0; k < 10; ++k) CHECK(o[22 + static_cast<std::size_t>(k)] == f(d.cinert[70 + k]));
  for (int k = 0; k < 6; ++k) CHECK(o[32 + static_cast<std::size_t>(k)] == f(d.cvel[18 + k]));
  CHECK(o[50] == f(d.qfrc_actuator[8]));
  for (int k = 0; k < 6; ++k) CHECK(o[51 + static_cast<std::size_t>(k)] == f(d.cfrc_ext[18 + k]));
  // State: qpos[2:], qvel, cinert, cvel, qfrc_actuator, cfrc_ext.
  const auto st = e.state();
  CHECK(st[0] == f(d.qpos[2]));
  CHECK(st[22] == f(d.qvel[0]));
  CHECK(st[45 + 10] == f(d.cinert[10]));
  CHECK(st[185 + 6] == f(d.cvel[6]));
  CHECK(st[269 + 6] == f(d.qfrc_actuator[6]));
  CHECK(st[292 + 6 * 5 + 5] == f(d.cfrc_ext[35]));
  bool any_force = false;
  for (std::size_t k = 292; k < 376; ++k) any_force = any_force || st[k] != 0.0f;
  CHECK(any_force);  // mj_rnePostConstraint ran
}

TEST_CASE("Walker2d: the state clips qvel to [-10, 10], local observations do not") {
  MaMuJoCo e = make_task("walker2d-2x3");
  auto q = miqd::test::qpos_of(e);
  auto v = miqd::test::qvel_of(e);
  v[0] = 25.0;
  v[5] = -30.0;
  e.set_state(q, v);
  const auto st = e.state();
  CHECK(st[8] == 10.0f);
  CHECK(st[8 + 5] == -10.0f);
  const auto o = e.observation(0);  // foot_joint q5 v5 first
  CHECK(o[1] == -30.0f);
  CHECK(o[o.size() - 3] == 25.0f);  // root qvel[0]
}

TEST_CASE("each robot declares QDax's reward offset as its lowest per-step reward, and its unit box") {
  struct Expected {
    const char* task;
    double lowest;
  };
  // QDax's per-robot reward offsets (qdax/environments/__init__.py), negated.
  for (const Expected& e : {Expected{"halfcheetah-2x3", -9.231}, Expected{"ant-4x2", -3.24},
                            Expected{"walker2d-2x3", -1.413}, Expected{"humanoid-9x8", 0.0}}) {
    CAPTURE(e.task);
    miqd::env::mujoco::TaskOptions options;
    options.episode_length = 250;
    const miqd::env::mujoco::MaMuJoCo env(e.task, options);
    CHECK(miqd::env::lowest_step_reward(env) == e.lowest);
    CHECK(miqd::env::fitness_offset(env, env.max_episode_steps()) == doctest::Approx(std::min(0.0, e.lowest) * 250));
    CHECK(miqd::env::descriptor_box(env).unit());  // feet contacts
  }
}
