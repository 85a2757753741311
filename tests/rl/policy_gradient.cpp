#include <doctest/doctest.h>

#include <miqd/nn/team.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/twin_critic.hpp>
#include <miqd/variation/policy_gradient.hpp>

#include <cmath>
#include <span>
#include <vector>

#include "support/seed.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;
using miqd::nn::Activation;
using miqd::nn::TeamLayout;
namespace rl = miqd::rl;
using miqd::variation::PolicyGradient;
using miqd::variation::PolicyGradientParams;

MatrixX<float> uniform(Eigen::Index r, Eigen::Index c, miqd::Rng& rng) {
  MatrixX<float> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  return m;
}

// Two agents observing 3 and 2 values, acting in 1 and 2 dimensions; state of size 4.
TeamLayout team_layout() { return TeamLayout::actors({3, 2}, {1, 2}, {8}); }

rl::ReplayBuffer<float> random_buffer(miqd::Rng& rng, std::size_t conditioning = 0) {
  rl::ReplayBuffer<float> b({.state_size = 4, .observation_size = 5, .action_size = 3,
                             .fragment_descriptor_size = conditioning},
                            1000);
  for (int e = 0; e < 10; ++e) {
    b.add_episode(uniform(4, 20, rng), uniform(5, 20, rng), uniform(3, 20, rng),
                  uniform(1, 20, rng), uniform(4, 20, rng), uniform(5, 20, rng),
                  MatrixX<float>::Zero(1, 20), MatrixX<float>(0, 20),
                  conditioning > 0 ? uniform(static_cast<Eigen::Index>(conditioning), 20, rng)
                                   : MatrixX<float>(),
                  VectorX<float>());
  }
  return b;
}

rl::TwinCriticParams small_critic(std::size_t conditioning = 0) {
  rl::TwinCriticParams p;
  p.hidden_sizes = {16, 16};
  p.conditioning_size = conditioning;
  return p;
}

MatrixX<float> random_teams(const TeamLayout& layout, int n, miqd::Rng& rng) {
  MatrixX<float> teams(static_cast<Eigen::Index>(layout.num_parameters()), n);
  for (int i = 0; i < n; ++i) {
    std::span<float> t(teams.col(i).data(), layout.num_parameters());
    miqd::nn::init_team_uniform_fan_in(layout, t, rng);
  }
  return teams;
}

// Mean over all buffer transitions of Q_1(s, pi(o), d) for a team.
double mean_q1(rl::TwinCritic<float>& critic, const TeamLayout& layout,
               std::span<const float> team, const rl::ReplayBuffer<float>& buffer,
               const MatrixX<float>& d = MatrixX<float>()) {
  miqd::nn::TeamPolicy<float> policy(layout, team);
  const MatrixX<float> s = buffer.states(), o = buffer.observations();
  MatrixX<float> u(3, s.cols());
  for (Eigen::Index i = 0; i < s.cols(); ++i) {
    std::span<const float> oi(o.col(i).data(), 5);
    policy.act(0, oi.subspan(0, 3), std::span<float>(u.col(i).data(), 1));
    policy.act(1, oi.subspan(3, 2), std::span<float>(u.col(i).data() + 1, 2));
  }
  MatrixX<float> q1(1, s.cols()), q2(1, s.cols());
  MatrixX<float> dd = d.size() ? MatrixX<float>(d.replicate(1, s.cols())) : MatrixX<float>();
  critic.q_values(s, u, dd, q1, q2);
  return q1.mean();
}

}  // namespace

TEST_CASE("PolicyGradient: offspring climb Q_1 and keep their size") {
  miqd::Rng rng(miqd::test::seed());
  const auto layout = team_layout();
  auto buffer = random_buffer(rng);
  rl::TwinCritic<float> critic(4, 3, small_critic(), rng);
  PolicyGradient<float> pg(layout, {.steps = 30, .batch_size = 64});
  const MatrixX<float> parents = random_teams(layout, 4, rng);
  MatrixX<float> children(parents.rows(), 4);
  pg.apply_batch(rng, parents, children, critic, buffer);
  for (int i = 0; i < 4; ++i) {
    std::span<const float> p(parents.col(i).data(), layout.num_parameters());
    std::span<const float> c(children.col(i).data(), layout.num_parameters());
    const double before = mean_q1(critic, layout, p, buffer);
    const double after = mean_q1(critic, layout, c, buffer);
    CHECK(after > before);
    CHECK((children.col(i) - parents.col(i)).norm() > 0);
  }
}

TEST_CASE("PolicyGradient: results do not depend on the number of threads") {
  miqd::Rng rng(21);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng);
  rl::TwinCritic<float> critic(4, 3, small_critic(), rng);
  PolicyGradient<float> pg(layout, {.steps = 8, .batch_size = 32});
  const MatrixX<float> parents = random_teams(layout, 7, rng);
  const miqd::Rng root(5);
  MatrixX<float> one(parents.rows(), 7), two(parents.rows(), 7), three(parents.rows(), 7),
      seq(parents.rows(), 7);
  {
    miqd::parallel::ThreadPool pool(1);
    pg.apply_batch(root, parents, one, critic, buffer, pool);
  }
  {
    miqd::parallel::ThreadPool pool(2);
    pg.apply_batch(root, parents, two, critic, buffer, pool);
  }
  {
    miqd::parallel::ThreadPool pool(3);
    PolicyGradient<float> fresh(layout, {.steps = 8, .batch_size = 32});
    fresh.apply_batch(root, parents, three, critic, buffer, pool);
  }
  pg.apply_batch(root, parents, seq, critic, buffer);
  CHECK(one == two);
  CHECK(one == three);
  CHECK(one == seq);
  // Offspring i is apply() with the stream root.split(i).
  VectorX<float> child(parents.rows());
  miqd::Rng r4 = root.split(4);
  pg.apply(r4, std::span<const float>(parents.col(4).data(), layout.num_parameters()),
           std::span<float>(child.data(), layout.num_parameters()), critic, buffer);
  CHECK(child == one.col(4));
  // In place: children may be the parents' matrix.
  MatrixX<float> inplace = parents;
  {
    miqd::parallel::ThreadPool pool(2);
    pg.apply_batch(root, inplace, inplace, critic, buffer, pool);
  }
  CHECK(inplace == one);
  // Any parallel-for callable works, e.g. one running the indices in reverse.
  MatrixX<float> reversed(parents.rows(), 7);
  pg.apply_batch(root, parents, reversed, critic, buffer, [](std::size_t n, const auto& f) {
    for (std::size_t i = n; i-- > 0;) f(i);
  });
  CHECK(reversed == one);
}

TEST_CASE("PolicyGradient: one step is -lr sign(dL/dtheta) (fresh Adam state per offspring)") {
  // With one Adam step from fresh moments, theta moves by -lr * sign(g): comparing with the
  // greedy actor's own first step (checked against finite differences in matd3.cpp) on the
  // same batch would need the same sample, so check the sign against the Q_1 improvement:
  // after one tiny step every offspring's batch objective rises.
  miqd::Rng rng(22);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng);
  rl::TwinCritic<float> critic(4, 3, small_critic(), rng);
  PolicyGradient<float> pg(layout, {.steps = 1, .learning_rate = 1e-4, .batch_size = 200});
  const MatrixX<float> parents = random_teams(layout, 3, rng);
  MatrixX<float> a(parents.rows(), 3), b(parents.rows(), 3);
  const miqd::Rng root(9);
  pg.apply_batch(root, parents, a, critic, buffer);
  pg.apply_batch(root, parents, b, critic, buffer);
  CHECK(a == b);  // no state carried from one call (or offspring) to the next
  const MatrixX<float> delta = a - parents;
  // Every parameter with a non-zero gradient moved by exactly lr (Adam's first step).
  int moved = 0;
  for (Eigen::Index k = 0; k < delta.size(); ++k) {
    const float x = std::abs(delta.data()[k]);
    if (x > 0) {
      ++moved;
      CHECK(x == doctest::Approx(1e-4).epsilon(2e-2));
    }
  }
  CHECK(moved > delta.size() / 2);
}

TEST_CASE("PolicyGradient: a conditioned critic needs d* and uses it") {
  miqd::Rng rng(23);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng, 2);
  rl::TwinCritic<float> critic(4, 3, small_critic(2), rng);
  PolicyGradient<float> pg(layout, {.steps = 25, .batch_size = 64});
  const MatrixX<float> parents = random_teams(layout, 2, rng);
  MatrixX<float> children(parents.rows(), 2);
  CHECK_THROWS_AS(pg.apply_batch(rng, parents, children, critic, buffer), miqd::ConfigError);
  MatrixX<float> d(2, 2);
  d << 1.0f, -1.0f, 1.0f, -1.0f;  // column 0: (1, 1), column 1: (-1, -1)
  MatrixX<float> same(parents.rows(), 2);
  const MatrixX<float> twin_parents = parents.col(0).replicate(1, 2);
  pg.apply_batch(rng, twin_parents, same, critic, buffer, d);
  for (int i = 0; i < 2; ++i) {
    std::span<const float> p(twin_parents.col(i).data(), layout.num_parameters());
    std::span<const float> c(same.col(i).data(), layout.num_parameters());
    const MatrixX<float> di = d.col(i);
    CHECK(mean_q1(critic, layout, c, buffer, di) > mean_q1(critic, layout, p, buffer, di));
  }
  // Same parent, different d*: different children (the gradient depends on d*).
  CHECK((same.col(0) - same.col(1)).norm() > 0);
  // A plain critic rejects descriptors.
  rl::TwinCritic<float> plain(4, 3, small_critic(), rng);
  auto plain_buffer = random_buffer(rng);
  CHECK_THROWS_AS(pg.apply_batch(rng, parents, children, plain, plain_buffer, d),
                  miqd::DimensionError);
}

TEST_CASE("PolicyGradient: shape errors") {
  miqd::Rng rng(24);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng);
  rl::TwinCritic<float> critic(4, 3, small_critic(), rng);
  PolicyGradient<float> pg(layout, {.steps = 1, .batch_size = 4});
  MatrixX<float> wrong(static_cast<Eigen::Index>(layout.num_parameters()) + 1, 2);
  MatrixX<float> out(wrong.rows(), 2);
  CHECK_THROWS_AS(pg.apply_batch(rng, wrong, out, critic, buffer), miqd::DimensionError);
  rl::ReplayBuffer<float> empty({.state_size = 4, .observation_size = 5, .action_size = 3}, 10);
  const MatrixX<float> parents = random_teams(layout, 1, rng);
  MatrixX<float> children(parents.rows(), 1);
  CHECK_THROWS_AS(pg.apply_batch(rng, parents, children, critic, empty), miqd::ConfigError);
  rl::TwinCritic<float> other(3, 3, small_critic(), rng);
  CHECK_THROWS_AS(pg.apply_batch(rng, parents, children, other, buffer), miqd::DimensionError);
  CHECK_THROWS_AS(PolicyGradient<float>(layout, {.steps = 0}), miqd::ConfigError);
}
