// Helpers shared by the MaMuJoCo tests: zero/constant actions, direct reads of mjData and
// random teams.
#pragma once

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/nn/team.hpp>

namespace miqd::test {

inline std::size_t total_actions(const env::mujoco::MaMuJoCo& e) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < e.num_agents(); ++i) n += e.action_size(i);
  return n;
}

inline std::vector<float> constant_action(const env::mujoco::MaMuJoCo& e, float v) {
  return std::vector<float>(total_actions(e), v);
}

inline std::vector<double> qpos_of(const env::mujoco::MaMuJoCo& e) {
  const auto& d = e.data();
  return {d.qpos, d.qpos + e.model()->nq};
}

inline std::vector<double> qvel_of(const env::mujoco::MaMuJoCo& e) {
  const auto& d = e.data();
  return {d.qvel, d.qvel + e.model()->nv};
}

// Height of the lowest point of a sphere or capsule geom, from its world pose.
inline double lowest_point(const mjModel* m, const mjData& d, int g) {
  const double r = m->geom_size[3 * g];
  const double z = d.geom_xpos[3 * g + 2];
  if (m->geom_type[g] == mjGEOM_CAPSULE) {
    const double half = m->geom_size[3 * g + 1];
    const double axis_z = d.geom_xmat[9 * g + 8];  // z component of the geom's z axis
    return z - half * std::abs(axis_z) - r;
  }
  return z - r;
}

// A team of actors (one hidden layer of 16) for a task, with weights drawn from `seed`.
struct Team {
  nn::TeamLayout layout;
  std::vector<float> params;
};

inline Team random_team(const env::mujoco::MaMuJoCo& env, std::uint64_t seed) {
  std::vector<std::size_t> obs, act;
  for (std::size_t i = 0; i < env.num_agents(); ++i) {
    obs.push_back(env.observation_size(i));
    act.push_back(env.action_size(i));
  }
  Team t{nn::TeamLayout::actors(obs, act, {16}), {}};
  t.params.resize(t.layout.num_parameters());
  Rng rng(seed);
  nn::init_team_uniform_fan_in(t.layout, std::span<float>(t.params), rng);
  return t;
}

}  // namespace miqd::test
