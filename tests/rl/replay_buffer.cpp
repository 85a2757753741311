#include <doctest/doctest.h>

#include <miqd/rl/replay_buffer.hpp>

#include <cstring>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/seed.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;
using miqd::rl::Batch;
using miqd::rl::ReplayBuffer;
using miqd::rl::ReplayBufferLayout;

constexpr ReplayBufferLayout kLayout{.state_size = 2,
                                     .observation_size = 3,
                                     .action_size = 2,
                                     .feature_size = 1,
                                     .fragment_descriptor_size = 2,
                                     .episode_descriptor_size = 1};

// One synthetic episode whose every entry encodes (episode, step, field, row), so that any
// stored or sampled value can be traced back to the step it came from.
struct Episode {
  MatrixX<float> s, o, u, r, s1, o1, done, phi, fd;
  VectorX<float> desc;
};

float code(int ep, int t, int field, int row) {
  return static_cast<float>(1000 * ep + 10 * t) + 0.1f * static_cast<float>(field) +
         0.01f * static_cast<float>(row);
}

Episode make_episode(int ep, int n, bool terminal_at_end) {
  Episode e;
  auto fill = [&](MatrixX<float>& m, std::size_t rows, int field) {
    m.resize(static_cast<Eigen::Index>(rows), n);
    for (int t = 0; t < n; ++t) {
      for (Eigen::Index k = 0; k < m.rows(); ++k) m(k, t) = code(ep, t, field, static_cast<int>(k));
    }
  };
  fill(e.s, kLayout.state_size, 0);
  fill(e.o, kLayout.observation_size, 1);
  fill(e.u, kLayout.action_size, 2);
  fill(e.r, 1, 3);
  fill(e.s1, kLayout.state_size, 4);
  fill(e.o1, kLayout.observation_size, 5);
  e.done = MatrixX<float>::Zero(1, n);
  if (terminal_at_end) e.done(0, n - 1) = 1.0f;
  fill(e.phi, kLayout.feature_size, 7);
  fill(e.fd, kLayout.fragment_descriptor_size, 8);
  e.desc = VectorX<float>::Constant(1, static_cast<float>(ep));
  return e;
}

void add(ReplayBuffer<>& b, const Episode& e) {
  b.add_episode(e.s, e.o, e.u, e.r, e.s1, e.o1, e.done, e.phi, e.fd, e.desc);
}

// Episode and step whose state was stored in `slot`.
std::pair<int, int> origin(const ReplayBuffer<>& b, std::size_t slot) {
  const float v = b.states()(0, static_cast<Eigen::Index>(slot));
  const int ep = static_cast<int>(v / 1000.0f);
  const int t = static_cast<int>((v - 1000.0f * static_cast<float>(ep)) / 10.0f + 0.5f);
  return {ep, t};
}

}  // namespace

TEST_CASE("ReplayBuffer: layout size formula and empty state") {
  ReplayBuffer<> b(kLayout, 10);
  // 2S + 2O + A + F + FD + ED + 2 = 4 + 6 + 2 + 1 + 2 + 1 + 2 = 18 floats.
  CHECK(kLayout.scalars_per_transition() == 18);
  CHECK(b.bytes_per_transition() == 18 * sizeof(float));
  CHECK(b.empty());
  CHECK(b.capacity() == 10);
  Batch<> batch;
  miqd::Rng rng(1);
  CHECK_THROWS_AS(b.sample(batch, 4, rng), miqd::ConfigError);
  CHECK_THROWS_AS(ReplayBuffer<>(kLayout, 0), miqd::ConfigError);
  CHECK_THROWS_AS(ReplayBuffer<>(ReplayBufferLayout{}, 4), miqd::ConfigError);
}

TEST_CASE("ReplayBuffer: ring wrap-around overwrites the oldest transitions") {
  ReplayBuffer<> b(kLayout, 5);
  add(b, make_episode(1, 3, false));  // slots 0, 1, 2
  CHECK(b.size() == 3);
  CHECK(b.head() == 3);
  add(b, make_episode(2, 4, true));  // slots 3, 4, then wraps onto 0, 1
  CHECK(b.size() == 5);
  CHECK(b.head() == 2);
  CHECK(b.total_added() == 7);
  CHECK(origin(b, 0) == std::pair{2, 2});
  CHECK(origin(b, 1) == std::pair{2, 3});
  CHECK(origin(b, 2) == std::pair{1, 2});
  CHECK(origin(b, 3) == std::pair{2, 0});
  CHECK(origin(b, 4) == std::pair{2, 1});
  // Every field of a slot comes from the same step, and the episode descriptor follows.
  for (std::size_t slot = 0; slot < 5; ++slot) {
    const auto [ep, t] = origin(b, slot);
    const auto c = static_cast<Eigen::Index>(slot);
    CHECK(b.observations()(2, c) == doctest::Approx(code(ep, t, 1, 2)));
    CHECK(b.actions()(1, c) == doctest::Approx(code(ep, t, 2, 1)));
    CHECK(b.rewards()(0, c) == doctest::Approx(code(ep, t, 3, 0)));
    CHECK(b.next_states()(1, c) == doctest::Approx(code(ep, t, 4, 1)));
    CHECK(b.next_observations()(0, c) == doctest::Approx(code(ep, t, 5, 0)));
    CHECK(b.features()(0, c) == doctest::Approx(code(ep, t, 7, 0)));
    CHECK(b.fragment_descriptors()(1, c) == doctest::Approx(code(ep, t, 8, 1)));
    CHECK(b.episode_descriptors()(0, c) == static_cast<float>(ep));
    // Episode 2 ends in a terminal state at its step 3 (slot 1); nothing else is terminal.
    CHECK(b.dones()(0, c) == ((ep == 2 && t == 3) ? 1.0f : 0.0f));
  }
}

TEST_CASE("ReplayBuffer: an episode longer than the capacity keeps its last steps") {
  ReplayBuffer<> b(kLayout, 4);
  add(b, make_episode(3, 10, true));
  CHECK(b.size() == 4);
  CHECK(b.total_added() == 10);
  std::set<int> steps;
  for (std::size_t s = 0; s < 4; ++s) steps.insert(origin(b, s).second);
  CHECK(steps == std::set<int>{6, 7, 8, 9});
}

TEST_CASE("ReplayBuffer: sampling returns only stored transitions, whole and uniform") {
  ReplayBuffer<> b(kLayout, 6);
  add(b, make_episode(1, 4, false));
  add(b, make_episode(2, 5, true));  // evicts episode 1's first 3 steps
  miqd::Rng rng(miqd::test::seed());
  Batch<> batch;
  std::vector<int> hits(6, 0);
  for (int rep = 0; rep < 200; ++rep) {
    b.sample(batch, 32, rng);
    REQUIRE(batch.size() == 32);
    REQUIRE(batch.states.cols() == 32);
    for (Eigen::Index j = 0; j < 32; ++j) {
      const std::size_t slot = batch.slots[static_cast<std::size_t>(j)];
      REQUIRE(slot < b.size());
      ++hits[slot];
      const auto [ep, t] = origin(b, slot);
      // Only episode 1's last step and all of episode 2 survive.
      REQUIRE(((ep == 1 && t == 3) || (ep == 2 && t >= 0 && t <= 4)));
      CHECK(batch.states(1, j) == doctest::Approx(code(ep, t, 0, 1)));
      CHECK(batch.actions(0, j) == doctest::Approx(code(ep, t, 2, 0)));
      CHECK(batch.rewards(0, j) == doctest::Approx(code(ep, t, 3, 0)));
      CHECK(batch.next_observations(2, j) == doctest::Approx(code(ep, t, 5, 2)));
      CHECK(batch.fragment_descriptors(0, j) == doctest::Approx(code(ep, t, 8, 0)));
      CHECK(batch.episode_descriptors(0, j) == static_cast<float>(ep));
      CHECK(batch.dones(0, j) == ((ep == 2 && t == 4) ? 1.0f : 0.0f));
    }
  }
  // 6400 draws over 6 slots: expected 1067 each, sd ~30; a 10-sd band.
  for (int h : hits) CHECK(std::abs(h - 6400 / 6) < 300);
}

TEST_CASE("ReplayBuffer: equal seeds sample equal batches") {
  ReplayBuffer<> b(kLayout, 100);
  add(b, make_episode(1, 50, true));
  miqd::Rng r1(7), r2(7);
  Batch<> x, y;
  b.sample(x, 16, r1);
  b.sample(y, 16, r2);
  CHECK(x.slots == y.slots);
  CHECK(x.states == y.states);
}

TEST_CASE("ReplayBuffer: sampling some fields picks the same slots and copies only those") {
  ReplayBuffer<> b(kLayout, 100);
  add(b, make_episode(1, 50, true));
  miqd::Rng r1(7), r2(7);
  Batch<> all, some;
  b.sample(all, 16, r1);
  some.resize(kLayout, 16);
  for (auto* m : {&some.states, &some.observations, &some.actions, &some.rewards, &some.next_states,
                  &some.next_observations, &some.dones, &some.features, &some.fragment_descriptors}) {
    m->setConstant(-7.0f);
  }
  b.sample(some, 16, r2, miqd::rl::Fields::states | miqd::rl::Fields::observations);
  CHECK(some.slots == all.slots);
  CHECK(some.states == all.states);
  CHECK(some.observations == all.observations);
  for (const auto* m : {&some.actions, &some.rewards, &some.next_states, &some.next_observations, &some.dones,
                        &some.features, &some.fragment_descriptors}) {
    CHECK((m->array() == -7.0f).all());
  }
  // Fields::all is the plain sample.
  Batch<> every;
  miqd::Rng r3(7);
  b.sample(every, 16, r3, miqd::rl::Fields::all);
  CHECK(every.next_states == all.next_states);
  CHECK(every.fragment_descriptors == all.fragment_descriptors);
}

TEST_CASE("ReplayBuffer: shape errors name the argument") {
  ReplayBuffer<> b(kLayout, 10);
  Episode e = make_episode(1, 3, false);
  e.o1.resize(2, 3);
  try {
    add(b, e);
    FAIL("no exception");
  } catch (const miqd::DimensionError& err) {
    CHECK(std::string(err.what()).find("next_observations") != std::string::npos);
  }
  CHECK(b.empty());
}

TEST_CASE("ReplayBuffer: descriptor size 0 accepts an empty fd matrix") {
  ReplayBufferLayout layout = kLayout;
  layout.fragment_descriptor_size = 0;
  layout.episode_descriptor_size = 0;
  ReplayBuffer<> b(layout, 10);
  const Episode e = make_episode(1, 3, true);
  b.add_episode(e.s, e.o, e.u, e.r, e.s1, e.o1, e.done, e.phi, MatrixX<float>(),
                VectorX<float>());
  CHECK(b.size() == 3);
  Batch<> batch;
  miqd::Rng rng(3);
  b.sample(batch, 5, rng);
  CHECK(batch.fragment_descriptors.rows() == 0);
  CHECK(batch.fragment_descriptors.cols() == 5);
}

TEST_CASE("ReplayBuffer: ingests a rollout's transitions (flat column-major arrays)") {
  // The shape of env::Transitions, declared here so the test does not depend on a rollout.
  struct Tr {
    std::size_t steps = 0, state_size = 0, observation_size = 0, action_size = 0,
                feature_size = 0;
    std::vector<float> states, observations, actions, rewards, next_states,
        next_observations, dones, features;
  };
  const Episode e = make_episode(4, 3, true);
  auto flat = [](const MatrixX<float>& m) {
    return std::vector<float>(m.data(), m.data() + m.size());
  };
  Tr tr{3, kLayout.state_size, kLayout.observation_size, kLayout.action_size,
        kLayout.feature_size, flat(e.s), flat(e.o), flat(e.u), flat(e.r), flat(e.s1),
        flat(e.o1), flat(e.done), flat(e.phi)};
  ReplayBuffer<> b(kLayout, 10);
  b.add_episode(tr, e.fd, e.desc);
  REQUIRE(b.size() == 3);
  for (int t = 0; t < 3; ++t) {
    CHECK(origin(b, static_cast<std::size_t>(t)) == std::pair{4, t});
    CHECK(b.observations()(1, t) == doctest::Approx(code(4, t, 1, 1)));
    CHECK(b.next_states()(0, t) == doctest::Approx(code(4, t, 4, 0)));
    CHECK(b.rewards()(0, t) == doctest::Approx(code(4, t, 3, 0)));
    CHECK(b.features()(0, t) == doctest::Approx(code(4, t, 7, 0)));
    CHECK(b.dones()(0, t) == (t == 2 ? 1.0f : 0.0f));
  }
  tr.next_observations.pop_back();
  CHECK_THROWS_AS(b.add_episode(tr, e.fd, e.desc), miqd::DimensionError);
  CHECK(b.size() == 3);
}

TEST_CASE("ReplayBuffer: save and load round trip, then identical behaviour") {
  ReplayBuffer<> b(kLayout, 5);
  add(b, make_episode(1, 3, false));
  add(b, make_episode(2, 4, true));  // wrapped: head 2
  std::stringstream ss;
  b.save(ss);
  const std::string bytes = ss.str();
  std::istringstream in(bytes);
  ReplayBuffer<> c = ReplayBuffer<>::load(in);
  CHECK(c.layout() == b.layout());
  CHECK(c.capacity() == 5);
  CHECK(c.size() == 5);
  CHECK(c.head() == 2);
  CHECK(c.total_added() == 7);
  CHECK(c.states() == b.states());
  CHECK(c.observations() == b.observations());
  CHECK(c.actions() == b.actions());
  CHECK(c.rewards() == b.rewards());
  CHECK(c.next_states() == b.next_states());
  CHECK(c.next_observations() == b.next_observations());
  CHECK(c.dones() == b.dones());
  CHECK(c.features() == b.features());
  CHECK(c.fragment_descriptors() == b.fragment_descriptors());
  CHECK(c.episode_descriptors() == b.episode_descriptors());
  // The ring resumes where it stopped.
  add(b, make_episode(3, 2, false));
  add(c, make_episode(3, 2, false));
  CHECK(c.states() == b.states());
  CHECK(c.head() == b.head());

  SUBCASE("truncation is a FormatError") {
    for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{40}, bytes.size() / 2,
                            bytes.size() - 1}) {
      std::istringstream t(bytes.substr(0, cut));
      CHECK_THROWS_AS((void)ReplayBuffer<>::load(t), miqd::FormatError);
    }
  }
  SUBCASE("a flipped byte fails the checksum") {
    std::string bad = bytes;
    bad[bytes.size() / 2] = static_cast<char>(bad[bytes.size() / 2] ^ 0x10);
    std::istringstream t(bad);
    CHECK_THROWS_AS((void)ReplayBuffer<>::load(t), miqd::FormatError);
  }
  SUBCASE("a file of another type is rejected") {
    std::istringstream t(std::string(200, 'x'));
    CHECK_THROWS_AS((void)ReplayBuffer<>::load(t), miqd::FormatError);
  }
  SUBCASE("a stream that cannot seek reads the same buffer through a copy of the record") {
    // A stream buffer with no seeking: tellg() fails, so load() takes the record whole.
    struct Pipe : std::streambuf {
      explicit Pipe(std::string& s) { setg(s.data(), s.data(), s.data() + s.size()); }
    };
    std::string copy = bytes;
    Pipe pipe(copy);
    std::istream t(&pipe);
    CHECK(t.tellg() == std::streampos(-1));
    const ReplayBuffer<> d = ReplayBuffer<>::load(t);
    std::istringstream seekable(bytes);
    const ReplayBuffer<> e = ReplayBuffer<>::load(seekable);  // read in place
    CHECK(d.states() == e.states());
    CHECK(d.actions() == e.actions());
    CHECK(d.next_observations() == e.next_observations());
    CHECK(d.episode_descriptors() == e.episode_descriptors());
    CHECK(d.head() == 2);
    CHECK(e.head() == 2);
    CHECK(d.total_added() == e.total_added());
    std::string cut_copy = bytes.substr(0, bytes.size() - 9);
    Pipe cut(cut_copy);
    std::istream tc(&cut);
    CHECK_THROWS_WITH_AS((void)ReplayBuffer<>::load(tc), doctest::Contains("truncated"), miqd::FormatError);
  }
  SUBCASE("a length and transition count raised together are refused before any allocation") {
    // The record's length (after the magic, name length, name and version) and the stored
    // transition count (the payload's 9th integer) raised alike describe 10^9 transitions
    // the stream does not hold: refused as truncated, without allocating them.
    std::string big = bytes;
    const std::size_t length_at = 8 + 2 + std::string("rl.replay_buffer").size() + 4;
    const std::size_t size_at = length_at + 8 + 8 * 8;
    std::uint64_t length = 0, size = 0;
    std::memcpy(&length, big.data() + length_at, 8);
    std::memcpy(&size, big.data() + size_at, 8);
    REQUIRE(size == 5);
    const std::uint64_t per_transition = (length - 11 * 8) / size;
    size = 1'000'000'000;
    length = 11 * 8 + size * per_transition;
    std::memcpy(big.data() + length_at, &length, 8);
    std::memcpy(big.data() + size_at, &size, 8);
    std::istringstream t(big);
    CHECK_THROWS_WITH_AS((void)ReplayBuffer<>::load(t), doctest::Contains("truncated"), miqd::FormatError);
  }
}
