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

#include "support/approx.hpp"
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

// Mean over a batch of Q_1(s, pi_theta(o)) for a double-precision copy of a critic head and
// a team vector theta: an objective to differentiate by finite differences.
double batch_q1(miqd::nn::Mlp<double>& q1, const TeamLayout& layout, const VectorX<double>& theta,
                const rl::Batch<float>& batch) {
  const std::span<const double> team(theta.data(), static_cast<std::size_t>(theta.size()));
  VectorX<double> x(static_cast<Eigen::Index>(q1.input_size())), y(1);
  double sum = 0;
  for (Eigen::Index j = 0; j < batch.states.cols(); ++j) {
    x.head(4) = batch.states.col(j).cast<double>();
    Eigen::Index in = 0, out = 4;
    for (std::size_t agent = 0; agent < layout.num_agents(); ++agent) {
      miqd::nn::ConstMlpView<double> actor(layout.agent(agent), layout.agent_span(team, agent));
      const auto n_in = static_cast<Eigen::Index>(actor.input_size());
      const auto n_out = static_cast<Eigen::Index>(actor.output_size());
      const VectorX<double> o = batch.observations.col(j).segment(in, n_in).cast<double>();
      actor.forward(o, x.segment(out, n_out));
      in += n_in;
      out += n_out;
    }
    q1.forward(x, y);
    sum += y(0);
  }
  return sum / static_cast<double>(batch.states.cols());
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
      four(parents.rows(), 7), seq(parents.rows(), 7);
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
  {
    // 7 offspring on 4 threads: 4 apart, then 3 step together (their 6 critic halves as
    // tasks); on 2 and 3 threads a single one is left over.
    miqd::parallel::ThreadPool pool(4);
    pg.apply_batch(root, parents, four, critic, buffer, pool);
  }
  pg.apply_batch(root, parents, seq, critic, buffer);
  CHECK(one == two);
  CHECK(one == three);
  CHECK(one == four);
  CHECK(one == seq);
  {
    // Fewer offspring than threads: all of them step together.
    miqd::parallel::ThreadPool pool(3);
    MatrixX<float> first_two(parents.rows(), 2), last_one(parents.rows(), 1);
    pg.apply_batch(root, parents.leftCols(2), first_two, critic, buffer, pool);
    CHECK(first_two == one.leftCols(2));
    pg.apply_batch(root, parents.leftCols(1), last_one, critic, buffer, pool);
    CHECK(last_one == one.leftCols(1));
  }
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
  // One Adam step from fresh moments moves theta by -lr g / (|g| + eps), i.e. -lr sign(g)
  // for the loss L = -J, J the mean Q_1 over the step's batch. Offspring i draws that batch
  // from root.split(i), so the test draws it again and takes the sign of dJ/dtheta from
  // finite differences of J in double precision.
  miqd::Rng rng(22);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng);
  rl::TwinCritic<float> critic(4, 3, small_critic(), rng);
  const double lr = 1e-4;
  PolicyGradient<float> pg(layout, {.steps = 1, .learning_rate = lr, .batch_size = 200});
  const MatrixX<float> parents = random_teams(layout, 3, rng);
  MatrixX<float> a(parents.rows(), 3), b(parents.rows(), 3);
  const miqd::Rng root(9);
  pg.apply_batch(root, parents, a, critic, buffer);
  pg.apply_batch(root, parents, b, critic, buffer);
  CHECK(a == b);  // no state carried from one call (or offspring) to the next
  const MatrixX<float> delta = a - parents;
  miqd::nn::Mlp<double> q1(critic.head(0).layout());
  q1.parameters() = critic.head(0).parameters().cast<double>();
  for (Eigen::Index i = 0; i < parents.cols(); ++i) {
    CAPTURE(i);
    miqd::Rng stream = root.split(static_cast<std::uint64_t>(i));
    rl::Batch<float> batch;
    buffer.sample(batch, 200, stream);
    const VectorX<double> theta = parents.col(i).cast<double>();
    int signed_steps = 0;
    for (Eigen::Index k = 0; k < theta.size(); ++k) {
      VectorX<double> up = theta, down = theta;
      up(k) += 1e-6;
      down(k) -= 1e-6;
      const double g = (batch_q1(q1, layout, up, batch) - batch_q1(q1, layout, down, batch)) / 2e-6;
      // Float parameters near 0.5 round the step by up to 3e-8 (3e-4 of lr); eps / |g| adds
      // at most 1e-4 where the sign is checked.
      if (std::abs(g) > 1e-4) {
        ++signed_steps;
        CHECK(delta(k, i) == miqd::test::rel(g > 0 ? lr : -lr, 1e-3));
      } else {
        CHECK(std::abs(delta(k, i)) < lr * (1 + 1e-3));
      }
    }
    CHECK(signed_steps > theta.size() / 2);
    // So the step climbs J on its batch.
    CHECK(batch_q1(q1, layout, a.col(i).cast<double>(), batch) >
          batch_q1(q1, layout, theta, batch));
  }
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

TEST_CASE("PolicyGradient: offspring from drawn batches are apply_batch's, bit for bit") {
  // What an MPI worker does: rank 0 draws each offspring's batches from its buffer, the
  // worker runs the offspring on a critic that holds only a copy of Q_1.
  miqd::Rng rng(25);
  const auto layout = team_layout();
  auto buffer = random_buffer(rng, 2);
  rl::TwinCritic<float> critic(4, 3, small_critic(2), rng);
  PolicyGradient<float> pg(layout, {.steps = 7, .batch_size = 16});
  const MatrixX<float> parents = random_teams(layout, 3, rng);
  const MatrixX<float> d = uniform(2, 3, rng);
  const miqd::Rng root(99);
  miqd::parallel::ThreadPool pool(2);
  MatrixX<float> expected(parents.rows(), 3);
  pg.apply_batch(root, parents, expected, critic, buffer, pool, d);

  REQUIRE(pg.drawn_size(4, 5) == 7u * 16u * 9u);
  MatrixX<float> drawn(static_cast<Eigen::Index>(pg.drawn_size(4, 5)), 3);
  for (Eigen::Index i = 0; i < 3; ++i) {
    pg.draw_batches(root, static_cast<std::size_t>(i), buffer,
                    std::span<float>(drawn.col(i).data(), static_cast<std::size_t>(drawn.rows())));
  }
  // Step 0 of offspring 1 is the buffer's first sample with root.split(1): s, then o.
  miqd::Rng stream = root.split(1);
  rl::Batch<float> first;
  buffer.sample(first, 16, stream);
  CHECK(drawn.col(1).head(64) == Eigen::Map<const VectorX<float>>(first.states.data(), 64));
  CHECK(drawn.col(1).segment(64, 80) == Eigen::Map<const VectorX<float>>(first.observations.data(), 80));

  rl::TwinCritic<float> copy(4, 3, small_critic(2), rng);  // other weights, then Q_1's
  REQUIRE(copy.head(0).parameters() != critic.head(0).parameters());
  copy.head(0).parameters() = critic.head(0).parameters();
  for (const std::size_t threads : {1, 3}) {
    miqd::parallel::ThreadPool other(threads);
    MatrixX<float> children(parents.rows(), 3);
    pg.apply_drawn_batch(parents, children, copy, drawn, other, d);
    CHECK(children == expected);
  }
  MatrixX<float> children(parents.rows(), 3);
  CHECK_THROWS_AS(pg.apply_drawn_batch(parents, children, copy, drawn.topRows(drawn.rows() - 1), pool, d),
                  miqd::DimensionError);
  CHECK_THROWS_AS(pg.draw_batches(root, 0, buffer, std::span<float>(drawn.col(0).data(), 5)),
                  miqd::DimensionError);
}
