// Where an iteration's time goes (IterationStats::phases): PhaseTimer adds its scope's wall
// time; each alias's step reports time in the phases its parts have and none in those it
// lacks; the phases timed on the loop's thread are disjoint, so they sum to no more than
// the step's own wall time; ask/tell users get no evaluation time.
#include <doctest/doctest.h>

#include <chrono>
#include <cstddef>
#include <string>
#include <thread>
#include <vector>

#include <miqd/algorithm/phase_times.hpp>

#include "algorithm/evaluate_by_hand.hpp"
#include "algorithm/toy_algorithms.hpp"

namespace {

using namespace miqd;
using algorithm::Phase;
using algorithm::PhaseTimes;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// One step's phases, and its wall time measured around it.
struct TimedStep {
  PhaseTimes phases;
  double wall = 0;
};
template <class Algo>
TimedStep timed_step(Algo& algo) {
  const auto t0 = Clock::now();
  const auto stats = algo.step();
  return {stats.phases, since(t0)};
}

// Every phase in `present` took time, every other took none; the phases timed on the
// loop's thread (all but `intrinsic`, which is timed in its task beside the critic) sum to
// at most the step's wall time.
void check_phases(const PhaseTimes& t, double wall, const std::vector<Phase>& present) {
  double sum = 0;
  for (std::size_t i = 0; i < algorithm::num_phases; ++i) {
    const auto p = static_cast<Phase>(i);
    const std::string name(algorithm::phase_names[i]);
    bool expected = false;
    for (const Phase q : present) expected = expected || q == p;
    CAPTURE(name);
    if (expected) {
      CHECK(t[p] > 0.0);
    } else {
      CHECK(t[p] == 0.0);
    }
    if (p != Phase::intrinsic) sum += t[p];
  }
  CHECK(sum <= wall);
}

}  // namespace

TEST_CASE("PhaseTimer adds its scope's wall time, once, and nothing when stopped or null") {
  PhaseTimes t;
  const auto t0 = Clock::now();
  {
    algorithm::PhaseTimer timer(&t, Phase::critic);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double outer = since(t0);
  CHECK(t[Phase::critic] >= 0.020);
  CHECK(t[Phase::critic] <= outer);
  {
    algorithm::PhaseTimer timer(&t, Phase::critic);  // adds to what is there
    timer.stop();
    const double after_stop = t[Phase::critic];
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    CHECK(t[Phase::critic] == after_stop);
  }
  CHECK(t[Phase::critic] < 0.020 + outer);  // the sleep after stop() was not added
  CHECK(t[Phase::archive] == 0.0);
  { algorithm::PhaseTimer none(nullptr, Phase::archive); }
  double seconds = 0;
  { algorithm::PhaseTimer own(seconds); std::this_thread::sleep_for(std::chrono::milliseconds(5)); }
  CHECK(seconds >= 0.005);
  PhaseTimes sum = t;
  sum += t;
  CHECK(sum[Phase::critic] == 2 * t[Phase::critic]);
  CHECK(algorithm::phase_names[static_cast<std::size_t>(Phase::policy_gradient)] == "policy_gradient");
}

TEST_CASE("every alias's step reports time in the phases of its parts and none elsewhere") {
  SUBCASE("MAP-Elites (MA): evaluation, genetic offspring, archive") {
    auto algo = test::toy_map_elites(3);
    algo.initialise();
    const TimedStep t = timed_step(algo);
    check_phases(t.phases, t.wall, {Phase::evaluation, Phase::genetic, Phase::archive});
  }
  SUBCASE("PGA-ME (MA): the critic, the greedy actor, PG offspring, no intrinsic reward, no CEM") {
    auto algo = test::toy_pga_me(3);
    algo.initialise();
    const TimedStep t = timed_step(algo);
    check_phases(t.phases, t.wall,
                 {Phase::evaluation, Phase::sampling, Phase::targets, Phase::critic, Phase::actor,
                  Phase::policy_gradient, Phase::genetic, Phase::replay, Phase::archive});
  }
  SUBCASE("MIQD on 2 threads: MINE beside the critic, the team CEM, archive targets") {
    auto algo = test::toy_miqd_loop(3, 2);
    algo.initialise();
    const TimedStep step = timed_step(algo);
    const PhaseTimes& t = step.phases;
    // ArchiveTargets takes no actor steps, but the loop still asks it after every critic
    // step: that phase is timed and tiny.
    CHECK(t[Phase::actor] < 0.01 * t[Phase::critic]);
    PhaseTimes rest = t;
    rest[Phase::actor] = 0;
    check_phases(rest, step.wall,
                 {Phase::evaluation, Phase::sampling, Phase::targets, Phase::critic, Phase::intrinsic,
                  Phase::policy_gradient, Phase::genetic, Phase::cem, Phase::replay, Phase::archive});
  }
}

TEST_CASE("the initialisation times its evaluation and archive; ask/tell users get no evaluation time") {
  auto algo = test::toy_map_elites(5);
  const auto init = algo.initialise();
  CHECK(init.phases[Phase::evaluation] > 0.0);
  CHECK(init.phases[Phase::archive] > 0.0);
  CHECK(init.phases[Phase::genetic] == 0.0);

  const auto& request = algo.ask();
  const auto told = algo.tell(test::evaluate_by_hand(algo, request));
  CHECK(told.phases[Phase::evaluation] == 0.0);
  CHECK(told.phases[Phase::genetic] > 0.0);
  CHECK(told.phases[Phase::archive] > 0.0);
}
