// `miqd-run evaluate --video FILE`: the replayed episode filmed as it runs (render::Filmed),
// so that every frame shows a state the episode's return is computed from.
#pragma once

#ifdef MIQD_HAS_RENDER

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <span>
#include <string>
#include <stdexcept>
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
                                             std::size_t episode_length, const EvaluateRequest& request,
                                             bool tile = false) {
  namespace render = miqd::render;
  render::Renderer renderer(env, {.width = static_cast<int>(request.width),
                                  .height = static_cast<int>(request.height),
                                  .font_scale = tile ? 100 : 150});
  const double fps = request.fps > 0.0 ? request.fps : 1.0 / (env.dt() * static_cast<double>(request.every));
  render::VideoWriter video(request.video, renderer.width(), renderer.height(), fps);
  // A gallery's tile shows, briefly, what tells the elites apart; a single video the
  // running numbers too.
  std::string descriptor;
  for (std::size_t k = 0; k < e.descriptor.size(); ++k) {
    char text[32];
    std::snprintf(text, sizeof text, tile ? "%s%.2f" : "%s%.3f", k ? " " : "", static_cast<double>(e.descriptor[k]));
    descriptor += text;
  }
  char fitness[32];
  std::snprintf(fitness, sizeof fitness, tile ? "%.1f" : "%.2f", e.fitness);
  render::Filmed filmed(
      env, renderer, request.every, [&](std::span<const unsigned char> rgb, const render::FrameInfo&) { video.write(rgb); },
      {{"cell", std::to_string(e.cell)}, {"fitness", fitness}, {tile ? "descr." : "archive descr.", descriptor}}, !tile);
  auto r = replay_in(filmed, e, stream, episode_length);
  video.close();
  if (!tile)
    std::fprintf(stderr, "miqd-run: wrote %s: %zu frames of %dx%d at %.4g fps (%s)\n", request.video.c_str(),
                 video.frames(), renderer.width(), renderer.height(), fps, renderer.gl_description().c_str());
  return r;
}

/// Runs `args` (a program and its arguments, searched on PATH) and waits; throws naming
/// `what` when it cannot start or exits with another status than 0.
inline void run_program(const std::vector<std::string>& args, const std::string& what) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (const int rc = ::posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), ::environ); rc != 0)
    throw std::runtime_error(what + ": could not start " + args[0] + " (" + std::strerror(rc) + ")");
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(what + ": " + args[0] + " failed (exit status " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
}

/**
 * `miqd-run gallery`: films each elite of `elites` (in `env`, from the stream the run
 * evaluated it with) into a tile of request.width x request.height, then tiles them row by
 * row into request.video with ffmpeg's xstack (a tile whose episode ended early keeps its
 * last frame). Checks that every replay gives back its archive fitness. The tiles are
 * temporary files beside the video, removed whatever happens.
 */
inline void film_gallery(const miqd::env::mujoco::MaMuJoCo& env, const std::vector<Elite>& elites,
                         const EvaluateRequest& request) {
  namespace fs = std::filesystem;
  const std::size_t k = elites.size();
  std::size_t columns = 1;
  while (columns * columns < k) ++columns;
  const std::size_t rows = (k + columns - 1) / columns;
  std::vector<fs::path> tiles;
  struct Cleanup {
    std::vector<fs::path>& files;
    ~Cleanup() {
      std::error_code ec;
      for (const auto& f : files) fs::remove(f, ec);
    }
  } cleanup{tiles};
  for (std::size_t i = 0; i < k; ++i) {
    const Elite& e = elites[i];
    EvaluateRequest tile = request;
    tile.video = request.video + ".tile" + std::to_string(i) + ".part.mp4";
    tiles.push_back(tile.video);
    std::fprintf(stderr, "miqd-run: gallery %zu/%zu: cell %zu (fitness %.2f)\n", i + 1, k, e.cell, e.fitness);
    const auto r = film_episode(env, e, find_run_stream(env, e), env.max_episode_steps(), tile, true);
    if (r.fitness != e.fitness)
      throw std::runtime_error("gallery: cell " + std::to_string(e.cell) + "'s replay returned " + exact(r.fitness) +
                               ", not its archive fitness " + exact(e.fitness));
  }
  const fs::path part = request.video + (request.video.ends_with(".gif") ? ".part.gif" : ".part.mp4");
  tiles.push_back(part);
  std::vector<std::string> args = {"ffmpeg", "-nostdin", "-loglevel", "error", "-y"};
  for (std::size_t i = 0; i < k; ++i) {
    args.emplace_back("-i");
    args.push_back(tiles[i].string());
  }
  std::string graph;
  if (k == 1) {
    graph = "[0:v]null[g]";
  } else {
    std::string layout;
    for (std::size_t i = 0; i < k; ++i) {
      layout += (i ? "|" : "") + std::to_string((i % columns) * request.width) + "_" +
                std::to_string((i / columns) * request.height);
      graph += "[" + std::to_string(i) + ":v]";
    }
    graph += "xstack=inputs=" + std::to_string(k) + ":layout=" + layout + ":fill=black[g]";
  }
  if (request.video.ends_with(".gif")) {
    graph += ";[g]split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse";
  } else {
    graph += ";[g]format=yuv420p";
  }
  args.emplace_back("-filter_complex");
  args.push_back(graph);
  if (!request.video.ends_with(".gif"))
    for (const char* a : {"-c:v", "libx264", "-preset", "fast", "-crf", "20", "-movflags", "+faststart"})
      args.emplace_back(a);
  args.push_back(part.string());
  run_program(args, "gallery: tiling " + std::to_string(k) + " videos");
  fs::rename(part, request.video);
  std::fprintf(stderr, "miqd-run: wrote %s: %zu elites in %zux%zu tiles of %zux%zu\n", request.video.c_str(), k,
               columns, rows, request.width, request.height);
}

}  // namespace run

#endif  // MIQD_HAS_RENDER
