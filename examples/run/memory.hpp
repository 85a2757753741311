// miqd-run's memory check before any work: what the archive, the replay buffers and the
// teams and episodes in flight will take, so that a run too big for the machine is refused
// at once, naming the flag that sizes the largest part, instead of failing with
// std::bad_alloc hours later (a replay buffer grows as transitions arrive).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <miqd/algorithm/detail/buffer_layout.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/rl/replay_buffer.hpp>

namespace run {

namespace detail {

// a * b * c, saturating: a product of flag values must not wrap to a small number.
inline std::uint64_t product(std::initializer_list<std::uint64_t> factors) {
  for (const std::uint64_t f : factors)
    if (f == 0) return 0;
  std::uint64_t r = 1;
  for (const std::uint64_t f : factors) {
    if (f != 0 && r > UINT64_MAX / f) return UINT64_MAX;
    r *= f;
  }
  return r;
}

inline std::uint64_t plus(std::uint64_t a, std::uint64_t b) { return a > UINT64_MAX - b ? UINT64_MAX : a + b; }

}  // namespace detail

/// The configuration values and sizes the estimate needs.
struct MemoryInputs {
  std::uint64_t cells = 0;                 ///< archive capacity (--archive; see archive_cells())
  bool cvt = false;                        ///< a CVT archive also keeps its centroids
  std::size_t descriptor_size = 0;         ///< floats per descriptor
  std::size_t solution_size = 0;           ///< floats per solution: a whole team's parameters
  std::size_t batch = 0;                   ///< --batch
  std::size_t init_teams = 0;              ///< --init-teams
  std::size_t episode_length = 0;          ///< --episode-length
  std::size_t replay_buffers = 0;          ///< one per gradient emitter; 0 for MAP-Elites
  std::size_t replay_capacity = 0;         ///< transitions each buffer holds when full
  std::size_t scalars_per_transition = 0;  ///< rl::ReplayBufferLayout::scalars_per_transition()
};

/// One part of the estimate.
struct MemoryPart {
  std::string what;    ///< "archive", "replay buffers", ...
  std::string flags;   ///< the flags that size it, as the user would change them
  std::uint64_t bytes = 0;
};

/// The estimate, part by part.
struct MemoryEstimate {
  std::vector<MemoryPart> parts;

  [[nodiscard]] std::uint64_t total() const {
    std::uint64_t t = 0;
    for (const auto& p : parts) t = detail::plus(t, p.bytes);
    return t;
  }
};

/**
 * Bytes each part will take at its largest. Archive: per cell, BasicArchive's arrays (a
 * double fitness; descriptor and its normalised copy, 2 x descriptor floats; the solution;
 * the 1-byte mask, two 4-byte and two 8-byte indices), plus a CVT's centroids in two
 * layouts. Replay buffers: full capacity (they grow up to it). Teams: parents and offspring
 * of the larger of a batch and the initial teams. Episodes: the transitions of those teams,
 * recorded step by step. The archive and the replay buffers count twice: a resumed run
 * holds the checkpoint's saved copy of both while it loads them (writing a checkpoint
 * holds none: the loop's state is streamed into the file from its own storage).
 */
inline MemoryEstimate estimate_memory(const MemoryInputs& in) {
  using detail::product;
  const std::uint64_t per_cell =
      detail::plus(33, detail::plus(product({8, in.descriptor_size}), product({4, in.solution_size})));
  std::uint64_t archive = product({in.cells, per_cell});
  if (in.cvt) archive = detail::plus(archive, product({in.cells, in.descriptor_size, 8}));
  const std::uint64_t teams = std::max(in.batch, in.init_teams);
  MemoryEstimate e;
  e.parts.push_back({"archive", "--archive", product({archive, 2})});  // and its copy on a resume
  e.parts.push_back({"replay buffers", "--algo",
                     product({in.replay_buffers, in.replay_capacity, in.scalars_per_transition, 4, 2})});
  e.parts.push_back({"teams in flight", "--batch, --init-teams", product({teams, in.solution_size, 4, 2})});
  e.parts.push_back({"episode transitions", "--init-teams, --batch, --episode-length",
                     product({teams, in.episode_length, in.scalars_per_transition, 4})});

  return e;
}

/// Cells of an --archive shape (run::ArchiveShape's counts): the product of a grid's
/// counts, saturating, or a CVT's one count.
inline std::uint64_t archive_cells(const std::vector<std::size_t>& counts, bool cvt) {
  if (cvt) return counts.empty() ? 0 : counts[0];
  std::uint64_t cells = 1;
  for (const std::size_t n : counts) cells = detail::product({cells, n});
  return cells;
}

/// Replay buffers of miqd-run's algorithms: one for every gradient algorithm (QD-PG's
/// quality and diversity emitters share theirs: algorithm::ReplayBuffers), none for
/// MAP-Elites.
inline std::size_t replay_buffers_of(const std::string& algo) {
  return algo == "map-elites" ? 0 : 1;
}

/**
 * The inputs for a run of `algo` on `env`: the team's parameter count as the loop builds
 * it (one actor per agent with `actor_hidden` widths), and per transition the largest
 * layout any of the algorithms stores (a per-step descriptor and an episode descriptor of
 * the feature size: DCG-ME keeps both; the others, fewer).
 */
template <class Env>
MemoryInputs memory_inputs(const Env& env, const std::string& algo, std::uint64_t cells, bool cvt,
                           std::size_t batch, std::size_t init_teams, std::size_t episode_length,
                           const std::vector<std::size_t>& actor_hidden,
                           std::size_t replay_capacity = miqd::rl::ReplayBuffer<>::default_capacity) {
  std::vector<std::size_t> obs, act;
  for (std::size_t i = 0; i < env.num_agents(); ++i) {
    obs.push_back(env.observation_size(i));
    act.push_back(env.action_size(i));
  }
  auto layout = miqd::algorithm::detail::buffer_layout(env, env.feature_size());
  layout.episode_descriptor_size = env.feature_size();
  MemoryInputs in;
  in.cells = cells;
  in.cvt = cvt;
  in.descriptor_size = env.feature_size();
  in.solution_size = miqd::nn::TeamLayout::actors(obs, act, actor_hidden).num_parameters();
  in.batch = batch;
  in.init_teams = init_teams;
  in.episode_length = episode_length;
  in.replay_buffers = replay_buffers_of(algo);
  in.replay_capacity = replay_capacity;
  in.scalars_per_transition = layout.scalars_per_transition();
  return in;
}

/// MemAvailable, in bytes, from the text of /proc/meminfo; nothing when it is not there.
inline std::optional<std::uint64_t> parse_mem_available(const std::string& meminfo) {
  std::istringstream lines(meminfo);
  std::string line;
  while (std::getline(lines, line)) {
    unsigned long long kb = 0;
    if (std::sscanf(line.c_str(), "MemAvailable: %llu kB", &kb) == 1) return detail::product({kb, 1024});
  }
  return std::nullopt;
}

/// This machine's MemAvailable; nothing where /proc/meminfo cannot be read.
inline std::optional<std::uint64_t> mem_available(const std::string& path = "/proc/meminfo") {
  std::ifstream f(path);
  if (!f) return std::nullopt;
  std::ostringstream text;
  text << f.rdbuf();
  return parse_mem_available(text.str());
}

/// "1234567890 bytes (1.1 GiB)".
inline std::string bytes_text(std::uint64_t bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%llu bytes (%.1f GiB)", static_cast<unsigned long long>(bytes),
                static_cast<double>(bytes) / (1024.0 * 1024.0 * 1024.0));
  return buf;
}

/**
 * Why the run cannot start, or "" when it fits (or the available memory is unknown). The
 * message names the bytes of every part, the flags of the largest and MemAvailable.
 */
inline std::string memory_refusal(const MemoryEstimate& e, std::optional<std::uint64_t> available) {
  if (!available || e.total() <= *available) return {};
  const auto largest = std::max_element(e.parts.begin(), e.parts.end(),
                                        [](const MemoryPart& a, const MemoryPart& b) { return a.bytes < b.bytes; });
  std::string parts;
  for (const auto& p : e.parts) parts += (parts.empty() ? "" : "; ") + p.what + " (" + p.flags + ") " + bytes_text(p.bytes);
  return "this run needs about " + bytes_text(e.total()) + " and the machine has " + bytes_text(*available) +
         " available (MemAvailable): " + parts + ". The largest is the " + largest->what + ": make " +
         largest->flags + " smaller";
}

}  // namespace run
