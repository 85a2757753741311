// The gradient emitters (PGA-ME's, QD-PG's and MIQD's) driven one call at a time, with
// the archive and replay buffers of a real toy run after initialise().
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "algorithm/known_elites.hpp"
#include "algorithm/toy_algorithms.hpp"

namespace {

using miqd::MatrixX;
using miqd::VectorX;

using miqd::env::CoopPoint;

// The loop's context rebuilt from its public parts, with a pool of our own.
template <class Algo>
struct LoopContext {
  miqd::parallel::ThreadPool pool{1};
  miqd::algorithm::Context<typename Algo::archive_type, typename Algo::environment_type> ctx;
  explicit LoopContext(const Algo& algo)
      : ctx{algo.archive(), algo.layout(), algo.environment(), pool, algo.params().rollout, 1} {}
};

std::span<const float> column(const MatrixX<float>& m, Eigen::Index c) {
  return {m.col(c).data(), static_cast<std::size_t>(m.rows())};
}

// Whether `team` is, bit for bit, the team of some elite of `archive`.
template <class Archive>
bool is_elite(const Archive& archive, std::span<const float> team) {
  for (auto c : archive.occupied_cells()) {
    const auto s = archive.solution(c);
    if (std::equal(s.begin(), s.end(), team.begin(), team.end())) return true;
  }
  return false;
}

// Every episode lasts exactly 50 steps.
CoopPoint::params_type no_termination() {
  CoopPoint::params_type task;
  task.terminate_outside = false;
  return task;
}

// One batch and one fd* from `a`'s buffer, and the TD targets both runs' MIQD emitters
// compute for them from equal streams.
struct TwinTargets {
  miqd::rl::Batch<float> batch;
  VectorX<float> fd_star;
  MatrixX<float> ya, yb;
};

template <class A, class B>
TwinTargets twin_targets(A& a, B& b, Eigen::Index fd_column) {
  TwinTargets t;
  auto& ea = std::get<1>(a.emitters());
  auto& eb = std::get<1>(b.emitters());
  miqd::Rng sample(51);
  ea.buffer().sample(t.batch, 64, sample);
  t.fd_star = t.batch.fragment_descriptors.col(fd_column);
  miqd::Rng ra(52), rb(52);
  ea.td_targets(a.archive(), t.batch, t.fd_star, ra, t.ya);
  eb.td_targets(b.archive(), t.batch, t.fd_star, rb, t.yb);
  return t;
}

}  // namespace

TEST_CASE("PgEmitter: PG children climb the critic, the last column is the greedy actor") {
  auto algo = miqd::test::toy_pga_me(41);
  algo.initialise();
  auto& pg = std::get<1>(algo.emitters());
  LoopContext<miqd::test::ToyPga> loop(algo);
  miqd::Rng rng(42);
  pg.prepare(loop.ctx, rng);
  REQUIRE(pg.last_stats().critic_steps == 40);
  auto batch = miqd::test::nan_batch(algo.layout().num_parameters(), 8);
  pg.emit(loop.ctx, rng, batch, 3, 4);
  CHECK(miqd::test::wrote_exactly(batch, 3, 4));
  for (Eigen::Index c = 3; c < 6; ++c) CHECK_FALSE(is_elite(algo.archive(), column(batch, c)));
  const auto actor = pg.targets().actor().parameters();
  const auto greedy = column(batch, 6);
  CHECK(std::equal(actor.begin(), actor.end(), greedy.begin(), greedy.end()));
}

TEST_CASE("QdPgMA: the diversity emitter's last column is its own greedy actor, trained on novelty") {
  auto algo = miqd::test::toy_qd_pg_ma(44);
  algo.initialise();
  auto& quality = std::get<0>(algo.emitters());
  auto& diversity = std::get<1>(algo.emitters());
  LoopContext<miqd::test::ToyQdPg> loop(algo);
  miqd::Rng rng(45);
  quality.prepare(loop.ctx, rng);
  diversity.prepare(loop.ctx, rng);
  auto batch = miqd::test::nan_batch(algo.layout().num_parameters(), 8);
  diversity.emit(loop.ctx, rng, batch, 3, 3);
  CHECK(miqd::test::wrote_exactly(batch, 3, 3));
  const auto actor = diversity.targets().actor().parameters();
  const auto greedy = column(batch, 5);
  CHECK(std::equal(actor.begin(), actor.end(), greedy.begin(), greedy.end()));
  // Its own actor, not the quality emitter's: the two critics train on different rewards.
  const auto other = quality.targets().actor().parameters();
  CHECK_FALSE(std::equal(other.begin(), other.end(), greedy.begin(), greedy.end()));
}

TEST_CASE("PgEmitter: until the buffer holds a batch, children are copies of their parents") {
  auto params = miqd::test::toy_loop(43);
  params.init_teams = 1;  // at most 50 transitions, fewer than the batch of 64
  miqd::test::ToyPga algo(params, CoopPoint{}, miqd::test::toy_grid(),
                          miqd::algorithm::pga_me_emitters(miqd::test::toy_pg()));
  algo.initialise();
  auto& pg = std::get<1>(algo.emitters());
  REQUIRE(pg.buffer().size() < 64);
  LoopContext<miqd::test::ToyPga> loop(algo);
  miqd::Rng rng(44);
  const auto critic_before = pg.critic().head(0).parameters().eval();
  pg.prepare(loop.ctx, rng);
  CHECK(pg.last_stats().critic_steps == 0);
  CHECK(pg.critic().head(0).parameters() == critic_before);
  auto batch = miqd::test::nan_batch(algo.layout().num_parameters(), 4);
  pg.emit(loop.ctx, rng, batch, 0, 4);
  CHECK(miqd::test::wrote_exactly(batch, 0, 4));
  for (Eigen::Index c = 0; c < 3; ++c) CHECK(is_elite(algo.archive(), column(batch, c)));
  const auto actor = pg.targets().actor().parameters();
  CHECK(std::equal(actor.begin(), actor.end(), column(batch, 3).begin(), column(batch, 3).end()));
}

TEST_CASE("PgEmitter: the novelty critic learns another reward than the quality critic") {
  // Two emitters alike but for the reward, set up, fed and trained from the same streams:
  // if the novelty reward were not substituted for r, their critics would be identical.
  auto algo = miqd::test::toy_map_elites(45);
  algo.initialise();
  LoopContext<miqd::test::ToyMe> loop(algo);
  const auto params = miqd::test::toy_qd_pg(0.5);
  miqd::algorithm::PgEmitter<> quality(params);
  miqd::algorithm::PgEmitter<miqd::intrinsic::Novelty<float>, miqd::algorithm::RewardUse::replace> diversity(params);
  miqd::Rng setup_q(46), setup_d(46);
  quality.setup(loop.ctx, setup_q);
  diversity.setup(loop.ctx, setup_d);
  REQUIRE(quality.critic().head(0).parameters() ==
          diversity.critic().head(0).parameters());
  // Episodes of the archive's elites, with transitions, observed by both.
  std::vector<miqd::env::EpisodeResult> results;
  MatrixX<float> teams(static_cast<Eigen::Index>(algo.layout().num_parameters()), 0);
  for (auto c : algo.archive().occupied_cells()) {
    const auto s = algo.archive().solution(c);
    miqd::nn::TeamPolicy<float> policy(algo.layout(), s);
    CoopPoint env;
    miqd::Rng r(c);
    results.push_back(miqd::env::evaluate(policy, env, r, {.record_transitions = true}));
  }
  auto train = [&](auto& e) {
    e.observe(loop.ctx, teams, results);
    miqd::Rng rng(47);
    e.prepare(loop.ctx, rng);
    CHECK(e.last_stats().critic_steps == 40);
  };
  train(quality);
  train(diversity);
  const auto a = quality.critic().head(0).parameters();
  const auto b = diversity.critic().head(0).parameters();
  CHECK(a.allFinite());
  CHECK(b.allFinite());
  CHECK((a - b).cwiseAbs().maxCoeff() > 1e-4);
}

TEST_CASE("MiqdEmitter: writes exactly its columns; children climb towards their fd*") {
  auto algo = miqd::test::toy_miqd_loop(48);
  algo.initialise();
  auto& mi = std::get<1>(algo.emitters());
  LoopContext<miqd::test::ToyMiqd> loop(algo);
  miqd::Rng rng(49);
  mi.prepare(loop.ctx, rng);
  auto batch = miqd::test::nan_batch(algo.layout().num_parameters(), 8);
  mi.emit(loop.ctx, rng, batch, 1, 4);
  CHECK(miqd::test::wrote_exactly(batch, 1, 4));
  for (Eigen::Index c = 1; c < 5; ++c) CHECK_FALSE(is_elite(algo.archive(), column(batch, c)));
}

TEST_CASE("MiqdEmitter: the target adds lambda times MINE's reward; candidates are N_K(fd*)") {
  // Two runs alike but for lambda: after initialise() their buffers, critics and MINE
  // networks are the same (nothing has trained yet), so on one batch and one fd* the
  // targets differ by lambda I(s, u; fd*) exactly, up to float rounding.
  auto with_mi = miqd::test::toy_miqd();
  with_mi.intrinsic_weight = 0.1;
  auto without_mi = with_mi;
  without_mi.intrinsic_weight = 0.0;
  auto a = miqd::test::toy_miqd_loop(50, 1, {}, with_mi);
  auto b = miqd::test::toy_miqd_loop(50, 1, {}, without_mi);
  a.initialise();
  b.initialise();
  auto& ea = std::get<1>(a.emitters());
  const auto [batch, fd_star, ya, yb] = twin_targets(a, b, 7);
  auto mine = ea.intrinsic();
  MatrixX<float> reward(1, 64);
  mine.rewards(batch, fd_star, reward);
  // The reward is not trivially constant, so the comparison below can fail.
  CHECK(reward.maxCoeff() - reward.minCoeff() > 1e-3);
  for (Eigen::Index i = 0; i < 64; ++i) {
    CAPTURE(i);
    CHECK(std::abs(ya(0, i) - yb(0, i) - 0.1f * reward(0, i)) <= 1e-5f * (1.0f + std::abs(ya(0, i))));
  }

  // The candidate teams are the N_K = 3 elites nearest fd* (brute force here), in order.
  std::vector<std::pair<double, std::size_t>> by_distance;
  for (auto c : a.archive().occupied_cells()) {
    const auto d = a.archive().descriptor(c);
    double d2 = 0;
    for (Eigen::Index f = 0; f < fd_star.size(); ++f) {
      const double diff = static_cast<double>(d[static_cast<std::size_t>(f)]) - fd_star(f);
      d2 += diff * diff;
    }
    by_distance.emplace_back(d2, c);
  }
  std::sort(by_distance.begin(), by_distance.end());
  const auto candidates = ea.candidate_teams();
  REQUIRE(candidates.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    const auto expected = a.archive().solution(by_distance[k].second);
    CHECK(std::equal(expected.begin(), expected.end(), candidates[k].begin(), candidates[k].end()));
  }
}

TEST_CASE("MiqdEmitter: the episode-descriptor ablation stores each episode's descriptor") {
  auto algo = miqd::test::toy_miqd_loop<miqd::test::ToyMiqdEpisode>(53, 1, no_termination());
  algo.initialise();
  const auto& buf = std::get<1>(algo.emitters()).buffer();
  REQUIRE(buf.size() == 32 * 50);
  const auto feats = buf.features();
  const auto fds = buf.fragment_descriptors();
  // Episode 0 fills slots 0..49: its descriptor is the mean of phi over its steps (eq. 15).
  for (Eigen::Index f = 0; f < 2; ++f) {
    double mean = 0;
    for (Eigen::Index t = 0; t < 50; ++t) mean += feats(f, t);
    mean /= 50;
    for (Eigen::Index t = 0; t < 50; ++t) {
      CHECK(fds(f, t) == doctest::Approx(mean).epsilon(1e-5).scale(0));
    }
  }
  // With fragments (the default) the stored values vary along the episode.
  auto fragments = miqd::test::toy_miqd_loop(53, 1, no_termination());
  fragments.initialise();
  const auto fd = std::get<1>(fragments.emitters()).buffer().fragment_descriptors();
  CHECK(fd.leftCols(50).row(0).maxCoeff() - fd.leftCols(50).row(0).minCoeff() > 1e-3);
}

TEST_CASE("MiqdEmitter: one iteration trains the critic and MINE") {
  auto algo = miqd::test::toy_miqd_loop(54);
  algo.initialise();
  const auto& mi = std::get<1>(algo.emitters());
  const VectorX<float> critic0 = mi.critic().head(0).parameters();
  const VectorX<float> critic1 = mi.critic().head(1).parameters();
  const VectorX<float> mine0 = mi.intrinsic().network().parameters();
  algo.step();
  CHECK((mi.critic().head(0).parameters() - critic0).cwiseAbs().maxCoeff() > 1e-4);
  CHECK((mi.critic().head(1).parameters() - critic1).cwiseAbs().maxCoeff() > 1e-4);
  CHECK((mi.intrinsic().network().parameters() - mine0).cwiseAbs().maxCoeff() > 1e-5);
  CHECK(mi.intrinsic().steps() == 40);
}

TEST_CASE("MIQD's ablations: thread count does not change the archive; resume is exact") {
  using namespace miqd::test;
  check_threads_and_resume([](std::size_t t) { return toy_miqd_loop<ToyMiqdEpisode>(55, t); });
  check_threads_and_resume([](std::size_t t) { return toy_miqd_loop<ToyMiqdNoMi>(55, t); });
  check_threads_and_resume([](std::size_t t) { return toy_miqd_loop<ToyMiqdRandom>(55, t); });
}

TEST_CASE("MiqdNoMutualInformation: no reward is added and none is trained") {
  // The critic is built before any intrinsic reward, so both runs start from the same
  // critic; without MI the target is then exactly MIQD's with lambda = 0.
  auto lambda0 = miqd::test::toy_miqd();
  lambda0.intrinsic_weight = 0.0;
  auto a = miqd::test::toy_miqd_loop<miqd::test::ToyMiqdNoMi>(56);
  auto b = miqd::test::toy_miqd_loop(56, 1, {}, lambda0);
  a.initialise();
  b.initialise();
  auto& ea = std::get<1>(a.emitters());
  auto& eb = std::get<1>(b.emitters());
  REQUIRE(ea.critic().head(0).parameters() == eb.critic().head(0).parameters());
  const auto t = twin_targets(a, b, 3);
  CHECK(t.ya == t.yb);
  a.step();
  CHECK(ea.last_stats().intrinsic == 0.0);
  CHECK(std::isfinite(ea.last_stats().critic_loss));
}

TEST_CASE("MiqdRandomPolicies: the target's teams are uniform archive draws, not fd*'s nearest") {
  auto algo = miqd::test::toy_miqd_loop<miqd::test::ToyMiqdRandom>(59);
  algo.initialise();
  auto& e = std::get<1>(algo.emitters());
  const auto& archive = algo.archive();
  const VectorX<float> fd = VectorX<float>::Constant(2, 0.5f);
  const auto nearest = archive.nearest(std::span<const float>(fd.data(), 2), 3);
  miqd::Rng rng(60);
  std::vector<std::size_t> hits(archive.capacity(), 0);
  const int draws = 400;
  for (int k = 0; k < draws; ++k) {
    const auto cells = e.candidate_cells(archive, fd, rng);
    REQUIRE(cells.size() == 3);
    for (auto c : cells) {
      REQUIRE(archive.occupied(c));
      ++hits[c];
    }
  }
  // 1200 uniform draws over the elites: every elite is drawn (the chance that one of ~20
  // is never drawn is below 20 (1 - 1/20)^1200, about 1e-25), so most draws are not the
  // three nearest fd*.
  std::size_t near_hits = 0;
  for (auto c : nearest) near_hits += hits[c];
  for (auto c : archive.occupied_cells()) CHECK(hits[c] > 0);
  CHECK(near_hits < static_cast<std::size_t>(draws * 3) / 2);
}
