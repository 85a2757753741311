// miqd-run's up-front memory check (examples/run/memory.hpp): the estimate part by part,
// the refusal message, and MemAvailable read from /proc/meminfo's format.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>

#include <miqd/algorithm/map_elites.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/env/coop_point.hpp>

#include "../../examples/run/memory.hpp"

namespace {

run::MemoryInputs pga_me_halfcheetah() {
  run::MemoryInputs in;
  in.cells = 32 * 32;
  in.descriptor_size = 2;
  in.solution_size = 100;
  in.batch = 8;
  in.init_teams = 64;
  in.episode_length = 250;
  in.replay_buffers = 2;
  in.replay_capacity = 1'000'000;
  in.scalars_per_transition = 50;
  return in;
}

std::uint64_t part(const run::MemoryEstimate& e, const std::string& what) {
  for (const auto& p : e.parts)
    if (p.what == what) return p.bytes;
  FAIL("no part " << what);
  return 0;
}

}  // namespace

TEST_CASE("run memory: each part is its sizes multiplied out") {
  auto in = pga_me_halfcheetah();
  const auto e = run::estimate_memory(in);
  // Per cell: fitness 8, descriptor and its copy 2 x 2 x 4, solution 400, mask and indices 25;
  // the archive and the buffers twice: a resumed run holds the checkpoint's copy of both.
  CHECK(part(e, "archive") == 2 * 1024u * (8 + 16 + 400 + 25));
  CHECK(part(e, "replay buffers") == 2 * 2ull * 1'000'000 * 50 * 4);
  CHECK(part(e, "teams in flight") == 64u * 100 * 4 * 2);  // the larger of batch and init-teams
  CHECK(part(e, "episode transitions") == 64ull * 250 * 50 * 4);
  CHECK(e.total() == part(e, "archive") + part(e, "replay buffers") + part(e, "teams in flight") +
                         part(e, "episode transitions"));

  in.cvt = true;  // centroids, twice
  CHECK(part(run::estimate_memory(in), "archive") == 2 * (1024u * (8 + 16 + 400 + 25) + 1024u * 2 * 8));
  in.replay_buffers = 0;  // MAP-Elites trains no critic
  CHECK(part(run::estimate_memory(in), "replay buffers") == 0);
}

TEST_CASE("run memory: a run larger than MemAvailable is refused, naming the largest part's flag") {
  auto in = pga_me_halfcheetah();
  in.cells = 60000ull * 60000;  // --archive grid:60000x60000
  const auto e = run::estimate_memory(in);
  const std::string why = run::memory_refusal(e, std::uint64_t{4} << 30);
  CHECK(why.find("make --archive smaller") != std::string::npos);
  CHECK(why.find("4294967296 bytes (4.0 GiB) available (MemAvailable)") != std::string::npos);
  CHECK(why.find("archive (--archive) " + std::to_string(part(e, "archive")) + " bytes") != std::string::npos);
  CHECK(why.find("replay buffers (--algo) 800000000 bytes") != std::string::npos);

  CHECK(run::archive_cells({60000, 60000}, false) == in.cells);
  CHECK(run::archive_cells({4096}, true) == 4096);
  CHECK(run::archive_cells({1u << 20, 1u << 20, 1u << 20, 1u << 20}, false) == UINT64_MAX);  // 2^80

  // It fits, or nothing is known about the machine: no refusal.
  CHECK(run::memory_refusal(run::estimate_memory(pga_me_halfcheetah()), std::uint64_t{4} << 30).empty());
  CHECK(run::memory_refusal(e, std::nullopt).empty());

  // Products of huge flags saturate instead of wrapping to a small number that would fit.
  in.cells = std::uint64_t{1} << 40;
  in.solution_size = std::size_t{1} << 40;
  CHECK(run::estimate_memory(in).parts[0].bytes == UINT64_MAX);
  CHECK(run::estimate_memory(in).total() == UINT64_MAX);
  CHECK_FALSE(run::memory_refusal(run::estimate_memory(in), UINT64_MAX - 1).empty());
}

TEST_CASE("run memory: MemAvailable from /proc/meminfo's text") {
  CHECK(run::parse_mem_available("MemTotal:       16318412 kB\nMemFree:  1 kB\nMemAvailable:   12058644 kB\n") ==
        std::uint64_t{12058644} * 1024);
  CHECK_FALSE(run::parse_mem_available("MemTotal: 1 kB\n").has_value());
  // This machine's file, where there is one, has the line.
  if (std::ifstream("/proc/meminfo")) CHECK(run::mem_available().value_or(0) > 0);
}

TEST_CASE("run memory: the inputs for a task are the sizes the algorithm really allocates") {
  const miqd::env::CoopPoint env;
  miqd::algorithm::LoopParams params;
  params.actor_hidden = {8, 8};
  const miqd::algorithm::MapElitesMA<miqd::env::CoopPoint> algo(
      params, env, miqd::archive::Grid({.cells_per_dim = {5, 5}}, 1));
  const auto in = run::memory_inputs(env, "pga-me", 25, false, 8, 16, 50, params.actor_hidden, 1000);
  CHECK(in.solution_size == algo.archive().solution_size());
  CHECK(in.descriptor_size == algo.archive().descriptor_size());
  CHECK(in.replay_buffers == 1);
  CHECK(run::memory_inputs(env, "qd-pg", 25, false, 8, 16, 50, params.actor_hidden).replay_buffers == 1);  // shared by both emitters
  CHECK(run::memory_inputs(env, "map-elites", 25, false, 8, 16, 50, params.actor_hidden).replay_buffers == 0);
  // The buffer layout of the algorithm with the most per-step data, DCG-ME: the descriptor
  // twice more than a plain transition.
  auto plain = miqd::algorithm::detail::buffer_layout(env, 0);
  CHECK(in.scalars_per_transition == plain.scalars_per_transition() + 2 * env.feature_size());
}
