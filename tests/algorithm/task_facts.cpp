// What the loop takes from the task (env/task_facts.hpp): the QD-score's offset, and the
// descriptor box of an archive built without bounds, which the gradient emitters use too.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <span>
#include <vector>

#include <miqd/algorithm/dcg_map_elites.hpp>
#include <miqd/algorithm/map_elites.hpp>
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/core/error.hpp>
#include <miqd/env/coop_point.hpp>
#include "algorithm/toy_setup.hpp"

namespace alg = miqd::algorithm;

namespace {

// CoopPoint whose features, the point's position mapped to [0, 1], are reported in
// [-2, 2] instead, with that box declared.
class WideCoopPoint {
 public:
  std::size_t num_agents() const { return inner_.num_agents(); }
  std::size_t observation_size(std::size_t i) const { return inner_.observation_size(i); }
  std::size_t action_size(std::size_t i) const { return inner_.action_size(i); }
  std::size_t state_size() const { return inner_.state_size(); }
  std::size_t feature_size() const { return inner_.feature_size(); }
  std::size_t max_episode_steps() const { return inner_.max_episode_steps(); }
  std::vector<double> descriptor_lower() const { return std::vector<double>(feature_size(), -2.0); }
  std::vector<double> descriptor_upper() const { return std::vector<double>(feature_size(), 2.0); }
  void reset(miqd::Rng& rng) {
    inner_.reset(rng);
    widen();
  }
  miqd::env::StepResult step(std::span<const float> u) {
    auto r = inner_.step(u);
    widen();
    return r;
  }
  std::span<const float> observation(std::size_t i) const { return inner_.observation(i); }
  std::span<const float> state() const { return inner_.state(); }
  std::span<const float> features() const { return wide_; }

 private:
  void widen() {
    const auto f = inner_.features();
    wide_.resize(f.size());
    for (std::size_t k = 0; k < f.size(); ++k) wide_[k] = 4.0f * f[k] - 2.0f;
  }
  miqd::env::CoopPoint inner_;
  std::vector<float> wide_;
};

}  // namespace

TEST_CASE("QdLoop: the QD-score's offset is the task's lowest return unless given") {
  alg::LoopParams p = alg::LoopParams::small();
  using Algo = alg::MapElitesMA<miqd::env::CoopPoint>;
  // -(s + c) x 2 coordinates x 50 steps.
  Algo task(p, miqd::env::CoopPoint{}, miqd::archive::Grid({.cells_per_dim = {4, 4}}));
  CHECK(task.fitness_offset() == doctest::Approx(-6.0).epsilon(1e-12));
  p.rollout.episode_length = 20;  // the episode length the loop evaluates with
  Algo shorter(p, miqd::env::CoopPoint{}, miqd::archive::Grid({.cells_per_dim = {4, 4}}));
  CHECK(shorter.fitness_offset() == doctest::Approx(-2.4).epsilon(1e-12));
  p.fitness_offset = -1.0;
  Algo given(p, miqd::env::CoopPoint{}, miqd::archive::Grid({.cells_per_dim = {4, 4}}));
  CHECK(given.fitness_offset() == -1.0);
  given.initialise();
  double sum = 0;
  for (const auto& e : given.archive().elites()) sum += e.fitness + 1.0;
  CHECK(given.metrics().qd_score == doctest::Approx(sum).epsilon(1e-12));
  // A task that declares nothing: 0.
  alg::MapElitesMA<WideCoopPoint> silent(alg::LoopParams::small(), WideCoopPoint{},
                                         miqd::archive::Grid({.cells_per_dim = {4, 4}}));
  CHECK(silent.fitness_offset() == 0.0);
}

TEST_CASE("QdLoop: an archive built without bounds or solution size covers the task's box, sized to its teams") {
  using Algo = alg::MapElitesMA<WideCoopPoint>;
  Algo algo(alg::LoopParams::small(), WideCoopPoint{}, miqd::archive::Grid({.cells_per_dim = {8, 8}}));
  const auto& grid = algo.archive().tessellation().params();
  CHECK(grid.lower == std::vector<double>{-2.0, -2.0});
  CHECK(grid.upper == std::vector<double>{2.0, 2.0});
  CHECK(algo.archive().solution_size() == algo.layout().num_parameters());
  algo.initialise();
  for (int i = 0; i < 5; ++i) algo.step();
  // Descriptors in [-2, 2]^2 spread over the whole grid: cells below the middle are filled
  // too (a [0, 1] grid would clip every negative descriptor into its first row or column).
  std::size_t negative = 0;
  for (const auto& e : algo.archive().elites()) negative += e.descriptor[0] < 0.0f ? 1 : 0;
  CHECK(negative > 0);
  CHECK(algo.archive().size() > 8);

  // Bounds given are kept.
  Algo told(alg::LoopParams::small(), WideCoopPoint{},
            miqd::archive::Grid({.cells_per_dim = {8, 8}, .lower = {0, 0}, .upper = {1, 1}}));
  CHECK(told.archive().tessellation().params().lower == std::vector<double>{0.0, 0.0});

  // A CVT without bounds gets its centroids computed in the task's box.
  alg::MapElitesMA<WideCoopPoint, miqd::archive::Cvt> cvt(
      alg::LoopParams::small(), WideCoopPoint{}, miqd::archive::Cvt({.num_cells = 16, .dims = 2, .num_samples = 1600}));
  const auto centroids = cvt.archive().tessellation().centroids();
  float lowest = 1.0f;
  for (float c : centroids) {
    CHECK(c >= -2.0f);
    CHECK(c <= 2.0f);
    lowest = std::min(lowest, c);
  }
  CHECK(lowest < -1.0f);  // spread over [-2, 2], not [0, 1]
}

TEST_CASE("An archive without a solution size refuses elites until a loop sizes it") {
  miqd::archive::Grid unsized({.cells_per_dim = {4, 4}});
  CHECK_FALSE(unsized.sized());
  const std::vector<float> solution = {1.0f}, descriptor = {0.5f, 0.5f};
  const std::vector<double> fitness = {1.0};
  CHECK_THROWS_WITH_AS(unsized.add(solution, fitness, descriptor), doctest::Contains("sized by the QdLoop"),
                       miqd::Error);
  CHECK(miqd::archive::Grid({.cells_per_dim = {4, 4}}, 1).sized());
}

TEST_CASE("DcgEmitter normalises descriptors over the archive's box, the task's when none is given") {
  struct Parts {
    using environment_type = WideCoopPoint;
    using archive_type = miqd::archive::Grid;
    using emitters_type = std::tuple<alg::GaEmitter, alg::DcgEmitter>;
  };
  auto dcg = miqd::test::toy_dcg();
  alg::QdLoop<Parts> algo(miqd::test::toy_loop(61), WideCoopPoint{}, miqd::archive::Grid({.cells_per_dim = {8, 8}}),
                          alg::dcg_me_emitters(dcg));
  algo.initialise();
  algo.step();
  const auto& e = std::get<1>(algo.emitters());
  miqd::rl::Batch<float> batch;
  miqd::Rng rng(2);
  e.buffer().sample(batch, 256, rng);
  // Episode descriptors of [-2, 2] mapped to [-1, 1]: d / 2. Over a [0, 1] box they would
  // be 2 d - 1, in [-5, 3].
  for (Eigen::Index i = 0; i < batch.episode_descriptors.cols(); ++i) {
    for (Eigen::Index k = 0; k < batch.episode_descriptors.rows(); ++k) {
      CHECK(batch.episode_descriptors(k, i) >= -1.0f);
      CHECK(batch.episode_descriptors(k, i) <= 1.0f);
    }
  }
  // The premise: some episodes' descriptors lie outside [0, 1], where the two maps differ.
  bool outside_unit = false;
  for (const auto& elite : algo.archive().elites()) {
    for (float d : elite.descriptor) outside_unit = outside_unit || d < 0.0f || d > 1.0f;
  }
  CHECK(outside_unit);
}
