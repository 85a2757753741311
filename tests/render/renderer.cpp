// The renderer against what MuJoCo and Mesa draw: frames that show the robot (in its agents'
// colours) on a background, that change as it moves and are the same for the same episode;
// an episode filmed is the episode unfilmed; the videos hold the frames asked for, read back
// with ffprobe.
#include <doctest/doctest.h>

#include <miqd/core/rng.hpp>
#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/render/film.hpp>
#include <miqd/render/renderer.hpp>
#include <miqd/render/video.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "support/approx.hpp"

namespace {

namespace fs = std::filesystem;
using miqd::env::mujoco::MaMuJoCo;
using miqd::render::Renderer;

MaMuJoCo task(const std::string& name, std::size_t length = 40) {
  miqd::env::mujoco::TaskOptions o;
  o.episode_length = length;
  return miqd::env::mujoco::make_task(name, o);
}

// A deterministic open-loop policy: agent i, component k follows a sine of the step.
struct Sines {
  std::size_t t = 0;
  void act(std::size_t i, std::span<const float> obs, std::span<float> out) {
    (void)obs;
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = static_cast<float>(std::sin(0.4 * t + 1.3 * k + 2.1 * i));
    if (i == 0) ++t;
  }
};

std::size_t pixels_unlike(const std::vector<unsigned char>& rgb, const unsigned char* colour, int tolerance) {
  std::size_t n = 0;
  for (std::size_t p = 0; p < rgb.size(); p += 3) {
    if (std::abs(rgb[p] - colour[0]) > tolerance || std::abs(rgb[p + 1] - colour[1]) > tolerance ||
        std::abs(rgb[p + 2] - colour[2]) > tolerance)
      ++n;
  }
  return n;
}

// Pixels whose colour is nearest to `rgb` among the agents' palette: orange-ish for agent 0
// (red well above blue), blue-ish for agent 1 (blue well above red).
std::size_t reddish(const std::vector<unsigned char>& f) {
  std::size_t n = 0;
  for (std::size_t p = 0; p < f.size(); p += 3) n += f[p] > f[p + 2] + 60;
  return n;
}
std::size_t bluish(const std::vector<unsigned char>& f) {
  std::size_t n = 0;
  for (std::size_t p = 0; p < f.size(); p += 3) n += f[p + 2] > f[p] + 60;
  return n;
}

std::string run(const std::string& command) {
  std::string out;
  if (FILE* p = popen(command.c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("miqd-render-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

}  // namespace

TEST_CASE("Renderer backend: a context is made and named (EGL, else OSMesa)") {
  auto env = task("halfcheetah-2x3");
  Renderer r(env, {.width = 64, .height = 48});
  MESSAGE("OpenGL: " << r.gl_description());
  const std::string& d = r.gl_description();
  CHECK((d.rfind("EGL: ", 0) == 0 || d.rfind("OSMesa: ", 0) == 0));
  CHECK(d.size() > 10);
  const char* wanted = std::getenv("MIQD_GL");
  if (wanted != nullptr && std::string(wanted) == "osmesa") CHECK(d.rfind("OSMesa: ", 0) == 0);
  if (wanted != nullptr && std::string(wanted) == "egl") CHECK(d.rfind("EGL: ", 0) == 0);
}

TEST_CASE("Renderer backend: frames show the robot in its agents' colours on the background") {
  for (const std::string name : {"halfcheetah-2x3", "ant-2x4", "walker2d-2x3", "humanoid-9x8"}) {
    CAPTURE(name);
    auto env = task(name);
    Renderer r(env, {.width = 160, .height = 120});
    const auto frame = r.render(env.data());
    REQUIRE(frame.size() == 160u * 120u * 3u);
    // The top-left pixel is background (sky behind the robot): most of the frame is not the
    // robot, yet a good part differs from that pixel (the lit floor, the grid and the robot).
    const std::size_t differing = pixels_unlike(frame, frame.data(), 12);
    CHECK(differing > frame.size() / 3 / 20);
    CHECK(differing < frame.size() / 3);
    // Both agents' limbs are there, each in its colour.
    CHECK(reddish(frame) > 30);
    CHECK(bluish(frame) > 30);
  }
}

TEST_CASE("Renderer: frames change as the robot moves and are the same for the same states") {
  auto env = task("halfcheetah-2x3");
  Renderer r(env, {.width = 96, .height = 96});
  miqd::Rng rng(3);
  env.reset(rng);
  const auto first = r.render(env.data());
  CHECK(r.render(env.data()) == first);  // the same state, the same picture
  std::vector<float> u(env.action_size(0) + env.action_size(1), 0.8f);
  for (int k = 0; k < 5; ++k) env.step(u);
  const auto later = r.render(env.data());
  CHECK(later != first);
  CHECK(pixels_unlike(later, first.data(), 0) > 0);
  // Rendering read the state and changed nothing of it.
  const auto qpos = std::vector<double>(env.data().qpos, env.data().qpos + env.model()->nq);
  (void)r.render(env.data());
  CHECK(std::vector<double>(env.data().qpos, env.data().qpos + env.model()->nq) == qpos);
  // Another renderer of the same size draws the same pixels.
  Renderer other(env, {.width = 96, .height = 96});
  CHECK(other.render(env.data()) == later);
}

TEST_CASE("Renderer: two renderers taking turns on one thread each draw their own task") {
  // Different sizes and fonts, so that one's GL objects cannot stand in for the other's.
  auto cheetah = task("halfcheetah-2x3");
  auto ant = task("ant-2x4");
  const miqd::render::RenderOptions big{.width = 96, .height = 64, .font_scale = 200};
  const miqd::render::RenderOptions small{.width = 64, .height = 48, .font_scale = 50};
  std::vector<unsigned char> alone_cheetah, alone_ant;
  {
    Renderer r(cheetah, big);
    alone_cheetah = r.render(cheetah.data(), "cheetah", "1");
  }
  {
    Renderer r(ant, small);
    alone_ant = r.render(ant.data(), "ant", "2");
  }
  Renderer a(cheetah, big);
  Renderer b(ant, small);  // made last: its context is current
  for (int turn = 0; turn < 2; ++turn) {
    CHECK(a.render(cheetah.data(), "cheetah", "1") == alone_cheetah);
    CHECK(b.render(ant.data(), "ant", "2") == alone_ant);
  }
}

TEST_CASE("Filmed: an episode filmed is the episode unfilmed, one frame per steps_per_frame steps") {
  auto plain = task("halfcheetah-2x3", 30);
  auto filmed_env = task("halfcheetah-2x3", 30);
  Renderer r(filmed_env, {.width = 64, .height = 64});
  std::vector<miqd::render::FrameInfo> frames;
  std::vector<std::vector<unsigned char>> pictures;
  miqd::render::Filmed filmed(filmed_env, r, 4, [&](std::span<const unsigned char> rgb, const auto& info) {
    frames.push_back(info);
    pictures.emplace_back(rgb.begin(), rgb.end());
  });
  miqd::env::RolloutOptions options;
  options.record_transitions = true;
  options.action_noise = 0.1;
  Sines a, b;
  miqd::Rng r1(11), r2(11);
  const auto want = miqd::env::evaluate(a, plain, r1, options);
  const auto got = miqd::env::evaluate(b, filmed, r2, options);
  CHECK(got.fitness == want.fitness);
  CHECK(got.descriptor == want.descriptor);
  CHECK(got.transitions.states == want.transitions.states);
  CHECK(got.transitions.actions == want.transitions.actions);
  REQUIRE(frames.size() == 30 / 4 + 1);  // the reset state, then steps 4, 8, ..., 28
  CHECK(frames.front().step == 0);
  CHECK(frames.back().step == 28);
  // The running numbers are the episode's: at the last frame, the return of its first 28 steps.
  double partial = 0.0;
  for (std::size_t t = 0; t < 28; ++t) partial += want.transitions.rewards[t];
  CHECK(frames.back().episode_return == miqd::test::rel(partial, 1e-5));  // rewards are kept as float
  CHECK(frames.back().descriptor.size() == 2);
  CHECK(pictures[0] != pictures[1]);
}

TEST_CASE("VideoWriter: an MP4 and a GIF hold the frames at the size and rate asked, read back by ffprobe") {
  if (run("command -v ffprobe").empty()) {
    MESSAGE("ffprobe is not installed: skipped");
    return;
  }
  auto env = task("ant-2x4", 24);
  Renderer r(env, {.width = 128, .height = 96});
  Sines policy;
  for (const std::string file : {"ant.mp4", "ant.gif"}) {
    const fs::path path = scratch(file);
    {
      miqd::render::VideoWriter video(path, 128, 96, 25.0);
      miqd::render::Filmed filmed(env, r, 2, [&](std::span<const unsigned char> rgb, const auto&) { video.write(rgb); });
      miqd::Rng rng(5);
      (void)miqd::env::evaluate(policy, filmed, rng, {});
      CHECK(video.frames() == 24 / 2 + 1);
      CHECK(!fs::exists(path));  // not before close()
      video.close();
    }
    REQUIRE(fs::exists(path));
    const std::string probe = run("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                  "stream=codec_name,width,height,r_frame_rate,nb_read_frames -of csv=p=0 '" +
                                  path.string() + "'");
    CAPTURE(probe);
    CHECK(probe == (file == "ant.mp4" ? "h264,128,96,25/1,13" : "gif,128,96,25/1,13"));
  }
  fs::remove_all(scratch("").parent_path());
}

TEST_CASE("VideoWriter and Renderer refuse bad settings, and a failed ffmpeg leaves no file") {
  using miqd::ConfigError;
  CHECK_THROWS_AS(miqd::render::VideoWriter(scratch("odd.mp4"), 127, 96, 25.0), ConfigError);
  CHECK_THROWS_AS(miqd::render::VideoWriter(scratch("slow.mp4"), 128, 96, 0.0), ConfigError);
  CHECK_THROWS_WITH_AS(miqd::render::VideoWriter(scratch("x.mp4"), 128, 96, 25.0, "/nonexistent/ffmpeg"),
                       doctest::Contains("could not start /nonexistent/ffmpeg"), miqd::Error);
  auto env = task("halfcheetah-2x3");
  CHECK_THROWS_AS(Renderer(env, {.width = 8, .height = 8}), ConfigError);
  Renderer r(env, {.width = 32, .height = 32});
  std::vector<unsigned char> small(10);
  CHECK_THROWS_AS(r.render(env.data(), small), miqd::DimensionError);
  // ffmpeg refusing its output (a folder that does not exist): close() says so, nothing is left.
  const fs::path nowhere = scratch("missing-folder") / "v.mp4";
  miqd::render::VideoWriter video(nowhere, 32, 32, 10.0);
  bool threw = false;
  try {
    video.write(r.render(env.data()));
    video.close();
  } catch (const miqd::Error&) {
    threw = true;
  }
  CHECK(threw);
  CHECK(!fs::exists(nowhere));
  fs::remove_all(scratch("").parent_path());
}
