// The miqd-run program: training a run into its folder, `evaluate`, `--list`, with the
// folder's lock, signals, checkpoints and resume (the program's behaviour is described at
// the top of miqd-run.cpp). Included by miqd-run.cpp, whose main() calls run_main(), and by
// the Python module (python/src/algorithms.cpp: miqd.run() and miqd.Algorithm), so that
// both run one program.
//
// Everything here has internal linkage: each program that includes it has its own copy of
// the process-wide signal state.
#pragma once

#include <array>
#include <chrono>
#include <csignal>
#include <new>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <miqd/env/task_facts.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/checkpoint.hpp>

#include <unistd.h>

#include "run/algorithms.hpp"
#include "run/archive_files.hpp"
#include "run/cli.hpp"
#include "run/config.hpp"
#include "run/evaluate.hpp"
#include "run/video.hpp"
#include "run/memory.hpp"
#include "run/folder.hpp"
#include "run/output.hpp"
#include "run/plots.hpp"
#include "run/progress.hpp"
#include "run/tasks.hpp"

namespace {

namespace fs = std::filesystem;
using run::Config;
using run::UsageError;

// The first SIGINT/SIGTERM received, or 0. Only the handler writes it; the iteration loop
// reads it between iterations. The process-wide flag lives here, in the program, not in the
// library: a signal is the program's business.
volatile std::sig_atomic_t g_stop_signal = 0;
// The pid of a running drawing of the pictures (run::Plotter), or 0: a second signal stops
// it before the process exits, so that it does not outlive the run.
volatile std::sig_atomic_t g_drawing_pid = 0;

// What the program is doing, for the message when memory or threads run out there: the
// exception itself (std::bad_alloc) says nothing about which flag made it too big.
const char* g_doing = "starting";

// The folder of the last training run started (its --out, or the new one it took).
std::string g_run_folder;

/// MemAvailable from /proc/meminfo, in words, or "unknown".
std::string memory_available() {
  std::FILE* f = std::fopen("/proc/meminfo", "r");
  if (f == nullptr) return "unknown";
  char line[256];
  std::string found = "unknown";
  unsigned long long kb = 0;
  while (std::fgets(line, sizeof line, f) != nullptr)
    if (std::sscanf(line, "MemAvailable: %llu kB", &kb) == 1) found = std::to_string(kb * 1024) + " bytes";
  (void)std::fclose(f);
  return found;
}

extern "C" void on_stop_signal(int sig) {
  // Async-signal-safe only: a second signal ends the process at once. Every file in the
  // folder is replaced by rename, so whatever is on disk is complete.
  if (g_stop_signal != 0) {
    if (const pid_t drawing = g_drawing_pid; drawing > 0) (void)::kill(-drawing, SIGKILL);
    ::_exit(128 + sig);
  }
  g_stop_signal = sig;
}

/// The stop handlers of a training run, installed for its life: the process's earlier
/// handlers (a Python interpreter's, for miqd.run()) come back when it ends.
class StopHandlers {
 public:
  StopHandlers() {
    g_stop_signal = 0;  // a program run before this one in the process may have been stopped
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    // mpirun forwards SIGUSR1 to every rank and goes on waiting for them, where its own
    // SIGTERM handling kills them a second later (docs/pages/cluster.md): SIGUSR1 stops a run
    // as SIGTERM does, in one process too.
    for (std::size_t k = 0; k < kSignals.size(); ++k) (void)::sigaction(kSignals[k], &sa, &previous_[k]);
  }
  ~StopHandlers() {
    for (std::size_t k = 0; k < kSignals.size(); ++k) (void)::sigaction(kSignals[k], &previous_[k], nullptr);
  }
  StopHandlers(const StopHandlers&) = delete;
  StopHandlers& operator=(const StopHandlers&) = delete;

 private:
  static constexpr std::array<int, 3> kSignals = {SIGINT, SIGTERM, SIGUSR1};
  std::array<struct sigaction, 3> previous_{};
};

/// The command line that continues this run, quoted for a POSIX shell: the folder's
/// config.json holds everything else.
std::string resume_command(const std::string& program, const std::string& out) {
  auto quoted = [](const std::string& a) {
    if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_=./:,+@%") ==
                          std::string::npos)
      return a;
    std::string q = "'";
    for (char ch : a) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    return q + "'";
  };
  return quoted(program) + " --out " + quoted(out) + " --resume";
}

/// The keys that must agree between a checkpoint and a resumed run.
std::string identity(const Config& c) {
  std::ostringstream o;
  o << c.task << '|' << c.algo << '|' << c.seed << '|' << c.batch << '|' << c.init_teams << '|'
    << c.episode_length << '|' << c.archive;
#ifdef MIQD_EXAMPLES_HAVE_JSON
  o << '|' << run::write_params(c.params).dump();  // the hyper-parameters too
#endif
  return o.str();
}

/// A checkpoint's identity with its parameters in the current spelling: a run written by a
/// build that spelled some keys differently (params.pg.matd3.batch_size, now
/// params.pg.batch_size) is the same run. An identity that does not parse is kept as is.
std::string same_spelling(const std::string& saved) {
#ifdef MIQD_EXAMPLES_HAVE_JSON
  // task|algo|seed|batch|init_teams|episode_length|archive|params (identity() below)
  std::size_t at = std::string::npos;
  for (int bar = 0; bar < 7; ++bar) {
    at = saved.find('|', at == std::string::npos ? 0 : at + 1);
    if (at == std::string::npos) return saved;
  }
  try {
    const auto params = nlohmann::json::parse(saved.substr(at + 1));
    return saved.substr(0, at + 1) + run::canonical_params(params).dump();
  } catch (const std::exception&) {
    return saved;
  }
#else
  return saved;
#endif
}

/// What a checkpoint holds besides the loop, which load_checkpoint() has loaded.
struct Loaded {
  std::vector<run::Row> rows;
  run::EliteOrigins origins;
};

/// Loads the latest checkpoint `file` (or its .prev) into `algo`, after checking that it
/// belongs to the run `cfg` describes; `who` ("--resume", "evaluate") starts the messages.
template <class Algo>
Loaded load_checkpoint_file(Algo& algo, const Config& cfg, const fs::path& file, const std::string& who) {
  auto latest = miqd::io::read_latest_checkpoint(file);
  if (!latest.fallback_reason.empty())
    std::fprintf(stderr, "miqd-run: %s; %s from %s\n", latest.fallback_reason.c_str(),
                 who == "--resume" ? "resuming" : "reading", latest.source.c_str());
  auto meta = latest.checkpoint.reader("run");
  const std::string saved = same_spelling(meta.get_string());
  if (saved != identity(cfg))
    throw UsageError(who + ": the checkpoint in '" + file.parent_path().string() + "' belongs to a different run (" + saved +
                     ") than this one (" + identity(cfg) + ")");
  Loaded loaded;
  auto history = latest.checkpoint.reader("metrics");
  loaded.rows = run::get_rows(history);
  miqd::io::ByteInput state(latest.checkpoint.get("loop"));  // read in place: no copy of the buffers
  algo.load(state);
  loaded.origins.read(latest.checkpoint, algo.archive());
  return loaded;
}

/// Loads the latest checkpoint of the run folder `out` (load_checkpoint_file).
template <class Algo>
Loaded load_checkpoint(Algo& algo, const Config& cfg, const fs::path& out, const std::string& who) {
  return load_checkpoint_file(algo, cfg, out / "checkpoint.bin", who);
}

/// Writes the checkpoint of the run `cfg` describes: its identity, the metrics rows, where
/// each elite came from and the loop's whole state.
template <class Algo>
void write_checkpoint(miqd::io::CheckpointWriter& writer, const Algo& algo, const Config& cfg,
                      const std::vector<run::Row>& rows, const run::EliteOrigins& origins) {
  miqd::io::Checkpoint ck;
  miqd::io::BinaryWriter meta;
  meta.put_string(identity(cfg));
  ck.set("run", meta.take());
  miqd::io::BinaryWriter history;
  run::put_rows(history, rows);
  ck.set("metrics", history.take());
  ck.set(run::EliteOrigins::kSection, origins.bytes());
  // The loop goes straight into the file: with replay buffers of hundreds of megabytes, a
  // copy in memory first would cost more than the write itself.
  const miqd::io::StreamedSection loop{"loop", [&](std::ostream& os) { algo.save(os); }};
  writer.write(ck, {&loop, 1});
}

template <class Algo>
int drive(Algo& algo, const Config& cfg, const std::vector<int>& /*picture_bins*/,
          const std::vector<std::string>& axis_names, const std::string& resume_with) {
  const fs::path out = cfg.out;
  const fs::path checkpoint_path = out / "checkpoint.bin";
  std::vector<run::Row> rows;
  run::EliteOrigins origins;
  double seconds_before = 0;

  // A run killed before its first checkpoint (written right after initialisation) left
  // nothing to continue from: --resume then starts it from the beginning.
  const bool resuming = cfg.resume && (run::exists_at(checkpoint_path) || run::exists_at(checkpoint_path.string() + ".prev"));
  if (cfg.resume && !resuming)
    std::fprintf(stderr, "miqd-run: '%s' holds no checkpoint yet; starting the run from the beginning\n", out.c_str());
  if (resuming) {
    auto loaded = load_checkpoint(algo, cfg, out, "--resume");
    rows = std::move(loaded.rows);
    origins = std::move(loaded.origins);
    rows.resize(std::min<std::size_t>(rows.size(), algo.iteration() + 1));
    // metrics.csv runs ahead of the checkpoint when the run was killed between two: say
    // which rows are dropped and computed again.
    if (const auto logged = run::last_logged_iteration(out / "metrics.csv"); logged && *logged > algo.iteration())
      std::fprintf(stderr,
                   "miqd-run: metrics.csv had rows to iteration %zu; the checkpoint is at %zu: rows %zu-%zu are "
                   "dropped and computed again\n",
                   *logged, algo.iteration(), algo.iteration() + 1, *logged);
    if (!rows.empty()) seconds_before = rows.back().seconds;
    std::fprintf(stderr, "miqd-run: resumed at iteration %zu (%zu evaluations)\n", algo.iteration(),
                 algo.evaluations());
  }
  if (resuming && algo.iteration() > cfg.iterations)
    throw UsageError("--resume --iterations " + std::to_string(cfg.iterations) + ": the run in '" + out.string() +
                     "' is already at iteration " + std::to_string(algo.iteration()) + "; give --iterations " +
                     std::to_string(algo.iteration()) + " or more to continue or extend it");
  // As resolved: on a resume with the iterations, threads and checkpoint interval it runs with.
  run::write_text_atomic(out / "config.json", run::to_json(cfg));

  run::Plotter plotter(out, run::parse_pictures(cfg.pictures), g_stop_signal, g_drawing_pid);
  miqd::io::CheckpointWriter checkpoints(checkpoint_path);
  std::optional<std::size_t> saved_at;  // the iteration of this session's last checkpoint
  auto save_checkpoint = [&] {
    saved_at = algo.iteration();
    write_checkpoint(checkpoints, algo, cfg, rows, origins);
    run::publish_archive(out, algo.archive(), algo.layout(),
                              {cfg.task, cfg.algo, cfg.seed, algo.iteration(), algo.evaluations(), axis_names});
    plotter.update();
  };
  run::MetricsCsv metrics(out / "metrics.csv", algo.emitter_counts().size());

  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  if (!resuming) {
    std::fprintf(stderr, "miqd-run: %s on %s, %zu random teams, then %zu iterations of %zu\n",
                 cfg.algo.c_str(), cfg.task.c_str(), cfg.init_teams, cfg.iterations, cfg.batch);
    g_doing = "initialising the archive with --init-teams random teams";
    // The step first, then the clock: as two arguments of one call their order would be
    // unspecified, and the row could carry the time before its step.
    const auto stats = algo.initialise();
    // Every emitter draws its parents from the archive: with none, say why there are none
    // rather than let the first iteration's "the archive is empty" speak.
    if (algo.archive().empty())
      throw miqd::Error(std::to_string(stats.invalid) + " of the " + std::to_string(cfg.init_teams) +
                        " initial teams were invalid (NaN or inf in their episodes: a policy's actions or the "
                        "physics), so the archive is empty and no iteration can start; check params.loop "
                        "(init_gain, action_noise), the task and --episode-length, or raise --init-teams");
    rows.push_back(run::to_row(stats, elapsed()));
    origins.observe(algo.archive(), 0);
    // From here on a kill at any moment leaves a checkpoint to resume from.
    save_checkpoint();
  }
  // A resume drops the rows logged after its checkpoint; every iteration adds its row.
  metrics.rewrite(rows);
  // The bar covers this session's iterations (so that its ETA is right after a resume).
  const std::size_t first = algo.iteration();
  miqd::io::ProgressOptions bar_options;
  bar_options.label = cfg.algo + " " + cfg.task;
  miqd::io::ProgressBar progress(cfg.iterations > first ? cfg.iterations - first : 0, stderr, bar_options);
  auto fields = [&] {
    const auto m = algo.metrics();
    return "it " + std::to_string(algo.iteration()) + "  " +
           miqd::io::progress_fields({{"qd", m.qd_score}, {"cov", m.coverage}, {"max", m.max_fitness}});
  };
  progress.update(0, fields());
  g_doing = "running iterations (--batch teams each, on --threads workers)";
  while (algo.iteration() < cfg.iterations && g_stop_signal == 0) {
    const auto stats = algo.step();
    rows.push_back(run::to_row(stats, elapsed()));
    run::add_learning(rows.back(), algo);
    origins.observe(algo.archive(), algo.iteration());
    metrics.append(rows.back());
    progress.update(algo.iteration() - first, fields());
    if (cfg.checkpoint_every && algo.iteration() % cfg.checkpoint_every == 0) save_checkpoint();
  }
  progress.finish(fields());
  if (saved_at != algo.iteration()) save_checkpoint();
  const bool pictures = plotter.finish();
  if (const int sig = g_stop_signal; sig != 0 && algo.iteration() < cfg.iterations) {
    std::fprintf(stderr,
                 "miqd-run: stopped by %s after iteration %zu of %zu; checkpoint written to %s\n"
                 "continue with:\n  %s\n",
                 sig == SIGINT ? "SIGINT" : sig == SIGUSR1 ? "SIGUSR1" : "SIGTERM", algo.iteration(), cfg.iterations,
                 checkpoint_path.c_str(), resume_with.c_str());
    return 128 + sig;
  }
  const auto m = algo.metrics();
  std::printf("done: %zu iterations, %zu evaluations, QD-score %.6g, coverage %.4f, max fitness %.6g\n",
              algo.iteration(), algo.evaluations(), m.qd_score, m.coverage, m.max_fitness);
  std::printf("wrote %s/{config.json,metrics.csv,checkpoint.bin,archive/%s}\n", out.c_str(),
              pictures ? ",archive.png,curves.png" : "");
#ifdef MIQD_HAS_RENDER
  if (cfg.task != run::kCheapTask) {
    // How to watch what the archive holds (docs/pages/rendering.md), with the program and
    // the folder quoted as in the resume command ("PROGRAM --out OUT --resume").
    const std::string base = resume_with.substr(0, resume_with.rfind(" --resume"));
    const std::size_t cut = base.find(" --out ");
    const std::string program = base.substr(0, cut), folder = base.substr(cut + 7);
    const std::string report = (fs::path(MIQD_PLOT_SCRIPT).parent_path() / "miqd_report.py").string();
    std::printf("watch it: %s evaluate --out %s --best --video best.mp4\n"
                "          %s gallery --out %s --video gallery.mp4\n"
                "          %s %s --out report/\n",
                program.c_str(), folder.c_str(), program.c_str(), folder.c_str(), report.c_str(), folder.c_str());
  }
#endif
  return 0;
}

/// The loop's parameters of the run `cfg` describes.
inline miqd::algorithm::LoopParams loop_params(const Config& cfg) {
  miqd::algorithm::LoopParams params;
  params.batch_size = cfg.batch;
  params.init_teams = cfg.init_teams;
  params.threads = cfg.threads;
  params.seed = cfg.seed;
  params.rollout.episode_length = cfg.episode_length;
  params.rollout.action_noise = cfg.params.loop.action_noise;
  params.actor_hidden = cfg.params.loop.actor_hidden;
  params.init_gain = cfg.params.loop.init_gain;
  return params;
}

/// Refuses, naming the flags that size it, a run the machine's memory cannot hold, before
/// anything of it is allocated.
template <class Env>
void refuse_too_big(const Config& cfg, const Env& env, const run::ArchiveShape& shape) {
  const auto& em = cfg.params.emitters;
  const std::size_t capacity = cfg.algo == "dcg-me"                   ? em.dcg.buffer_capacity
                               : cfg.algo == "dcrl-me"                ? em.dcrl.buffer_capacity
                               : cfg.algo.rfind("miqd", 0) == 0       ? em.miqd.buffer_capacity
                                                                      : em.pg.buffer_capacity;
  const auto need = run::estimate_memory(run::memory_inputs(
      env, cfg.algo, run::archive_cells(shape.cells, shape.cvt), shape.cvt, cfg.batch, cfg.init_teams,
      cfg.episode_length, cfg.params.loop.actor_hidden, capacity));
  if (const std::string why = run::memory_refusal(need, run::mem_available()); !why.empty()) {
    throw UsageError(why);
  }
}

/**
 * Builds the algorithm `cfg` describes over `env` and an archive of `shape` and returns
 * `use(algo, picture_bins)`; refuses first a run the machine's memory cannot hold.
 */
template <class Env, class Use>
int with_run_algorithm(const Config& cfg, Env env, const run::ArchiveShape& shape, Use&& use) {
  const std::size_t dims = env.feature_size();
  refuse_too_big(cfg, env, shape);
  g_doing = "building the archive (--archive) and the algorithm (--batch, --threads)";
  return run::with_archive(shape, dims, cfg.seed, [&](auto archive, const std::vector<int>& bins) {
    return run::with_algorithm(cfg.algo, loop_params(cfg), std::move(env), std::move(archive), cfg.params.emitters,
                               [&](auto& algo) { return use(algo, bins); });
  }, stderr);
}

/// Trains the run `cfg` describes; `program` is argv[0], for the command that resumes.
int train(Config cfg, bool out_given, bool force, const std::string& program) {
  g_doing = "building the task (--task)";
  return run::with_task(cfg.task, cfg.episode_length, [&](auto env, const std::vector<std::string>& axis_names) {
    // A bad --archive is refused before a folder is made for the run.
    const auto shape = run::parse_archive(cfg.archive, env.feature_size());
    if (!out_given) {
      cfg.out = run::claim_run_folder(cfg);
      std::fprintf(stderr, "miqd-run: writing the run to %s\n", cfg.out.c_str());
    }
    g_run_folder = cfg.out;
    // Before any work: the folder exists, is writable, is ours alone until we exit, and
    // holds nothing a fresh start would overwrite.
    const run::OutputFolder folder(cfg.out, cfg.resume ? run::FolderMode::resume
                                            : force    ? run::FolderMode::force
                                                       : run::FolderMode::fresh);
    // config.json before any work (building a CVT archive can take minutes): a run killed
    // before its first checkpoint is resumed with its own settings, never with defaults. A
    // resume rewrites it once its checkpoint is checked (drive()).
    if (!cfg.resume) run::write_text_atomic(fs::path(cfg.out) / "config.json", run::to_json(cfg));
    const StopHandlers stop_handlers;
    const std::string resume_with = resume_command(program, cfg.out);
    return with_run_algorithm(cfg, std::move(env), shape, [&](auto& algo, const std::vector<int>& bins) {
      return drive(algo, cfg, bins, axis_names, resume_with);
    });
  });
}

/// One elite of a run folder replayed: the elite, the stream it was replayed with, the episode.
struct Replayed {
  run::Elite elite;
  run::ReplayStream stream{miqd::Rng(0), {}, {}};
  miqd::env::EpisodeResult episode;
};

/// Replays the elite `request` names in the run folder `request.out` (`miqd-run evaluate`,
/// and Run.evaluate() in Python).
/// The config of the run folder `out`, which `command` ("evaluate", "gallery") reads: refuses
/// a folder that is not a run folder or holds no checkpoint yet.
inline Config read_run_folder(const fs::path& out, const std::string& command) {
  const std::string where = command + ": --out '" + out.string() + "'";
  std::error_code ec;
  if (!fs::is_directory(out, ec)) throw UsageError(where + ": no such folder");
  if (!run::exists_at(out / "config.json")) throw UsageError(where + " holds no config.json (not a run folder)");
  if (!run::exists_at(out / "checkpoint.bin") && !run::exists_at(out / "checkpoint.bin.prev"))
    throw UsageError(where + " holds no checkpoint yet (checkpoint.bin is written once the random teams are evaluated)");
  Config cfg;
  run::load_file(cfg, (out / "config.json").string());
  cfg.threads = 1;  // a replay is one episode at a time
  return cfg;
}

inline Replayed replay(const run::EvaluateRequest& request) {
  const fs::path out = request.out;
  Config cfg = read_run_folder(out, "evaluate");
  g_doing = "building the task of the run";
  Replayed replayed;
  run::with_task(cfg.task, cfg.episode_length, [&](auto env, const std::vector<std::string>&) {
    using Env = decltype(env);
    const auto shape = run::parse_archive(cfg.archive, env.feature_size());
    with_run_algorithm(cfg, env, shape, [&](auto& algo, const std::vector<int>&) {
      const auto loaded = load_checkpoint(algo, cfg, out, "evaluate");
      replayed.elite = run::copy_elite(algo, run::pick_cell(algo.archive(), request.cell), loaded.origins);
      return 0;
    });
    g_doing = "replaying the elite";
    replayed.stream = request.seed ? run::ReplayStream{miqd::Rng(*request.seed), {}, {}}
                                   : run::find_run_stream(env, replayed.elite);
    const std::size_t length = request.episode_length.value_or(cfg.episode_length);
    Env replay_env = length == cfg.episode_length ? env : run::make_env(std::type_identity<Env>{}, cfg.task, length);
    if (request.video.empty()) {
      replayed.episode = run::replay_episode(std::move(replay_env), replayed.elite, replayed.stream, length);
      return 0;
    }
#ifdef MIQD_HAS_RENDER
    if constexpr (std::is_same_v<Env, miqd::env::mujoco::MaMuJoCo>) {
      g_doing = "filming the elite";
      replayed.episode = run::film_episode(std::move(replay_env), replayed.elite, replayed.stream, length, request);
      return 0;
    }
    throw UsageError("evaluate: --video films MaMuJoCo tasks; the run's task " + cfg.task + " has no picture");
#else
    throw UsageError("evaluate: --video: this miqd-run was built without the renderer (miqd::render needs Debian's "
                     "libegl-dev and libosmesa6-dev when it is configured)");
#endif
  });
  return replayed;
}

/// `miqd-run evaluate`: replays one elite of the run folder `request.out` as CSV on stdout.
int evaluate(const run::EvaluateRequest& request) {
  const Replayed r = replay(request);
  if (r.stream.iteration)
    std::fprintf(stderr, "miqd-run: cell %zu's elite was evaluated in iteration %llu as offspring %llu; replaying it\n",
                 r.elite.cell, static_cast<unsigned long long>(*r.stream.iteration),
                 static_cast<unsigned long long>(*r.stream.batch_index));
  run::print_replay(r.elite, r.stream, r.episode, stdout);
  return 0;
}

/// `miqd-run gallery`: request.cells elites of the run folder request.out spread over the
/// descriptor space, filmed side by side into request.video (run/video.hpp).
inline int gallery(const run::EvaluateRequest& request) {
  const fs::path out = request.out;
  Config cfg = read_run_folder(out, "gallery");
  g_doing = "building the task of the run";
  return run::with_task(cfg.task, cfg.episode_length, [&](auto env, const std::vector<std::string>&) -> int {
    using Env = decltype(env);
#ifdef MIQD_HAS_RENDER
    if constexpr (std::is_same_v<Env, miqd::env::mujoco::MaMuJoCo>) {
      std::vector<run::Elite> elites;
      const auto shape = run::parse_archive(cfg.archive, env.feature_size());
      with_run_algorithm(cfg, env, shape, [&](auto& algo, const std::vector<int>&) {
        const auto loaded = load_checkpoint(algo, cfg, out, "gallery");
        const auto box = miqd::env::descriptor_box(env);
        for (const std::size_t c : run::spread_cells(algo.archive(), request.cells, box.lower, box.upper))
          elites.push_back(run::copy_elite(algo, c, loaded.origins));
        return 0;
      });
      g_doing = "filming the gallery";
      run::film_gallery(env, elites, request);
      return 0;
    }
    throw UsageError("gallery: films MaMuJoCo tasks; the run's task " + cfg.task + " has no picture");
#else
    (void)sizeof(Env);
    throw UsageError("gallery: this miqd-run was built without the renderer (miqd::render needs Debian's libegl-dev "
                     "and libosmesa6-dev when it is configured)");
#endif
  });
}

/// The program on one process, or on rank 0 of miqd-run-mpi.
int run_main(int argc, char** argv) {
  try {
    const run::CommandLine cl = run::parse_command_line(argc, argv, run::task_names());
    switch (cl.command) {
      case run::CommandLine::Command::done: return 0;
      case run::CommandLine::Command::list: run::print_list(stdout); return 0;
      case run::CommandLine::Command::evaluate: return evaluate(cl.evaluate);
      case run::CommandLine::Command::gallery: return gallery(cl.gallery);
      case run::CommandLine::Command::train: break;
    }
    return train(cl.config, cl.out_given, cl.force, argv[0]);
  } catch (const run::FolderError& e) {
    std::fprintf(stderr, "miqd-run: %s\n", e.what());
    return 1;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "miqd-run: %s\n(try --help)\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "miqd-run: out of memory while %s; the machine has %s available (MemAvailable); "
                 "choose smaller values for those flags\n",
                 g_doing, memory_available().c_str());
    return 1;
  } catch (const std::length_error& e) {
    std::fprintf(stderr, "miqd-run: a size too large to allocate while %s (%s)\n", g_doing, e.what());
    return 1;
  } catch (const std::system_error& e) {
    std::fprintf(stderr, "miqd-run: error while %s: %s\n", g_doing, e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "miqd-run: error: %s\n", e.what());
    return 1;
  }
}

#ifdef MIQD_RUN_MPI
/// Every rank of miqd-run-mpi but 0: evaluates its share of each batch of the run rank 0
/// trains, until rank 0's loop is gone. It parses the same command line quietly (rank 0
/// reports what is wrong with it) and serves only a training run.
int serve_rank(int argc, char** argv, int rank) {
  if (std::freopen("/dev/null", "w", stdout) == nullptr) return 1;
  std::optional<run::CommandLine> cl;
  try {
    cl = run::parse_command_line(argc, argv, run::task_names());
  } catch (const std::exception&) {
    return 2;
  }
  if (cl->command != run::CommandLine::Command::train) return 0;
  // A SIGINT or SIGTERM for the job (mpirun forwards them to every rank; a batch system
  // signals every process) is rank 0's to act on: it finishes the iteration, checkpoints
  // and then releases this rank. Dying here instead would end the job before that.
  (void)std::signal(SIGINT, SIG_IGN);
  (void)std::signal(SIGTERM, SIG_IGN);
  (void)std::signal(SIGUSR1, SIG_IGN);
  try {
    return run::with_task(cl->config.task, cl->config.episode_length, [&](auto env, const std::vector<std::string>&) {
      miqd::parallel::MpiEvaluator<decltype(env)>::serve(env, cl->config.threads);
      return 0;
    });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "miqd-run (rank %d): error: %s\n", rank, e.what());
    return 1;
  }
}
#endif

}  // namespace
