/**
 * @file
 * @brief render::Filmed, a MaMuJoCo task that hands a picture of every k-th state to a
 * callback while an episode runs: env::evaluate on it films the very episode whose return
 * it computes.
 */
#pragma once

#include <cstddef>
#include <cstdio>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/render/renderer.hpp>

namespace miqd::render {

/// @brief What the frame callback of a Filmed task is told besides the picture.
struct FrameInfo {
  std::size_t step = 0;                ///< control steps taken (0: the reset state)
  double episode_return = 0.0;         ///< the rewards summed so far
  std::vector<float> descriptor;       ///< the mean of the features so far (empty before step 1)
};

/**
 * @brief Wraps a MaMuJoCo task: the same task (every call forwarded, the simulation
 * untouched), whose reset state and every `steps_per_frame`-th state after it are rendered
 * and handed to `on_frame(rgb, info)`.
 *
 * @code{.cpp}
 * miqd::render::VideoWriter video("elite.mp4", 480, 480, 20.0);
 * miqd::render::Filmed filmed(env, renderer, 1, [&](auto rgb, const auto&) { video.write(rgb); });
 * auto result = miqd::env::evaluate(team, filmed, rng, options);   // result as without filming
 * @endcode
 *
 * The picture carries the step, the return so far and the running descriptor in its
 * top-left corner, after the lines of `caption` (e.g. the elite's cell and fitness). Copies
 * share the task, the renderer and the callback (env::Environment asks for copies; an
 * evaluation uses the one it is given). Models miqd::env::Environment.
 */
class Filmed {
 public:
  /// The frame callback: the picture (Renderer::frame_bytes() bytes) and what it shows.
  using OnFrame = std::function<void(std::span<const unsigned char>, const FrameInfo&)>;

  /**
   * @param env the task (filmed from its current simulation state on).
   * @param renderer a Renderer built for env's model.
   * @param steps_per_frame film every this many steps (>= 1; the reset state is frame 0).
   * @param on_frame receives each picture.
   * @param caption label/value lines drawn above the running numbers, e.g. {{"cell", "417"}}.
   * @param running whether to draw the running step, return and descriptor under them.
   */
  Filmed(env::mujoco::MaMuJoCo& env, Renderer& renderer, std::size_t steps_per_frame, OnFrame on_frame,
         std::vector<std::pair<std::string, std::string>> caption = {}, bool running = true)
      : env_(&env),
        renderer_(&renderer),
        every_(steps_per_frame),
        on_frame_(std::move(on_frame)),
        caption_(std::move(caption)),
        running_(running) {
    if (every_ == 0) throw ConfigError("render: steps_per_frame must be at least 1");
    frame_.resize(renderer.frame_bytes());
  }

  /// @brief Number of agents.
  [[nodiscard]] std::size_t num_agents() const { return env_->num_agents(); }
  /// @brief Agent i's observation size. @param i the agent.
  [[nodiscard]] std::size_t observation_size(std::size_t i) const { return env_->observation_size(i); }
  /// @brief Agent i's action size. @param i the agent.
  [[nodiscard]] std::size_t action_size(std::size_t i) const { return env_->action_size(i); }
  /// @brief Size of the global state.
  [[nodiscard]] std::size_t state_size() const { return env_->state_size(); }
  /// @brief Size of the per-step feature.
  [[nodiscard]] std::size_t feature_size() const { return env_->feature_size(); }
  /// @brief The episode length.
  [[nodiscard]] std::size_t max_episode_steps() const { return env_->max_episode_steps(); }
  /// @brief The task's lowest per-step reward.
  [[nodiscard]] double lowest_step_reward() const { return env_->lowest_step_reward(); }
  /// @brief Agent i's observation. @param i the agent.
  [[nodiscard]] std::span<const float> observation(std::size_t i) const { return env_->observation(i); }
  /// @brief The global state.
  [[nodiscard]] std::span<const float> state() const { return env_->state(); }
  /// @brief The per-step feature phi(s_t).
  [[nodiscard]] std::span<const float> features() const { return env_->features(); }

  /// Resets the task and films its reset state.
  void reset(Rng& rng) {
    env_->reset(rng);
    info_ = FrameInfo{};
    sums_.assign(env_->feature_size(), 0.0);
    film();
  }

  /// Steps the task; films the state reached every steps_per_frame steps.
  env::StepResult step(std::span<const float> u) {
    env::StepResult r = env_->step(u);
    if (!r.valid) return r;
    ++info_.step;
    info_.episode_return += r.reward;
    const auto phi = env_->features();
    for (std::size_t k = 0; k < sums_.size(); ++k) sums_[k] += phi[k];
    if (info_.step % every_ == 0) film();
    return r;
  }

 private:
  void film() {
    info_.descriptor.clear();
    if (info_.step > 0) {
      for (const double s : sums_) info_.descriptor.push_back(static_cast<float>(s / static_cast<double>(info_.step)));
    }
    std::string left, right;
    for (const auto& [label, value] : caption_) {
      left += (left.empty() ? "" : "\n") + label;
      right += (right.empty() ? "" : "\n") + value;
    }
    if (!running_) {
      renderer_->render(env_->data(), frame_, left, right);
      on_frame_(frame_, info_);
      return;
    }
    if (!left.empty()) {
      left += "\n";
      right += "\n";
    }
    char text[64];
    std::snprintf(text, sizeof text, "%zu / %zu", info_.step, env_->max_episode_steps());
    left += "step\nreturn";
    right += text;
    std::snprintf(text, sizeof text, "\n%.2f", info_.episode_return);
    right += text;
    if (!info_.descriptor.empty()) {
      left += "\ndescriptor";
      right += "\n";
      for (std::size_t k = 0; k < info_.descriptor.size(); ++k) {
        std::snprintf(text, sizeof text, "%s%.3f", k ? " " : "", static_cast<double>(info_.descriptor[k]));
        right += text;
      }
    }
    renderer_->render(env_->data(), frame_, left, right);
    on_frame_(frame_, info_);
  }

  env::mujoco::MaMuJoCo* env_;
  Renderer* renderer_;
  std::size_t every_;
  OnFrame on_frame_;
  std::vector<std::pair<std::string, std::string>> caption_;
  bool running_ = true;
  FrameInfo info_;
  std::vector<double> sums_;
  std::vector<unsigned char> frame_;
};

static_assert(env::Environment<Filmed>, "Filmed must model miqd::env::Environment");

}  // namespace miqd::render
