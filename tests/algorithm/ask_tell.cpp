// QdLoop's ask/tell interface: a user who evaluates the asked teams themselves, with the
// request's streams and options, gets exactly the run step() gives; results that do not
// fit the request are refused with the team named, and lose nothing; a bundle's own
// evaluator is the one the loop runs.
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <miqd/env/rollout.hpp>
#include <miqd/nn/team.hpp>

#include "algorithm/evaluate_by_hand.hpp"
#include "algorithm/toy_algorithms.hpp"

namespace {

using namespace miqd;

using test::evaluate_by_hand;

template <class Make>
void check_ask_tell_equals_step(Make make) {
  auto by_step = make();
  auto by_hand = make();
  by_step.initialise();
  by_hand.tell(evaluate_by_hand(by_hand, by_hand.ask()));
  for (int i = 0; i < 3; ++i) {
    const auto a = by_step.step();
    const auto& request = by_hand.ask();
    CHECK(request.iteration == static_cast<std::size_t>(i + 1));
    const auto b = by_hand.tell(evaluate_by_hand(by_hand, request));
    CHECK(a.added == b.added);
    CHECK(a.improved == b.improved);
  }
  CHECK(by_hand.evaluations() == by_step.evaluations());
  CHECK(test::saved(by_hand) == test::saved(by_step));  // archive, counters, critics, buffers
}

// parallel::Evaluator that counts the batches it runs.
struct CountingEvaluator : parallel::Evaluator<env::CoopPoint> {
  CountingEvaluator(const env::CoopPoint& prototype, parallel::ThreadPool& pool)
      : parallel::Evaluator<env::CoopPoint>(prototype, pool) {}
  std::vector<env::EpisodeResult> evaluate_teams(const nn::TeamLayout& layout, const MatrixX<float>& batch,
                                                 const Rng& root, const env::RolloutOptions& options) {
    ++batches;
    teams += static_cast<std::size_t>(batch.cols());
    return parallel::Evaluator<env::CoopPoint>::evaluate_teams(layout, batch, root, options);
  }
  static inline std::size_t batches = 0;
  static inline std::size_t teams = 0;
};

using CountedParts = algorithm::WithEvaluator<algorithm::MapElitesParts<env::CoopPoint>, CountingEvaluator>;

}  // namespace

TEST_CASE("QdLoop ask/tell: results evaluated by hand give the run step() gives (MAP-Elites, PGA-ME, MIQD)") {
  check_ask_tell_equals_step([] { return test::toy_map_elites(11); });
  check_ask_tell_equals_step([] { return test::toy_pga_me(12); });
  check_ask_tell_equals_step([] { return test::toy_miqd_loop(13); });
}

TEST_CASE("QdLoop ask/tell: the first request is the initialisation's random teams, with transitions when emitters learn") {
  auto me = test::toy_map_elites(3);
  const auto& first = me.ask();
  CHECK(first.iteration == 0);
  CHECK(first.teams.cols() == 32);
  CHECK(first.teams.rows() == static_cast<Eigen::Index>(me.layout().num_parameters()));
  CHECK_FALSE(first.options.record_transitions);  // MAP-Elites learns from nothing but the archive
  auto pga = test::toy_pga_me(3);
  CHECK(pga.ask().options.record_transitions);    // the critic's replay buffer
}

TEST_CASE("QdLoop ask/tell: misuse and results that do not fit are refused, and nothing is lost") {
  auto algo = test::toy_pga_me(5);
  CHECK_THROWS_WITH_AS(algo.tell({}), doctest::Contains("no batch is pending"), Error);
  algo.initialise();
  const std::string before = test::saved(algo);
  const auto& request = algo.ask();
  CHECK(algo.pending());
  CHECK_THROWS_WITH_AS(algo.ask(), doctest::Contains("was asked and not told"), Error);
  std::ostringstream os;
  CHECK_THROWS_WITH_AS(algo.save(os), doctest::Contains("a checkpoint holds only completed iterations"), Error);
  CHECK_THROWS_WITH_AS(algo.step(), doctest::Contains("was asked and not told"), Error);

  auto results = evaluate_by_hand(algo, request);
  auto short_of_one = results;
  short_of_one.pop_back();
  CHECK_THROWS_WITH_AS(algo.tell(short_of_one), doctest::Contains("7 results for a batch of 8 teams"), DimensionError);
  auto wrong_descriptor = results;
  wrong_descriptor[3].descriptor.push_back(0.5f);
  CHECK_THROWS_WITH_AS(algo.tell(wrong_descriptor), doctest::Contains("team 3 of iteration 1: descriptor of size 3"),
                       DimensionError);
  auto infinite = results;
  infinite[5].fitness = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(algo.tell(infinite), doctest::Contains("team 5 of iteration 1: a valid result needs a finite fitness"),
                       ConfigError);
  auto no_transitions = results;
  no_transitions[2].transitions = env::Transitions{};
  CHECK_THROWS_WITH_AS(algo.tell(no_transitions), doctest::Contains("team 2 of iteration 1: the emitters learn from transitions"),
                       DimensionError);
  // An invalid episode needs none of these: it is counted and goes nowhere.
  auto one_invalid = results;
  one_invalid[4].valid = false;
  one_invalid[4].fitness = -std::numeric_limits<double>::infinity();
  one_invalid[4].descriptor.clear();
  one_invalid[4].transitions = env::Transitions{};

  // Every refusal left the batch pending and the archive untouched: the good results go in.
  CHECK(algo.pending());
  CHECK(algo.evaluations() == 32);
  const auto stats = algo.tell(one_invalid);
  CHECK(stats.invalid == 1);
  CHECK(stats.added + stats.improved + stats.rejected == 7);
  CHECK_FALSE(algo.pending());
  CHECK(test::saved(algo) != before);
  CHECK(algo.evaluations() == 40);
}

TEST_CASE("QdLoop: a bundle's evaluator_type runs every batch") {
  CountingEvaluator::batches = 0;
  CountingEvaluator::teams = 0;
  algorithm::QdLoop<CountedParts> counted(test::toy_loop(9), env::CoopPoint{}, test::toy_grid());
  auto plain = test::toy_map_elites(9);
  counted.initialise();
  plain.initialise();
  for (int i = 0; i < 2; ++i) {
    counted.step();
    plain.step();
  }
  CHECK(CountingEvaluator::batches == 3);
  CHECK(CountingEvaluator::teams == 32 + 2 * 8);
  CHECK(test::saved(counted) == test::saved(plain));
}
