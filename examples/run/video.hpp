// `miqd-run evaluate --video FILE`: the replayed episode filmed as it runs (render::Filmed),
// so that every frame shows a state the episode's return is computed from.
#pragma once

#ifdef MIQD_HAS_RENDER

#include <cstdio>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/render/film.hpp>
#include <miqd/render/renderer.hpp>
#include <miqd/render/video.hpp>

#include "run/cli.hpp"
#include "run/evaluate.hpp"

namespace run {

/**
 * Replays `e` in `env` with `stream` for `episode_length` steps, as replay_episode does,
 * filming it into request.video: the reset state and every request.every-th state, with the
 * elite's cell, archive fitness and descriptor and the running step, return and descriptor
 * drawn in a corner. Returns the episode (the same as unfilmed); throws when it is invalid
 * or the video cannot be written (the file is then not left behind).
 */
inline miqd::env::EpisodeResult film_episode(miqd::env::mujoco::MaMuJoCo env, const Elite& e, ReplayStream stream,
                                             std::size_t episode_length, const EvaluateRequest& request) {
  namespace render = miqd::render;
  render::Renderer renderer(env, {.width = static_cast<int>(request.width), .height = static_cast<int>(request.height)});
  const double fps = request.fps > 0.0 ? request.fps : 1.0 / (env.dt() * static_cast<double>(request.every));
  render::VideoWriter video(request.video, renderer.width(), renderer.height(), fps);
  std::string descriptor;
  for (std::size_t k = 0; k < e.descriptor.size(); ++k) {
    char text[32];
    std::snprintf(text, sizeof text, "%s%.3f", k ? " " : "", static_cast<double>(e.descriptor[k]));
    descriptor += text;
  }
  char fitness[32];
  std::snprintf(fitness, sizeof fitness, "%.2f", e.fitness);
  render::Filmed filmed(
      env, renderer, request.every, [&](std::span<const unsigned char> rgb, const render::FrameInfo&) { video.write(rgb); },
      {{"cell", std::to_string(e.cell)}, {"fitness", fitness}, {"archive descr.", descriptor}});
  auto r = replay_in(filmed, e, stream, episode_length);
  video.close();
  std::fprintf(stderr, "miqd-run: wrote %s: %zu frames of %dx%d at %.4g fps (%s)\n", request.video.c_str(),
               video.frames(), renderer.width(), renderer.height(), fps, renderer.gl_description().c_str());
  return r;
}

}  // namespace run

#endif  // MIQD_HAS_RENDER
