/**
 * @file
 * @brief render::Renderer, pictures of a MaMuJoCo task's state through MuJoCo's own renderer
 * (mjv_updateScene, mjr_render) into an offscreen buffer of a HeadlessGl context.
 *
 * The task's model carries no cameras, lights or materials (they do not change the
 * dynamics); the renderer draws on a copy of it with visual settings of its own: each
 * agent's limbs in its own colour, a headlight and a key light, a floor grid that shows the
 * motion under the tracking camera, and text (step, return, descriptor) in a corner.
 */
#pragma once

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/render/gl_context.hpp>

namespace miqd::render {

/// @brief What a Renderer draws and how large; every field has a default.
struct RenderOptions {
  int width = 480;   ///< frame width in pixels (>= 16)
  int height = 480;  ///< frame height in pixels (>= 16)
  /// Camera distance to the tracked body in metres; 0: the robot's default (4 m; 5 m for Ant).
  double distance = 0.0;
  double elevation = -20.0;  ///< camera elevation in degrees (negative: from above)
  /// Camera azimuth in degrees; NaN: the robot's default (a side view: 90 for the planar
  /// robots, 135 for Ant and Humanoid).
  double azimuth = std::nan("");
  bool grid = true;  ///< draw a 1 m floor grid around the robot (motion is invisible on a plain floor)
  /// Size of the overlay text in percent of MuJoCo's normal font (50 to 300, in steps of 50).
  int font_scale = 150;
};

/**
 * @brief Renders states of one MaMuJoCo task as RGB frames.
 *
 * @code{.cpp}
 * auto env = miqd::env::mujoco::make_task("halfcheetah-2x3");
 * miqd::render::Renderer renderer(env, {.width = 480, .height = 480});
 * std::vector<unsigned char> rgb = renderer.render(env.data(), {"step 0"});
 * @endcode
 *
 * The camera follows the robot's root body (aimed at its centre of mass, from a fixed
 * distance and angle), as Gymnasium's default views of these tasks do; a picture depends on
 * the state alone. A frame is width x height x 3 bytes, the top row first.
 * render() reads the given state and changes nothing of it: rendering does not touch the
 * simulation (an episode's return is the same with and without pictures). The Renderer owns
 * its context and makes it current for each frame, so several renderers can take turns on
 * one thread; use each from one thread at a time.
 */
class Renderer {
 public:
  /**
   * @brief Prepares the scene for `env`'s model.
   * @param env the task (its model, agents and robot kind).
   * @param options size, camera and grid.
   * @throws miqd::ConfigError on a size below 16 pixels; miqd::Error when no OpenGL context
   *         can be made (see HeadlessGl).
   */
  explicit Renderer(const env::mujoco::MaMuJoCo& env, const RenderOptions& options = {})
      : options_(options), gl_(std::make_unique<HeadlessGl>()) {
    if (options_.font_scale < 50 || options_.font_scale > 300 || options_.font_scale % 50 != 0) {
      throw ConfigError("render: font_scale must be 50, 100, ..., 300, got " + std::to_string(options_.font_scale));
    }
    if (options_.width < 16 || options_.height < 16) {
      throw ConfigError("render: frames must be at least 16 x 16 pixels, got " + std::to_string(options_.width) +
                        " x " + std::to_string(options_.height));
    }
    model_ = Model(mj_copyModel(nullptr, env.model().get()));
    data_ = Data(mj_makeData(model_.get()));
    dress(env);
    mjv_defaultScene(&scene_);
    mjv_defaultOption(&option_);
    mjv_defaultCamera(&camera_);
    mjr_defaultContext(&context_);
    mjv_makeScene(model_.get(), &scene_, model_->ngeom + kGridLines + 200);
    mjr_makeContext(model_.get(), &context_, options_.font_scale);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_);
    if (context_.offWidth < options_.width || context_.offHeight < options_.height) {
      throw Error("render: the offscreen buffer is " + std::to_string(context_.offWidth) + " x " +
                  std::to_string(context_.offHeight) + ", smaller than the frames asked for");
    }
    // A free camera aimed at the root body's centre of mass every frame (render()):
    // MuJoCo's tracking camera would follow it through a low-pass filter, so that a picture
    // would depend on the frames before it and not on the state alone.
    camera_.type = mjCAMERA_FREE;
    tracked_ = model_->nbody > 1 ? 1 : 0;
    const bool planar = env.robot() == env::mujoco::Robot::half_cheetah || env.robot() == env::mujoco::Robot::walker2d;
    camera_.distance = options_.distance > 0.0 ? options_.distance
                                               : (env.robot() == env::mujoco::Robot::ant ? 5.0 : 4.0);
    camera_.elevation = options_.elevation;
    camera_.azimuth = std::isnan(options_.azimuth) ? (planar ? 90.0 : 135.0) : options_.azimuth;
    pixels_.resize(static_cast<std::size_t>(options_.width) * static_cast<std::size_t>(options_.height) * 3);
  }

  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  ~Renderer() {
    try {
      gl_->make_current();  // MuJoCo frees its GL objects in the current context
    } catch (...) {
    }
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
  }

  /// @brief Frame width in pixels.
  [[nodiscard]] int width() const noexcept { return options_.width; }
  /// @brief Frame height in pixels.
  [[nodiscard]] int height() const noexcept { return options_.height; }
  /// @brief Bytes of one frame, width x height x 3.
  [[nodiscard]] std::size_t frame_bytes() const noexcept { return pixels_.size(); }
  /// @brief The OpenGL context's backend and implementation (HeadlessGl::description()).
  [[nodiscard]] const std::string& gl_description() const noexcept { return gl_->description(); }

  /**
   * @brief Draws the state `state` of the task's model into `rgb`.
   * @param state a simulation state of the model the Renderer was built for (only read).
   * @param rgb frame_bytes() bytes, written top row first, 3 bytes (R, G, B) per pixel.
   * @param left, right text drawn in the top-left corner, two columns (labels, values);
   *        lines separated by '\\n'; empty draws nothing.
   * @throws miqd::DimensionError when rgb is not frame_bytes() long.
   */
  void render(const mjData& state, std::span<unsigned char> rgb, const std::string& left = {},
              const std::string& right = {}) {
    miqd::detail::check_size("render: frame buffer", rgb.size(), pixels_.size());
    // Another renderer made on this thread made its own context current: take this one back.
    gl_->make_current();
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    // The state's positions, recomputed on the renderer's own data: the simulation's data
    // is left as it was, and the picture is of exactly this qpos.
    d->time = state.time;
    std::memcpy(d->qpos, state.qpos, sizeof(mjtNum) * static_cast<std::size_t>(m->nq));
    std::memcpy(d->qvel, state.qvel, sizeof(mjtNum) * static_cast<std::size_t>(m->nv));
    if (m->na > 0) std::memcpy(d->act, state.act, sizeof(mjtNum) * static_cast<std::size_t>(m->na));
    if (m->nmocap > 0) {
      std::memcpy(d->mocap_pos, state.mocap_pos, sizeof(mjtNum) * 3 * static_cast<std::size_t>(m->nmocap));
      std::memcpy(d->mocap_quat, state.mocap_quat, sizeof(mjtNum) * 4 * static_cast<std::size_t>(m->nmocap));
    }
    mj_forward(m, d);
    for (int k = 0; k < 3; ++k) camera_.lookat[k] = d->subtree_com[3 * tracked_ + k];
    mjv_updateScene(m, d, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
    if (options_.grid) add_grid();
    const mjrRect viewport{0, 0, options_.width, options_.height};
    mjr_render(viewport, &scene_, &context_);
    if (!left.empty() || !right.empty()) {
      mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, left.c_str(), right.empty() ? nullptr : right.c_str(),
                  &context_);
    }
    mjr_readPixels(pixels_.data(), nullptr, viewport, &context_);
    // OpenGL's rows run bottom to top; frames run top to bottom.
    const std::size_t row = static_cast<std::size_t>(options_.width) * 3;
    for (int y = 0; y < options_.height; ++y) {
      std::memcpy(rgb.data() + static_cast<std::size_t>(y) * row,
                  pixels_.data() + static_cast<std::size_t>(options_.height - 1 - y) * row, row);
    }
  }

  /// @brief As render() above, into a new frame.
  [[nodiscard]] std::vector<unsigned char> render(const mjData& state, const std::string& left = {},
                                                  const std::string& right = {}) {
    std::vector<unsigned char> rgb(frame_bytes());
    render(state, rgb, left, right);
    return rgb;
  }

 private:
  static constexpr int kGridHalfLines = 10;                    // lines each side of the robot
  static constexpr int kGridLines = 2 * (2 * kGridHalfLines + 1);

  struct ModelDeleter {
    void operator()(mjModel* m) const noexcept { mj_deleteModel(m); }
  };
  struct DataDeleter {
    void operator()(mjData* d) const noexcept { mj_deleteData(d); }
  };
  using Model = std::unique_ptr<mjModel, ModelDeleter>;
  using Data = std::unique_ptr<mjData, DataDeleter>;

  // Colours and lights on the renderer's copy of the model: each agent's bodies (those its
  // actuated joints move) in its colour, the rest of the robot grey, the floor dark blue.
  void dress(const env::mujoco::MaMuJoCo& env) {
    mjModel* m = model_.get();
    static constexpr std::array<std::array<float, 3>, 8> palette{{{0.90f, 0.55f, 0.20f},
                                                                  {0.25f, 0.55f, 0.90f},
                                                                  {0.35f, 0.75f, 0.35f},
                                                                  {0.85f, 0.30f, 0.45f},
                                                                  {0.65f, 0.45f, 0.85f},
                                                                  {0.90f, 0.80f, 0.25f},
                                                                  {0.30f, 0.80f, 0.80f},
                                                                  {0.60f, 0.60f, 0.60f}}};
    std::vector<int> agent_of_body(static_cast<std::size_t>(m->nbody), -1);
    for (std::size_t a = 0; a < env.num_agents(); ++a) {
      for (const int actuator : env.actuators(a)) {
        const int joint = m->actuator_trnid[2 * actuator];
        if (joint >= 0) agent_of_body[static_cast<std::size_t>(m->jnt_bodyid[joint])] = static_cast<int>(a);
      }
    }
    for (int g = 0; g < m->ngeom; ++g) {
      float* rgba = m->geom_rgba + 4 * g;
      const int body = m->geom_bodyid[g];
      if (body == 0) {
        rgba[0] = 0.16f, rgba[1] = 0.20f, rgba[2] = 0.26f;  // the floor
      } else if (const int a = agent_of_body[static_cast<std::size_t>(body)]; a >= 0) {
        const auto& c = palette[static_cast<std::size_t>(a) % palette.size()];
        rgba[0] = c[0], rgba[1] = c[1], rgba[2] = c[2];
      } else {
        rgba[0] = 0.75f, rgba[1] = 0.75f, rgba[2] = 0.72f;
      }
      rgba[3] = 1.0f;
      m->geom_matid[g] = -1;
    }
    m->vis.headlight.ambient[0] = m->vis.headlight.ambient[1] = m->vis.headlight.ambient[2] = 0.35f;
    m->vis.headlight.diffuse[0] = m->vis.headlight.diffuse[1] = m->vis.headlight.diffuse[2] = 0.65f;
    m->vis.headlight.specular[0] = m->vis.headlight.specular[1] = m->vis.headlight.specular[2] = 0.15f;
    m->vis.global.offwidth = std::max(m->vis.global.offwidth, options_.width);
    m->vis.global.offheight = std::max(m->vis.global.offheight, options_.height);
    m->vis.quality.offsamples = 4;
  }

  // Thin boxes on the floor every metre around the tracked body: under a tracking camera,
  // the robot moves against them.
  void add_grid() {
    const mjtNum* centre = data_->xpos + 3 * tracked_;
    const double cx = std::round(centre[0]), cy = std::round(centre[1]);
    const float colour[4] = {0.32f, 0.38f, 0.48f, 1.0f};
    const double half = kGridHalfLines;
    for (int axis = 0; axis < 2; ++axis) {
      for (int k = -kGridHalfLines; k <= kGridHalfLines; ++k) {
        if (scene_.ngeom >= scene_.maxgeom) return;
        mjvGeom* g = scene_.geoms + scene_.ngeom++;
        mjtNum size[3] = {axis == 0 ? half : 0.01, axis == 0 ? 0.01 : half, 0.001};
        mjtNum pos[3] = {axis == 0 ? cx : cx + k, axis == 0 ? cy + k : cy, 0.001};
        mjv_initGeom(g, mjGEOM_BOX, size, pos, nullptr, colour);
        g->category = mjCAT_DECOR;
      }
    }
  }

  RenderOptions options_;
  std::unique_ptr<HeadlessGl> gl_;  // first: made current before MuJoCo's context, freed last
  Model model_;
  Data data_;
  mjvScene scene_{};
  mjvOption option_{};
  mjvCamera camera_{};
  mjrContext context_{};
  std::vector<unsigned char> pixels_;
  int tracked_ = 0;  // the body the camera follows: the root
};

}  // namespace miqd::render
