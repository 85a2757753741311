// The generic loop's own duties: bookkeeping of invalid offspring, and a failed load that
// leaves the loop exactly as it was.
#include <doctest/doctest.h>

#include <miqd/algorithm/cem_emitter.hpp>
#include <miqd/algorithm/pg_emitter.hpp>
#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "algorithm/toy_algorithms.hpp"

namespace {

using miqd::env::CoopPoint;

// An emitter whose teams are all NaN: each of their episodes is invalid at the first step.
struct NanTeams {
  double fraction = 0;
  [[nodiscard]] double share() const { return fraction; }
  [[nodiscard]] bool needs_transitions() const { return false; }
  template <class Ctx>
  void prepare(Ctx&, miqd::Rng&) {}
  template <class Ctx>
  void emit(Ctx&, miqd::Rng&, miqd::MatrixX<float>& out, std::size_t first, std::size_t count) {
    out.middleCols(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(count))
        .setConstant(std::numeric_limits<float>::quiet_NaN());
  }
  template <class Ctx, class Batch, class Results>
  void observe(Ctx&, const Batch&, const Results&) {}
};

// Six NaN teams, the greedy actor of a PG emitter and one CEM sample per batch of 8.
struct WithInvalidParts {
  using environment_type = CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type =
      std::tuple<NanTeams, miqd::algorithm::PgEmitter<>, miqd::algorithm::CemEmitter>;
};

// Where each record of a saved state ends (the loop's counters, the archive, then every
// record each emitter writes: buffers, critics, networks, optimisers, ...), read from the
// frames themselves as miqd/io/record.hpp documents them: 8 magic, u16 name length n,
// name, u32 version, u64 payload length L, payload, u32 CRC-32.
std::vector<std::size_t> record_ends(const std::string& state) {
  auto le = [&](std::size_t at, int bytes) {
    std::uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(state[at + i]);
    return v;
  };
  std::vector<std::size_t> ends{0};
  while (ends.back() < state.size()) {
    const std::size_t at = ends.back();
    REQUIRE(state.compare(at, 8, "MIQDREC\n") == 0);
    const auto n = le(at + 8, 2);
    ends.push_back(at + 26 + n + le(at + 10 + n + 4, 8));
  }
  return ends;
}

// A state cut in the middle of each record in turn is refused, and the loop that refused
// it saves the very bytes it saved before (archive, counters and every emitter restored).
template <class Make>
void check_failed_loads_restore(Make make) {
  auto source = make(61);
  source.initialise();
  source.step();
  const std::string state = miqd::test::saved(source);
  const auto ends = record_ends(state);
  REQUIRE(ends.back() == state.size());
  REQUIRE(ends.size() >= 3);  // the counters and the archive, then the emitters' records
  auto target = make(62);
  target.initialise();
  target.step();
  target.step();
  const std::string before = miqd::test::saved(target);
  REQUIRE(before != state);
  for (std::size_t r = 0; r + 1 < ends.size(); ++r) {
    CAPTURE(r);
    const std::size_t cut = ends[r] + (ends[r + 1] - ends[r]) / 2;
    std::istringstream truncated(state.substr(0, cut));
    CHECK_THROWS_AS(target.load(truncated), miqd::FormatError);
    CHECK(miqd::test::saved(target) == before);
  }
  // The loop still works, and a whole state loads.
  target.step();
  std::istringstream whole(state);
  target.load(whole);
  CHECK(miqd::test::saved(target) == state);
}

}  // namespace

TEST_CASE("QdLoop: invalid offspring are counted, kept out of the archive, buffers and CEM") {
  CoopPoint::params_type task;
  task.terminate_outside = false;  // every valid episode lasts 50 steps
  auto pg = miqd::test::toy_pg();
  pg.share = 1.0 / 8;  // the greedy actor only
  miqd::algorithm::QdLoop<WithInvalidParts> algo(
      miqd::test::toy_loop(63), CoopPoint(task), miqd::test::toy_grid(),
      {NanTeams{0.75}, miqd::algorithm::PgEmitter<>(pg), miqd::algorithm::CemEmitter({.share = 1.0 / 8})});
  algo.initialise();
  const auto& buffer = std::get<1>(algo.emitters()).buffer();
  REQUIRE(buffer.size() == 32 * 50);
  for (int i = 1; i <= 3; ++i) {
    const auto s = algo.step();
    CHECK(s.invalid == 6);
    CHECK(s.added + s.improved + s.rejected == 2);
    // Per emitter: the NaN teams are all invalid, the greedy actor and CEM sample valid.
    REQUIRE(s.per_emitter.size() == 3);
    CHECK(s.per_emitter[0].offspring == 6);
    CHECK(s.per_emitter[0].invalid == 6);
    for (std::size_t e = 1; e < 3; ++e) {
      const auto& p = s.per_emitter[e];
      CHECK(p.offspring == 1);
      CHECK(p.invalid == 0);
      CHECK(p.added + p.improved + p.rejected == 1);
    }
    CHECK(s.evaluations == 32 + 8u * static_cast<std::size_t>(i));
    // Only the two valid episodes entered the replay buffer.
    CHECK(buffer.size() == (32 + 2u * static_cast<std::size_t>(i)) * 50);
    CHECK(std::isfinite(s.best_offspring));
  }
  for (auto c : algo.archive().occupied_cells()) {
    CHECK(std::isfinite(algo.archive().fitness(c)));
    for (float x : algo.archive().solution(c)) REQUIRE(std::isfinite(x));
  }
  // Three CEM refits from two valid teams each: with the NaN teams counted, the kept half
  // of 8 would hold NaN teams and the mean would be NaN.
  const auto* cem = std::get<2>(algo.emitters()).distribution();
  REQUIRE(cem != nullptr);
  CHECK(cem->generation() == 3);
  for (double m : cem->mean()) REQUIRE(std::isfinite(m));
  for (double v : cem->variance()) REQUIRE(std::isfinite(v));
}

TEST_CASE("QdLoop: the statistics account for every offspring, for every alias") {
  auto check = [](auto algo) {
    algo.initialise();
    for (int i = 0; i < 2; ++i) {
      const auto s = algo.step();
      CHECK(s.added + s.improved + s.rejected + s.invalid == algo.params().batch_size);
      std::size_t added = 0, improved = 0, rejected = 0, invalid = 0;
      for (std::size_t e = 0; e < s.per_emitter.size(); ++e) {
        const auto& p = s.per_emitter[e];
        CHECK(p.offspring == algo.emitter_counts()[e]);
        CHECK(p.added + p.improved + p.rejected + p.invalid == p.offspring);
        added += p.added;
        improved += p.improved;
        rejected += p.rejected;
        invalid += p.invalid;
      }
      CHECK(added == s.added);
      CHECK(improved == s.improved);
      CHECK(rejected == s.rejected);
      CHECK(invalid == s.invalid);
    }
  };
  check(miqd::test::toy_map_elites(64));
  check(miqd::test::toy_pga_me(64));
  check(miqd::test::toy_qd_pg_ma(64));
  check(miqd::test::toy_miqd_loop(64));
  check(miqd::test::toy_dcg_me(64));
}

TEST_CASE("QdLoop: every alias runs for every batch size from 1 to 17") {
  auto check = [](auto make) {
    for (std::size_t batch = 1; batch <= 17; ++batch) {
      CAPTURE(batch);
      auto algo = make(batch);
      std::size_t total = 0;
      for (auto n : algo.emitter_counts()) total += n;
      CHECK(total == batch);
      algo.initialise();
      const auto s = algo.step();
      CHECK(s.added + s.improved + s.rejected + s.invalid == batch);
      CHECK(algo.evaluations() == 32 + batch);
    }
  };
  auto loop = [](std::size_t batch) {
    auto p = miqd::test::toy_loop(65);
    p.batch_size = batch;
    return p;
  };
  using namespace miqd::algorithm;
  check([&](std::size_t b) {
    return miqd::test::ToyMe(loop(b), CoopPoint{}, miqd::test::toy_grid());
  });
  check([&](std::size_t b) {
    return miqd::test::ToyPga(loop(b), CoopPoint{}, miqd::test::toy_grid(),
                              pga_me_emitters(miqd::test::toy_pg()));
  });
  check([&](std::size_t b) {
    return miqd::test::ToyQdPg(loop(b), CoopPoint{}, miqd::test::toy_grid(),
                               qd_pg_emitters(miqd::test::toy_qd_pg(0.34), miqd::test::toy_qd_pg(0.33)));
  });
  check([&](std::size_t b) {
    return miqd::test::ToyMiqd(loop(b), CoopPoint{}, miqd::test::toy_grid(),
                               miqd_emitters(miqd::test::toy_miqd()));
  });
  check([&](std::size_t b) {
    return miqd::test::ToyDcg(loop(b), CoopPoint{}, miqd::test::toy_grid(),
                              dcg_me_emitters(miqd::test::toy_dcg()));
  });
}

TEST_CASE("QdLoop::load: a state cut inside any record leaves every alias as it was") {
  SUBCASE("MapElitesMA") {
    check_failed_loads_restore([](std::uint64_t s) { return miqd::test::toy_map_elites(s); });
  }
  SUBCASE("PgaMapElitesMA") {
    check_failed_loads_restore([](std::uint64_t s) { return miqd::test::toy_pga_me(s); });
  }
  SUBCASE("QdPgMA") {
    check_failed_loads_restore([](std::uint64_t s) { return miqd::test::toy_qd_pg_ma(s); });
  }
  SUBCASE("Miqd") {
    check_failed_loads_restore([](std::uint64_t s) { return miqd::test::toy_miqd_loop(s); });
  }
  SUBCASE("DcgMapElitesMA") {
    check_failed_loads_restore([](std::uint64_t s) { return miqd::test::toy_dcg_me(s); });
  }
}
