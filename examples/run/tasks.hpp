// The tasks miqd-run offers: their names, the environment each name builds, and what
// --list says about them (read from the environments themselves).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/env/coop_point.hpp>
#ifdef MIQD_HAS_MUJOCO
#include <miqd/env/mujoco/mamujoco.hpp>
#endif

#include "algorithms.hpp"
#include "config.hpp"
#include "usage_error.hpp"

namespace run {

/// The cheap task, built without MuJoCo: two point agents (env::CoopPoint).
inline constexpr const char* kCheapTask = "coop-point";

/// The task names --task accepts, in the order --list shows them.
inline std::vector<std::string> task_names() {
  std::vector<std::string> names;
#ifdef MIQD_HAS_MUJOCO
  for (auto n : miqd::env::mujoco::task_names()) names.emplace_back(n);
#endif
  names.emplace_back(kCheapTask);
  return names;
}

/// The cheap task with episodes of `episode_length` steps.
inline miqd::env::CoopPoint make_env(std::type_identity<miqd::env::CoopPoint>, const std::string& /*task*/,
                                     std::size_t episode_length) {
  miqd::env::CoopPointParams p;
  p.episode_length = episode_length;
  return miqd::env::CoopPoint(p);
}

#ifdef MIQD_HAS_MUJOCO
/// The MaMuJoCo task `task` with episodes of `episode_length` steps.
inline miqd::env::mujoco::MaMuJoCo make_env(std::type_identity<miqd::env::mujoco::MaMuJoCo>,
                                            const std::string& task, std::size_t episode_length) {
  miqd::env::mujoco::TaskOptions options;
  options.episode_length = episode_length;
  return miqd::env::mujoco::make_task(task, options);
}
#endif

/**
 * Builds the environment of `task` and returns `use(env, descriptor_names)`: one call per
 * environment type (the cheap task, MaMuJoCo). make_env() of the same type builds it again,
 * e.g. with another episode length.
 */
template <class Use>
int with_task(const std::string& task, std::size_t episode_length, Use&& use) {
  if (task == kCheapTask) {
    const std::vector<std::string> names = {"mean x0", "mean x1"};
    return use(make_env(std::type_identity<miqd::env::CoopPoint>{}, task, episode_length), names);
  }
#ifdef MIQD_HAS_MUJOCO
  auto env = make_env(std::type_identity<miqd::env::mujoco::MaMuJoCo>{}, task, episode_length);
  std::vector<std::string> feet;
  for (std::size_t k = 0; k < env.feature_size(); ++k) feet.push_back("foot " + std::to_string(k) + " contact");
  return use(std::move(env), feet);
#else
  throw UsageError("this build has no MuJoCo; only --task coop-point is available");
#endif
}

/// An --archive shape as text, e.g. "grid:32x32" (what 'auto' resolves to).
inline std::string archive_text(const ArchiveShape& shape) {
  std::string s = shape.cvt ? "cvt:" : "grid:";
  for (std::size_t k = 0; k < shape.cells.size(); ++k) {
    if (k > 0) s += 'x';
    s += std::to_string(shape.cells[k]);
  }
  return s;
}

/// What --list prints: per task its agents' observation and action sizes, the descriptor's
/// dimension and the grid 'auto' gives it; then the algorithms, one line each.
inline void print_list(std::FILE* out) {
  struct Row {
    std::string task, agents, observations, actions, descriptor, archive, axes;
  };
  std::vector<Row> rows = {
      {"task", "agents", "observation sizes", "action sizes", "descriptor", "--archive auto", "descriptor axes"}};
  auto sizes = [](std::size_t n, auto&& size_of) {
    std::string s;
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0) s += ' ';
      s += std::to_string(size_of(i));
    }
    return s;
  };
  for (const auto& task : task_names()) {
    with_task(task, Config{}.episode_length, [&](const auto& env, const std::vector<std::string>& names) {
      const std::size_t n = env.num_agents();
      std::string axes;
      for (const auto& name : names) axes += (axes.empty() ? "" : ", ") + name;
      rows.push_back({task, std::to_string(n), sizes(n, [&](std::size_t i) { return env.observation_size(i); }),
                      sizes(n, [&](std::size_t i) { return env.action_size(i); }), std::to_string(env.feature_size()),
                      archive_text(parse_archive("auto", env.feature_size())), axes});
      return 0;
    });
  }
  std::size_t w[6] = {};
  for (const auto& r : rows) {
    const std::string* cols[6] = {&r.task, &r.agents, &r.observations, &r.actions, &r.descriptor, &r.archive};
    for (int k = 0; k < 6; ++k) w[k] = std::max(w[k], cols[k]->size());
  }
  std::fprintf(out, "tasks (sizes per agent, in agent order):\n");
  for (const auto& r : rows) {
    std::fprintf(out, "  %-*s  %-*s  %-*s  %-*s  %-*s  %-*s  %s\n", static_cast<int>(w[0]), r.task.c_str(),
                 static_cast<int>(w[1]), r.agents.c_str(), static_cast<int>(w[2]), r.observations.c_str(),
                 static_cast<int>(w[3]), r.actions.c_str(), static_cast<int>(w[4]), r.descriptor.c_str(),
                 static_cast<int>(w[5]), r.archive.c_str(), r.axes.c_str());
  }
  std::size_t name_width = 0;
  for (const auto& a : algorithms()) name_width = std::max(name_width, a.name.size());
  std::fprintf(out, "\nalgorithms:\n");
  for (const auto& a : algorithms())
    std::fprintf(out, "  %-*s  %s\n", static_cast<int>(name_width), a.name.c_str(), a.description.c_str());
}

}  // namespace run
