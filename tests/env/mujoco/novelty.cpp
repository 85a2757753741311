// QD-PG's novelty reward on a MaMuJoCo rollout: intrinsic::Novelty::rewards on the rollout's
// transitions against a brute-force k-nearest computation with its own archive.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <span>
#include <vector>

#include <Eigen/Core>

#include <miqd/env/mujoco/mamujoco.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/intrinsic/novelty.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/rl/replay_buffer.hpp>

#include "env/mujoco/support.hpp"
#include "support/approx.hpp"
#include "support/seed.hpp"

namespace {

using miqd::env::mujoco::MaMuJoCo;

// One recorded episode of a random team, with exploration noise.
miqd::env::Transitions rollout(MaMuJoCo& env, std::uint64_t team_seed, std::uint64_t stream) {
  const miqd::test::Team team = miqd::test::random_team(env, team_seed);
  miqd::nn::TeamPolicy<float> policy(team.layout, std::span<const float>(team.params));
  miqd::Rng rng(miqd::test::seed(), stream);
  auto result = miqd::env::evaluate(policy, env, rng,
                                    {.episode_length = 200, .action_noise = 0.3,
                                     .record_transitions = true});
  REQUIRE(result.valid);
  return std::move(result.transitions);
}

// The add rule written out: a column joins when its nearest entry so far is farther than
// the threshold (Euclidean); no FIFO eviction here, so the capacity must not be reached.
std::vector<Eigen::VectorXd> archive_of(const Eigen::MatrixXd& offered, double threshold) {
  std::vector<Eigen::VectorXd> kept;
  for (Eigen::Index i = 0; i < offered.cols(); ++i) {
    double nearest = INFINITY;
    for (const auto& e : kept) nearest = std::min(nearest, (e - offered.col(i)).norm());
    if (kept.empty() || nearest > threshold) kept.emplace_back(offered.col(i));
  }
  return kept;
}

// Mean squared distance to the k nearest entries (all of them when fewer).
double knn_msd(const std::vector<Eigen::VectorXd>& archive, const Eigen::VectorXd& q,
               std::size_t k) {
  std::vector<double> d;
  for (const auto& e : archive) d.push_back((e - q).squaredNorm());
  std::sort(d.begin(), d.end());
  k = std::min(k, d.size());
  return std::accumulate(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), 0.0) /
         static_cast<double>(k);
}

}  // namespace

TEST_CASE("Novelty rewards vary over a MaMuJoCo rollout and match a brute-force k-nearest") {
  MaMuJoCo env = miqd::env::mujoco::make_task("ant-4x2");
  const std::size_t f = env.feature_size();
  // The archive holds the feet contacts another team visited in its first 25 steps (or
  // fewer, should the ant fall over): few enough of the 16 contact patterns that the
  // rollout below reaches some it lacks.
  const auto seen = rollout(env, 1, 1);
  const auto prefix = static_cast<Eigen::Index>(std::min<std::size_t>(25, seen.steps));
  const Eigen::MatrixXf seen_features = Eigen::Map<const Eigen::MatrixXf>(
      seen.features.data(), static_cast<Eigen::Index>(f), prefix);
  const miqd::intrinsic::NoveltyParams params;  // QDax's: k = 5, threshold 0.1
  miqd::intrinsic::Novelty<float> novelty(f, params);
  novelty.add(seen_features);
  const auto archive = archive_of(seen_features.cast<double>(), params.threshold);
  // Distinct contact patterns lie at least 1 apart, so with two or more entries every
  // expected reward is at least 1 / k: the relative check below applies to all of them.
  REQUIRE(archive.size() >= 2);
  REQUIRE(archive.size() < params.capacity);
  CHECK(novelty.size() == archive.size());

  // The rewards of this team's transitions, read from a replay buffer as QD-PG does.
  const auto episode = rollout(env, 2, 2);
  miqd::rl::ReplayBuffer<float> buffer({.state_size = episode.state_size,
                                        .observation_size = episode.observation_size,
                                        .action_size = episode.action_size,
                                        .feature_size = f});
  buffer.add_episode(episode, Eigen::MatrixXf(0, static_cast<Eigen::Index>(episode.steps)),
                     Eigen::VectorXf());
  std::vector<std::size_t> slots(episode.steps);
  std::iota(slots.begin(), slots.end(), std::size_t{0});
  miqd::rl::Batch<float> batch;
  buffer.gather(slots, batch);
  Eigen::MatrixXf r(1, static_cast<Eigen::Index>(episode.steps));
  novelty.rewards(batch, Eigen::MatrixXf(), r);

  CHECK(r.allFinite());
  CHECK(r.minCoeff() >= 0.0f);
  const double mean = r.cast<double>().mean();
  const double sd = std::sqrt((r.cast<double>().array() - mean).square().mean());
  CHECK(mean > 0.0);
  // Contacts are binary, so rewards are multiples of 1 / k; over 40 seeds sd / mean was
  // 0.18 to 0.35 (a constant reward gives 0).
  CHECK(sd > 0.1 * mean);
  for (std::size_t t = 0; t < episode.steps; ++t) {
    CAPTURE(t);
    const Eigen::VectorXd phi = batch.features.col(static_cast<Eigen::Index>(t)).cast<double>();
    CHECK(r(0, static_cast<Eigen::Index>(t)) ==
          miqd::test::rel(params.scale * knn_msd(archive, phi, params.k), 1e-6));
  }
}
