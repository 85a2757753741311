// The composition matrix of a downstream program: each gradient emitter composed from the
// library's parts (Conditioning x intrinsic reward x Target values x reward use) beside
// MAP-Elites' genetic half, a few iterations on CoopPoint. Each translation unit runs one
// row of the matrix; main.cpp runs them all.
#pragma once

#include <miqd/miqd.hpp>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

namespace consumer {

namespace alg = miqd::algorithm;
using Fragments = miqd::descriptor::FragmentDescriptor;
using Episodes = miqd::descriptor::EpisodeDescriptor;

// Small networks and budgets for a 50-step task, the loop's and the emitters' small presets.
inline alg::LoopParams loop_params(std::uint64_t seed) {
  alg::LoopParams p = alg::LoopParams::small();
  p.seed = seed;
  return p;
}

// MINE at the size of the small critic.
inline miqd::intrinsic::MineParams small_mine() { return alg::MiqdEmitterParams::small().mine; }

// Fragments over 11 steps of CoopPoint's 50.
inline Fragments fragments() { return Fragments({.half_window = 5}); }

template <class... Emitters>
struct Parts {
  using environment_type = miqd::env::CoopPoint;
  using archive_type = miqd::archive::Grid;
  using emitters_type = std::tuple<Emitters...>;
};

// Runs `emitter` beside a genetic emitter for three iterations: it must train its critic,
// write its offspring and keep every number finite.
template <class Emitter>
void run(const std::string& name, Emitter emitter, std::uint64_t seed) {
  alg::QdLoop<Parts<alg::GaEmitter, Emitter>> algo(loop_params(seed), miqd::env::CoopPoint{},
                                                   miqd::archive::Grid({.cells_per_dim = {8, 8}}),
                                                   {alg::GaEmitter({.share = 0.5}), std::move(emitter)});
  algo.initialise();
  alg::IterationStats s;
  for (int i = 0; i < 3; ++i) s = algo.step();
  const auto& e = std::get<1>(algo.emitters());
  const auto& stats = e.last_stats();
  if (stats.critic_steps == 0 || !std::isfinite(stats.critic_loss) || s.per_emitter.at(1).offspring == 0 ||
      !std::isfinite(s.metrics.qd_score)) {
    throw std::runtime_error(name + ": did not train or emit (critic steps " + std::to_string(stats.critic_steps) +
                             ", loss " + std::to_string(stats.critic_loss) + ")");
  }
  std::printf("  ok  %-96s loss %8.4g  elites %zu\n", name.c_str(), stats.critic_loss, algo.archive().size());
}

// Expects building the loop over `emitter` to throw miqd::ConfigError naming `fix`.
template <class Emitter>
void refused(const std::string& name, Emitter emitter, const std::string& fix) {
  try {
    alg::QdLoop<Parts<alg::GaEmitter, Emitter>> algo(loop_params(1), miqd::env::CoopPoint{},
                                                     miqd::archive::Grid({.cells_per_dim = {8, 8}}),
                                                     {alg::GaEmitter({.share = 0.5}), std::move(emitter)});
  } catch (const miqd::ConfigError& e) {
    if (std::string(e.what()).find(fix) == std::string::npos) {
      throw std::runtime_error(name + ": refused without naming the fix '" + fix + "': " + e.what());
    }
    std::printf("  no  %-96s refused at construction: ...%s...\n", name.c_str(), fix.c_str());
    return;
  }
  throw std::runtime_error(name + ": was not refused");
}

void plain_row();       // Unconditioned x rewards x ActorTargets; GA mutations; archives
void batch_row();       // BatchTarget x rewards x ArchiveTargets / ActorTargets
void batch_row_more();  // the rest of BatchTarget's row
void transition_row();  // TransitionTarget x rewards x ActorTargets
void matrix_table();    // every combination: composes, or refused at compile time
void mujoco_row();      // a MaMuJoCo task under MIQD's and DCG-ME's parts (when miqd has MuJoCo)

}  // namespace consumer
