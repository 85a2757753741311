#include <doctest/doctest.h>

#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/greedy_actor.hpp>
#include <miqd/rl/matd3.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/target_values.hpp>
#include <miqd/rl/twin_critic.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "support/approx.hpp"
#include "support/seed.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;
using miqd::nn::Activation;
using miqd::nn::MlpLayout;
namespace rl = miqd::rl;

template <class T>
MatrixX<T> random_matrix(Eigen::Index r, Eigen::Index c, miqd::Rng& rng, double lo = -1,
                         double hi = 1) {
  MatrixX<T> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<T>(rng.uniform(lo, hi));
  return m;
}

// Two agents; agent 0 observes 3 values and acts in 1-D, agent 1 observes 2 and acts in 2-D.
miqd::nn::TeamLayout small_team(Activation hidden = Activation::relu) {
  return miqd::nn::TeamLayout({MlpLayout({3, 5, 1}, {hidden, Activation::tanh}),
                               MlpLayout({2, 4, 2}, {hidden, Activation::tanh})});
}

// Agent outputs by separate single-sample forward calls on each agent's own slice.
template <class T>
VectorX<T> team_action(const miqd::nn::TeamLayout& team_layout, std::span<const T> team,
                       const VectorX<T>& obs) {
  const auto& layouts = team_layout.agents();
  VectorX<T> u(3);
  std::size_t p = 0;
  Eigen::Index o = 0, a = 0;
  for (const auto& l : layouts) {
    miqd::nn::ConstMlpView<T> net(l, team.subspan(p, l.num_parameters()));
    VectorX<T> x = obs.segment(o, static_cast<Eigen::Index>(l.input_size()));
    VectorX<T> y(static_cast<Eigen::Index>(l.output_size()));
    net.forward(x, y);
    u.segment(a, y.size()) = y;
    p += l.num_parameters();
    o += x.size();
    a += y.size();
  }
  return u;
}

template <class T>
T single_q(miqd::nn::Mlp<T>& head, const VectorX<T>& s, const VectorX<T>& u) {
  VectorX<T> x(s.size() + u.size());
  x << s, u;
  VectorX<T> y(1);
  head.forward(x, y);
  return y(0);
}

template <class T>
rl::Batch<T> random_batch(Eigen::Index n, miqd::Rng& rng) {
  rl::Batch<T> b;
  b.resize(rl::ReplayBufferLayout{.state_size = 4, .observation_size = 5, .action_size = 3}, 
           static_cast<std::size_t>(n));
  b.states = random_matrix<T>(4, n, rng);
  b.observations = random_matrix<T>(5, n, rng);
  b.actions = random_matrix<T>(3, n, rng);
  b.rewards = random_matrix<T>(1, n, rng);
  b.next_states = random_matrix<T>(4, n, rng);
  b.next_observations = random_matrix<T>(5, n, rng);
  b.dones = MatrixX<T>::Zero(1, n);
  return b;
}

rl::TwinCriticParams tiny_critic() {
  rl::TwinCriticParams p;
  p.hidden_sizes = {8};
  p.hidden_activation = Activation::tanh;
  return p;
}

}  // namespace

TEST_CASE("TargetActorValues: clipped double-Q at the target actors, by hand (no noise)") {
  miqd::Rng rng(miqd::test::seed());
  const auto layouts = small_team();
  rl::TwinCritic<double> critic(4, 3, tiny_critic(), rng);
  for (std::size_t j = 0; j < 2; ++j) {  // targets differ from the online heads
    auto p = critic.target_head(j).parameters();
    for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += rng.uniform(-0.5, 0.5);
  }
  rl::GreedyTeamActor<double> greedy(layouts, {}, rng);
  // Make the target team differ from the current one, to see which one is read.
  greedy.soft_update_target(1.0);
  for (auto& x : greedy.parameters()) x += rng.uniform(-0.2, 0.2);
  rl::TargetActorValues<double> provider(layouts, greedy.target_parameters(),
                                         {.noise_std = 0.0});
  static_assert(rl::TargetValueProvider<rl::TargetActorValues<double>, double>);
  auto batch = random_batch<double>(6, rng);
  MatrixX<double> v(1, 6);
  provider.next_values(critic, batch, MatrixX<double>(), rng, v);
  for (Eigen::Index i = 0; i < 6; ++i) {
    const VectorX<double> o1 = batch.next_observations.col(i), s1 = batch.next_states.col(i);
    const VectorX<double> u1 = team_action(layouts, greedy.target_parameters(), o1);
    const double expected = std::min(single_q(critic.target_head(0), s1, u1),
                                     single_q(critic.target_head(1), s1, u1));
    CHECK(v(0, i) == doctest::Approx(expected).epsilon(1e-12));
  }
  // TD target on top: y = r + 0.99 (1 - done) v, with a terminal sample.
  batch.dones(0, 2) = 1.0;
  MatrixX<double> y(1, 6);
  critic.compute_targets(batch.rewards, batch.dones, v, y);
  CHECK(y(0, 2) == doctest::Approx(batch.rewards(0, 2)));
  CHECK(y(0, 3) == doctest::Approx(batch.rewards(0, 3) + 0.99 * v(0, 3)));
}

TEST_CASE("TargetActorValues: smoothing noise is clipped and actions stay in [-1, 1]") {
  miqd::Rng rng(11);
  const auto layouts = small_team();
  rl::GreedyTeamActor<double> greedy(layouts, {}, rng);
  rl::TargetActorValues<double> noisy(layouts, greedy.target_parameters(), {});
  rl::TargetActorValues<double> clean(layouts, greedy.target_parameters(), {.noise_std = 0.0});
  const auto obs = random_matrix<double>(5, 2000, rng, -3, 3);
  MatrixX<double> u, u0;
  noisy.next_actions(obs, rng, u);
  clean.next_actions(obs, rng, u0);
  const MatrixX<double> diff = u - u0;
  CHECK(u.maxCoeff() <= 1.0);
  CHECK(u.minCoeff() >= -1.0);
  CHECK(diff.cwiseAbs().maxCoeff() <= 0.5 + 1e-12);
  // Interior entries move by N(0, 0.2^2) clipped at 0.5: the spread is close to 0.2.
  double s2 = 0;
  int n = 0;
  for (Eigen::Index i = 0; i < u0.size(); ++i) {
    if (std::abs(u0.data()[i]) < 0.3) {
      s2 += diff.data()[i] * diff.data()[i];
      ++n;
    }
  }
  REQUIRE(n > 1000);
  // Those entries are never clipped to [-1, 1] (|u0| + 0.5 < 1), so diff is N(0, 0.2^2)
  // clipped at +-c = 0.5 (values beyond set to +-c): with a = c / sigma,
  // E[diff^2] = sigma^2 (P(|Z| < a) - 2 a phi(a)) + c^2 P(|Z| > a), an rms of 0.1977.
  // The sample rms has a standard error of at most sigma / sqrt(2 n) (the normal's; the
  // clip only shortens the tails), and 4 standard errors bound it.
  const double sigma = 0.2, c = 0.5, a = c / sigma;
  const double outside = std::erfc(a / std::sqrt(2.0));  // P(|Z| > a)
  const double phi = std::exp(-0.5 * a * a) / std::sqrt(2.0 * std::numbers::pi);
  const double rms = std::sqrt(sigma * sigma * (1.0 - outside - 2.0 * a * phi) + c * c * outside);
  CHECK(std::abs(std::sqrt(s2 / n) - rms) < 4.0 * sigma / std::sqrt(2.0 * n));
  CHECK(diff.cwiseAbs().maxCoeff() > 0.45);  // the clip is reached sometimes
}

TEST_CASE("TeamSetMaxValues: max over teams of the clipped double-Q") {
  miqd::Rng rng(12);
  const auto layouts = small_team();
  rl::TwinCritic<double> critic(4, 3, tiny_critic(), rng);
  for (auto& x : critic.target_head(1).parameters()) x += rng.uniform(-0.5, 0.5);
  std::vector<rl::GreedyTeamActor<double>> teams;
  for (int i = 0; i < 3; ++i) teams.emplace_back(layouts, rl::GreedyActorParams{}, rng);
  rl::TeamSetMaxValues<double> provider(layouts);
  static_assert(rl::TargetValueProvider<rl::TeamSetMaxValues<double>, double>);
  auto batch = random_batch<double>(20, rng);
  MatrixX<double> v(1, 20);
  CHECK_THROWS_AS(provider.next_values(critic, batch, MatrixX<double>(), rng, v),
                  miqd::ConfigError);
  provider.set_teams({teams[0].target_parameters(), teams[1].target_parameters(),
                      teams[2].target_parameters()});
  provider.next_values(critic, batch, MatrixX<double>(), rng, v);
  std::vector<int> argmax_count(3, 0);
  for (Eigen::Index i = 0; i < 20; ++i) {
    double best = -1e300;
    int arg = 0;
    for (int k = 0; k < 3; ++k) {
      rl::TargetActorValues<double> one(layouts, teams[static_cast<std::size_t>(k)].target_parameters(),
                                        {.noise_std = 0.0});
      MatrixX<double> vk(1, 20);
      one.next_values(critic, batch, MatrixX<double>(), rng, vk);
      if (vk(0, i) > best) {
        best = vk(0, i);
        arg = k;
      }
    }
    ++argmax_count[static_cast<std::size_t>(arg)];
    CHECK(v(0, i) == doctest::Approx(best).epsilon(1e-12));
  }
  // Not a degenerate case where one team always wins.
  CHECK(*std::max_element(argmax_count.begin(), argmax_count.end()) < 20);
}

TEST_CASE("GreedyTeamActor: the first step follows the sign of d(-mean Q1(s, pi(o)))/dtheta") {
  // Each agent's gradient flows through Q_1's input slice of its own action while the
  // others' actions come from their own actors (MATD3); finite differences on the whole
  // team vector check all agents at once.
  miqd::Rng rng(13);
  const auto layouts = small_team(Activation::tanh);
  rl::TwinCritic<double> critic(4, 3, tiny_critic(), rng);
  rl::GreedyTeamActor<double> greedy(layouts, {.learning_rate = 1e-5}, rng);
  const auto batch = random_batch<double>(9, rng);
  const VectorX<double> theta0 =
      Eigen::Map<const VectorX<double>>(greedy.parameters().data(),
                                        static_cast<Eigen::Index>(greedy.num_parameters()));
  auto loss = [&](const VectorX<double>& theta) {
    std::span<const double> team(theta.data(), static_cast<std::size_t>(theta.size()));
    double l = 0;
    for (Eigen::Index i = 0; i < 9; ++i) {
      const VectorX<double> o = batch.observations.col(i), s = batch.states.col(i);
      l -= single_q(critic.head(0), s, team_action(layouts, team, o));
    }
    return l / 9;
  };
  const double mean_q = greedy.update(critic, batch);
  CHECK(-mean_q == doctest::Approx(loss(theta0)).epsilon(1e-12));
  const VectorX<double> delta =
      Eigen::Map<const VectorX<double>>(greedy.parameters().data(), theta0.size()) - theta0;
  int checked = 0;
  for (Eigen::Index k = 0; k < theta0.size(); ++k) {
    VectorX<double> tp = theta0, tm = theta0;
    tp(k) += 1e-6;
    tm(k) -= 1e-6;
    const double g = (loss(tp) - loss(tm)) / 2e-6;
    if (std::abs(g) < 1e-6) continue;
    ++checked;
    // Adam's first step is -lr g / (|g| + eps) exactly (eps = 1e-8: within 1 % of -lr sign(g)
    // for |g| >= 1e-6); relative, so a flipped sign or a missing step fails.
    CHECK(delta(k) == miqd::test::rel(-1e-5 * g / (std::abs(g) + 1e-8), 1e-6));
  }
  CHECK(checked > static_cast<int>(theta0.size()) / 2);
  // The target is untouched by the actor step and follows by Polyak averaging.
  const VectorX<double> target0 = Eigen::Map<const VectorX<double>>(
      greedy.target_parameters().data(), theta0.size());
  CHECK((target0 - theta0).cwiseAbs().maxCoeff() == 0.0);
  greedy.soft_update_target(0.25);
  const VectorX<double> now =
      Eigen::Map<const VectorX<double>>(greedy.parameters().data(), theta0.size());
  const VectorX<double> expected = 0.25 * now + 0.75 * target0;
  CHECK((Eigen::Map<const VectorX<double>>(greedy.target_parameters().data(), theta0.size()) -
         expected).cwiseAbs().maxCoeff() < 1e-15);
}

TEST_CASE("GreedyTeamActor: Q_1's part on a pool takes the same steps as on the caller") {
  // The batch's columns are split into two fixed halves whatever the pool; 9 columns (4 and
  // 5) and 1 column (an empty first half) included.
  for (const Eigen::Index n : {Eigen::Index{9}, Eigen::Index{1}, Eigen::Index{256}}) {
    CAPTURE(n);
    miqd::Rng rng(21);
    const auto layouts = small_team(Activation::tanh);
    rl::TwinCritic<float> critic(4, 3, tiny_critic(), rng);
    rl::GreedyTeamActor<float> inline_actor(layouts, {}, rng);
    miqd::Rng copy_rng(21);
    rl::TwinCritic<float> critic_copy(4, 3, tiny_critic(), copy_rng);
    rl::GreedyTeamActor<float> pooled_actor(layouts, {}, copy_rng);
    miqd::parallel::ThreadPool pool(2);
    for (int step = 0; step < 3; ++step) {
      const auto batch = random_batch<float>(n, rng);
      const double q_inline = inline_actor.update(critic, batch);
      const double q_pooled = pooled_actor.update(critic_copy, batch, MatrixX<float>(), &pool);
      CHECK(q_inline == q_pooled);
    }
    const auto a = inline_actor.parameters(), b = pooled_actor.parameters();
    CHECK(std::equal(a.begin(), a.end(), b.begin()));
  }
}

TEST_CASE("Matd3::critic_step uses the provider's V(s') in y = r + gamma (1 - done) V") {
  struct ConstantValues {
    double value;
    void next_values(rl::TwinCritic<double>&, const rl::Batch<double>&,
                     const Eigen::Ref<const MatrixX<double>>&, miqd::Rng&,
                     Eigen::Ref<MatrixX<double>> v) const {
      v.setConstant(value);
    }
  };
  static_assert(rl::TargetValueProvider<ConstantValues, double>);
  miqd::Rng rng(14);
  rl::Matd3Params p;
  p.critic = tiny_critic();
  rl::Matd3<double> td3(4, small_team(), p, rng);
  auto batch = random_batch<double>(8, rng);
  batch.dones(0, 5) = 1.0;
  MatrixX<double> q1(1, 8), q2(1, 8);
  td3.critic().q_values(batch.states, batch.actions, MatrixX<double>(), q1, q2);
  MatrixX<double> y = batch.rewards.array() + 0.99 * 3.0;
  y(0, 5) = batch.rewards(0, 5);
  const double expected = ((q1 - y).squaredNorm() + (q2 - y).squaredNorm()) / 8.0;
  ConstantValues three{3.0};
  const double loss = td3.critic_step(batch, MatrixX<double>(), batch.rewards, three, rng);
  CHECK(loss == doctest::Approx(expected).epsilon(1e-12));
}

namespace {

// A cooperative three-step bandit with state-dependent optima: s ~ U(-1, 1)^2 each step
// (independent of the actions), both agents observe s, and
// r = -(u_1 - a(s))^2 - (u_2 - b(s))^2 with a = 0.5 s_0 + 0.3 s_1, b = -0.4 s_0 + 0.5 s_1.
// The optimal team returns 0; truncation (not termination) ends an episode, so the critic
// must bootstrap through the target actors.
struct Bandit {
  static constexpr Eigen::Index kSteps = 3;
  static float a(float s0, float s1) { return 0.5f * s0 + 0.3f * s1; }
  static float b(float s0, float s1) { return -0.4f * s0 + 0.5f * s1; }
  static float reward(const MatrixX<float>& s, const MatrixX<float>& u, Eigen::Index i) {
    const float da = u(0, i) - a(s(0, i), s(1, i));
    const float db = u(1, i) - b(s(0, i), s(1, i));
    return -(da * da + db * db);
  }
  static MatrixX<float> observe(const MatrixX<float>& s) {
    MatrixX<float> o(4, s.cols());
    o << s, s;
    return o;
  }
};

// With first_state_reward, the stored reward of each step is its first state coordinate
// instead of the bandit's reward (the same episodes otherwise, for the same rng).
void fill_bandit_buffer(rl::ReplayBuffer<float>& buffer, int episodes, miqd::Rng& rng,
                        bool first_state_reward = false) {
  for (int e = 0; e < episodes; ++e) {
    MatrixX<float> states = random_matrix<float>(2, Bandit::kSteps + 1, rng);
    const MatrixX<float> s = states.leftCols(Bandit::kSteps);
    const MatrixX<float> s1 = states.rightCols(Bandit::kSteps);
    const MatrixX<float> u = random_matrix<float>(2, Bandit::kSteps, rng);
    MatrixX<float> r(1, Bandit::kSteps);
    for (Eigen::Index t = 0; t < Bandit::kSteps; ++t) r(0, t) = Bandit::reward(s, u, t);
    if (first_state_reward) r = s.row(0);
    buffer.add_episode(s, Bandit::observe(s), u, r, s1, Bandit::observe(s1),
                       MatrixX<float>::Zero(1, Bandit::kSteps), MatrixX<float>(0, Bandit::kSteps),
                       MatrixX<float>(), VectorX<float>());
  }
}

double bandit_mean_reward(rl::GreedyTeamActor<float>& team, miqd::Rng& rng) {
  const MatrixX<float> s = random_matrix<float>(2, 1000, rng);
  MatrixX<float> u(2, 1000);
  team.act_batch(Bandit::observe(s), u);
  double sum = 0;
  for (Eigen::Index i = 0; i < 1000; ++i) sum += Bandit::reward(s, u, i);
  return sum / 1000;
}

// Bit-for-bit equality of two learners' critics and greedy actors (targets included).
bool same_learners(const rl::Matd3<float>& a, const rl::Matd3<float>& b) {
  auto same = [](std::span<const float> x, std::span<const float> y) {
    return std::equal(x.begin(), x.end(), y.begin(), y.end());
  };
  bool equal = same(a.actor().parameters(), b.actor().parameters()) &&
               same(a.actor().target_parameters(), b.actor().target_parameters());
  for (std::size_t j = 0; j < 2; ++j) {
    equal = equal && a.critic().head(j).parameters() == b.critic().head(j).parameters() &&
            a.critic().target_head(j).parameters() == b.critic().target_head(j).parameters();
  }
  return equal;
}

}  // namespace

TEST_CASE("Matd3: learns a cooperative bandit with state-dependent optima") {
  miqd::Rng rng(miqd::test::seed());
  rl::ReplayBuffer<float> buffer({.state_size = 2, .observation_size = 4, .action_size = 2});
  fill_bandit_buffer(buffer, 1000, rng);
  const auto layouts = miqd::nn::TeamLayout::actors({2, 2}, {1, 1}, {16});
  rl::Matd3Params p;
  p.critic.hidden_sizes = {32, 32};
  p.critic.learning_rate = 2e-3;
  p.critic.gamma = 0.5;
  p.critic.tau = 0.02;
  p.actor.learning_rate = 2e-3;
  p.actor.tau = 0.02;
  p.batch_size = 64;
  rl::Matd3<float> td3(2, layouts, p, rng);
  miqd::Rng eval_rng(99);
  const double before = bandit_mean_reward(td3.actor(), eval_rng);
  const auto stats = td3.train(buffer, 1500, rng);
  miqd::Rng eval_rng2(99);
  const double after = bandit_mean_reward(td3.actor(), eval_rng2);
  MESSAGE("bandit mean reward: initial team " << before << ", after MATD3 " << after
          << " (optimum 0); last critic loss " << stats.critic_loss);
  CHECK(stats.critic_steps == 1500);
  CHECK(stats.actor_steps == 750);
  CHECK(td3.actor().updates() == 750);
  CHECK(td3.critic().updates() == 1500);
  // A random team scores about -0.25 here and a uniformly random action about -0.9.
  CHECK(before < -0.1);
  CHECK(after > -0.04);
}

TEST_CASE("Matd3: save and load resume training exactly") {
  miqd::Rng rng(31);
  rl::ReplayBuffer<float> buffer({.state_size = 2, .observation_size = 4, .action_size = 2});
  fill_bandit_buffer(buffer, 50, rng);
  const auto layouts = miqd::nn::TeamLayout::actors({2, 2}, {1, 1}, {8});
  rl::Matd3Params p;
  p.critic.hidden_sizes = {16};
  p.batch_size = 16;
  rl::Matd3<float> a(2, layouts, p, rng);
  a.train(buffer, 7, rng);  // odd: the next actor step comes after one critic step
  std::stringstream ss;
  a.save(ss);
  const std::string bytes = ss.str();
  miqd::Rng other(1234);
  rl::Matd3<float> b(2, layouts, p, other);
  std::istringstream in(bytes);
  b.load(in);
  CHECK(b.steps() == 7);
  miqd::Rng ra(5), rb(5);
  a.train(buffer, 5, ra);
  b.train(buffer, 5, rb);
  CHECK(same_learners(a, b));
  for (std::size_t cut : {std::size_t{3}, bytes.size() / 3, bytes.size() - 2}) {
    std::istringstream t(bytes.substr(0, cut));
    rl::Matd3<float> c(2, layouts, p, other);
    CHECK_THROWS_AS(c.load(t), miqd::FormatError);
  }
  rl::Matd3Params wider = p;
  wider.critic.hidden_sizes = {17};
  rl::Matd3<float> d(2, layouts, wider, other);
  std::istringstream again(bytes);
  CHECK_THROWS_AS(d.load(again), miqd::DimensionError);
}

TEST_CASE("Matd3::train with a reward relabelling learns as from the relabelled buffer") {
  // QD-PG's diversity critic sees its batches through relabel(batch, rewards). Relabelling
  // r := s_0 must give, bit for bit, the learner trained on a buffer storing r = s_0 (same
  // initial weights, same sampling stream), and not the one trained on the stored rewards.
  miqd::Rng fill(41);
  miqd::Rng fill_again = fill;
  const rl::ReplayBufferLayout buffer_layout{.state_size = 2, .observation_size = 4,
                                             .action_size = 2};
  rl::ReplayBuffer<float> original(buffer_layout), relabelled(buffer_layout);
  fill_bandit_buffer(original, 30, fill);
  fill_bandit_buffer(relabelled, 30, fill_again, true);
  const auto layouts = miqd::nn::TeamLayout::actors({2, 2}, {1, 1}, {8});
  rl::Matd3Params p;
  p.critic.hidden_sizes = {16};
  p.batch_size = 16;
  const miqd::Rng init(42);
  auto learner = [&] {
    miqd::Rng r = init;
    return rl::Matd3<float>(2, layouts, p, r);
  };
  rl::Matd3<float> by_relabel = learner(), by_buffer = learner(), by_reward = learner();
  REQUIRE(same_learners(by_relabel, by_buffer));
  miqd::Rng r1(43), r2(43), r3(43);
  std::size_t calls = 0;
  const auto relabel_stats =
      by_relabel.train(original, 10, r1, [&](const rl::Batch<float>& batch, MatrixX<float>& r) {
        ++calls;
        r = batch.states.row(0);
      });
  const auto buffer_stats = by_buffer.train(relabelled, 10, r2);
  by_reward.train(original, 10, r3);
  CHECK(calls == 10);  // once per critic step
  CHECK(relabel_stats.actor_steps == 5);
  CHECK(same_learners(by_relabel, by_buffer));
  CHECK(relabel_stats.critic_loss == buffer_stats.critic_loss);
  CHECK(relabel_stats.actor_q == buffer_stats.actor_q);
  CHECK_FALSE(same_learners(by_relabel, by_reward));
  CHECK(by_relabel.critic().head(0).parameters() != by_reward.critic().head(0).parameters());
}
