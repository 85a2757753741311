// rl::td_targets, the one TD step of the library: y = r + gamma (1 - done) V(s') by hand
// with a provider whose V(s') is known, the provider's pool form used exactly when a pool
// is given, and the stream handed to the provider as is.
#include <doctest/doctest.h>

#include <cstddef>

#include <miqd/core/eigen.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/parallel/thread_pool.hpp>
#include <miqd/rl/replay_buffer.hpp>
#include <miqd/rl/td_step.hpp>
#include <miqd/rl/twin_critic.hpp>

namespace {

using miqd::MatrixX;

// V(s'_i) = the first coordinate of s'_i plus one draw from the stream; counts each form.
struct KnownValues {
  int serial = 0, pooled = 0;
  void next_values(miqd::rl::TwinCritic<float>&, const miqd::rl::Batch<float>& b,
                   const Eigen::Ref<const MatrixX<float>>&, miqd::Rng& rng, Eigen::Ref<MatrixX<float>> v) {
    ++serial;
    fill(b, rng, v);
  }
  void next_values(miqd::rl::TwinCritic<float>&, const miqd::rl::Batch<float>& b,
                   const Eigen::Ref<const MatrixX<float>>&, miqd::Rng& rng, Eigen::Ref<MatrixX<float>> v,
                   miqd::parallel::ThreadPool&) {
    ++pooled;
    fill(b, rng, v);
  }
  static void fill(const miqd::rl::Batch<float>& b, miqd::Rng& rng, Eigen::Ref<MatrixX<float>> v) {
    const float noise = static_cast<float>(rng.uniform());
    for (Eigen::Index i = 0; i < v.cols(); ++i) v(0, i) = b.next_states(0, i) + noise;
  }
};
static_assert(miqd::rl::ParallelTargetValueProvider<KnownValues, float>);

miqd::rl::Batch<float> three_transitions() {
  miqd::rl::Batch<float> b;
  b.states = MatrixX<float>::Zero(2, 3);
  b.actions = MatrixX<float>::Zero(1, 3);
  b.next_states.resize(2, 3);
  b.next_states << 1.0f, -2.0f, 4.0f,
                   0.0f, 0.0f, 0.0f;
  b.rewards.resize(1, 3);
  b.rewards << 0.5f, 1.0f, -1.0f;
  b.dones.resize(1, 3);
  b.dones << 0.0f, 1.0f, 0.0f;
  return b;
}

}  // namespace

TEST_CASE("rl::td_targets: y = r + gamma (1 - done) V(s'), by hand, with or without a pool") {
  miqd::Rng init(1);
  miqd::rl::TwinCritic<float> critic(2, 1, {.hidden_sizes = {4}, .gamma = 0.9}, init);
  const auto batch = three_transitions();
  MatrixX<float> rewards = batch.rewards;
  rewards(0, 0) = 2.0f;  // the rewards given are used, not the batch's
  KnownValues provider;
  MatrixX<float> next, y;
  miqd::Rng rng(7), expected_rng(7);
  const float noise = static_cast<float>(expected_rng.uniform());

  miqd::rl::td_targets(critic, batch, MatrixX<float>(), rewards, provider, rng, next, y, nullptr);
  CHECK(provider.serial == 1);
  CHECK(provider.pooled == 0);
  REQUIRE(y.rows() == 1);
  REQUIRE(y.cols() == 3);
  CHECK(next(0, 0) == 1.0f + noise);
  CHECK(y(0, 0) == doctest::Approx(2.0 + 0.9 * (1.0 + noise)).epsilon(1e-6).scale(0));
  CHECK(y(0, 1) == doctest::Approx(1.0).epsilon(1e-6).scale(0));  // terminal: no bootstrap
  CHECK(y(0, 2) == doctest::Approx(-1.0 + 0.9 * (4.0 + noise)).epsilon(1e-6).scale(0));
  CHECK(rng() == expected_rng());  // the provider's one draw, nothing more

  miqd::parallel::ThreadPool pool(2);
  MatrixX<float> y_pool;
  miqd::Rng rng2(7);
  miqd::rl::td_targets(critic, batch, MatrixX<float>(), rewards, provider, rng2, next, y_pool, &pool);
  CHECK(provider.pooled == 1);
  CHECK(y_pool == y);
}
