#include <doctest/doctest.h>

#include <miqd/algorithm/replay_buffers.hpp>
#include <miqd/core/error.hpp>

namespace {

using miqd::algorithm::ReplayBuffers;
using miqd::rl::ReplayBufferLayout;

// halfcheetah-2x3's transitions; `fd` and `ed` the descriptors an emitter records.
ReplayBufferLayout layout(std::size_t fd = 0, std::size_t ed = 0) {
  return {.state_size = 17, .observation_size = 24, .action_size = 6, .feature_size = 2,
          .fragment_descriptor_size = fd, .episode_descriptor_size = ed};
}

void add_one(miqd::rl::ReplayBuffer<float>& b) {
  const auto& l = b.layout();
  auto m = [](std::size_t rows) { return miqd::MatrixX<float>::Zero(static_cast<Eigen::Index>(rows), 1); };
  b.add_episode(m(l.state_size), m(l.observation_size), m(l.action_size), m(1), m(l.state_size),
                m(l.observation_size), m(1), m(l.feature_size), m(l.fragment_descriptor_size),
                m(l.episode_descriptor_size));
}

}  // namespace

TEST_CASE("ReplayBuffers: emitters that record only the environment's fields share one buffer; the first writes it") {
  ReplayBuffers buffers;
  auto a = buffers.acquire(layout(), 1000);
  auto b = buffers.acquire(layout(), 1000);
  CHECK(buffers.size() == 1);
  CHECK(&a.buffer() == &b.buffer());
  CHECK(a.writes());
  CHECK_FALSE(b.writes());
  CHECK(a.holders() == 3);  // a, b and the registry
}

TEST_CASE("ReplayBuffers: an emitter that records descriptors widens the buffer and becomes its writer") {
  ReplayBuffers buffers;
  auto quality = buffers.acquire(layout(), 1000);          // QD-PG's quality emitter: s, u, r, s'
  auto diversity = buffers.acquire(layout(2), 1000);       // its diversity emitter: and fd_t
  CHECK(buffers.size() == 1);
  CHECK(&quality.buffer() == &diversity.buffer());
  CHECK(quality.buffer().layout() == layout(2));
  CHECK(diversity.writes());
  CHECK_FALSE(quality.writes());
  // A later emitter with no descriptors reads it too.
  auto third = buffers.acquire(layout(), 1000);
  CHECK(&third.buffer() == &diversity.buffer());
  CHECK_FALSE(third.writes());
  // The same order reversed gives the same sharing.
  ReplayBuffers reversed;
  auto d = reversed.acquire(layout(2), 1000);
  auto q = reversed.acquire(layout(), 1000);
  CHECK(&d.buffer() == &q.buffer());
  CHECK(d.writes());
  CHECK_FALSE(q.writes());
}

TEST_CASE("ReplayBuffers: other transitions, another capacity or other descriptors get buffers of their own") {
  ReplayBuffers buffers;
  auto base = buffers.acquire(layout(), 1000);
  auto other_capacity = buffers.acquire(layout(), 2000);
  ReplayBufferLayout other_state = layout();
  other_state.state_size = 18;
  auto other_env = buffers.acquire(other_state, 1000);
  auto fragments = buffers.acquire(layout(2), 1000);    // widens `base`'s buffer
  auto episodes = buffers.acquire(layout(0, 2), 1000);  // records other descriptors: its own
  auto fragments3 = buffers.acquire(layout(3), 1000);   // computes its own fd_t: its own
  CHECK(buffers.size() == 5);
  CHECK(&fragments.buffer() == &base.buffer());
  CHECK(&other_capacity.buffer() != &base.buffer());
  CHECK(&other_env.buffer() != &base.buffer());
  CHECK(&episodes.buffer() != &base.buffer());
  CHECK(&fragments3.buffer() != &base.buffer());
  for (const auto* s : {&other_capacity, &other_env, &fragments, &episodes, &fragments3}) CHECK(s->writes());
  CHECK_FALSE(base.writes());
}

TEST_CASE("ReplayBuffers: a buffer that already holds transitions is not widened") {
  ReplayBuffers buffers;
  auto base = buffers.acquire(layout(), 1000);
  add_one(base.buffer());
  CHECK_THROWS_AS(buffers.acquire(layout(2), 1000), miqd::Error);
  // A reader may still join it.
  auto reader = buffers.acquire(layout(), 1000);
  CHECK(reader.buffer().size() == 1);
}
