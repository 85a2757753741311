// miqd-run: trains a QD-MARL algorithm on a task and writes what a researcher looks at.
//
//   miqd-run --task halfcheetah-2x3 --algo map-elites --iterations 60 --out runs/hc
//
// Output folder: config.json (as resolved), metrics.csv (one row per iteration),
// checkpoint.bin (+ checkpoint.bin.prev), archive/ (the archive as NumPy files), and, drawn
// by scripts/miqd_plot.py where matplotlib is installed, archive.png (Figure-4-style
// heatmap) and curves.png (QD-score, coverage, max fitness). `--resume` continues a killed run from its
// last checkpoint, exactly as if it had not stopped.
//
// The folder is locked for the run's life (miqd-run.lock) and proved writable before any
// work. Ctrl-C or SIGTERM finishes the current iteration, checkpoints and exits 130 / 143
// with the command that resumes; a second signal exits at once (the last checkpoint stays
// valid: every file is replaced atomically).
#include <chrono>
#include <csignal>
#include <new>
#include <stdexcept>
#include <system_error>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <miqd/env/coop_point.hpp>
#include <miqd/io/checkpoint.hpp>

#include <unistd.h>
#ifdef MIQD_HAS_MUJOCO
#include <miqd/env/mujoco/mamujoco.hpp>
#endif

#include "run/algorithms.hpp"
#include "run/archive_files.hpp"
#include "run/config.hpp"
#include "run/memory.hpp"
#include "run/folder.hpp"
#include "run/output.hpp"
#include "run/plots.hpp"
#include "run/progress.hpp"

namespace {

namespace fs = std::filesystem;
using run::Config;
using run::UsageError;

const std::vector<std::string>& kAlgorithms = run::algorithm_names();

// The first SIGINT/SIGTERM received, or 0. Only the handler writes it; the iteration loop
// reads it between iterations. The process-wide flag lives here, in the program, not in the
// library: a signal is the program's business.
volatile std::sig_atomic_t g_stop_signal = 0;

// What the program is doing, for the message when memory or threads run out there: the
// exception itself (std::bad_alloc) says nothing about which flag made it too big.
const char* g_doing = "starting";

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
  if (g_stop_signal != 0) ::_exit(128 + sig);
  g_stop_signal = sig;
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  (void)::sigaction(SIGINT, &sa, nullptr);
  (void)::sigaction(SIGTERM, &sa, nullptr);
}

/// The command line that continues this run: the same flags with --resume, never --force
/// (which would delete the checkpoint), quoted for a POSIX shell.
std::string resume_command(int argc, char** argv) {
  auto quoted = [](const std::string& a) {
    if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_=./:,+@%") ==
                          std::string::npos)
      return a;
    std::string q = "'";
    for (char ch : a) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    return q + "'";
  };
  std::string cmd = quoted(argv[0]);
  bool has_resume = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--force") continue;
    has_resume = has_resume || a == "--resume";
    cmd += " " + quoted(a);
  }
  return has_resume ? cmd : cmd + " --resume";
}
constexpr const char* kCheapTask = "coop-point";

std::vector<std::string> task_list() {
  std::vector<std::string> names;
#ifdef MIQD_HAS_MUJOCO
  for (auto n : miqd::env::mujoco::task_names()) names.emplace_back(n);
#endif
  names.emplace_back(kCheapTask);
  return names;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

void print_help() {
  std::printf(
      "usage: miqd-run [--flag value ...]\n\n"
      "Trains a quality-diversity multi-agent algorithm and writes config.json, metrics.csv,\n"
      "checkpoint.bin, archive/ (NumPy files), archive.png and curves.png into the output folder.\n\nflags:\n");
  for (const auto& [k, help] : run::keys()) std::printf("  --%-18s %s\n", k.c_str(), help.c_str());
  std::printf("  --%-18s %s\n", "config FILE", "JSON object with the keys above (flags win)");
  std::printf("  --%-18s %s\n", "resume", "continue the run in --out from its last checkpoint");
  std::printf("  --%-18s %s\n", "force",
              "start a new run in --out even though it holds run files: deletes them first");
  std::printf("  --%-18s %s\n", "list", "list tasks and algorithms");
  std::printf("  --%-18s %s\n", "help", "this text");
  std::printf("\nA fresh run refuses an --out that holds any run file unless --resume or --force\n"
              "is given (run files: %s).\n"
              "One miqd-run at a time may use a folder (lock: %s).\n"
              "Ctrl-C or SIGTERM: the current iteration finishes, a checkpoint is written and the\n"
              "program prints the command that resumes, then exits 130 (SIGINT) or 143 (SIGTERM);\n"
              "a second signal exits at once, leaving the last checkpoint.\n",
              joined(run::run_files()).c_str(), run::kLockFile);
}

Config parse(int argc, char** argv, bool& list, bool& help, bool& force) {
  Config c;
  std::vector<std::pair<std::string, std::string>> flags;
  std::string config_file;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + a + "' (flags start with --)");
    a = a.substr(2);
    if (a == "help") { help = true; continue; }
    if (a == "list") { list = true; continue; }
    if (a == "resume") { c.resume = true; continue; }
    if (a == "force") { force = true; continue; }
    std::string value;
    if (const auto eq = a.find('='); eq != std::string::npos) {
      value = a.substr(eq + 1);
      a = a.substr(0, eq);
    } else {
      if (i + 1 >= argc) throw UsageError("--" + a + " needs a value");
      value = argv[++i];
    }
    if (a == "config") config_file = value;
    else flags.emplace_back(a, value);
  }
  if (!config_file.empty()) run::load_file(c, config_file);
  for (const auto& [k, v] : flags) run::set(c, k, v);
  if (force && c.resume) throw UsageError("--force and --resume exclude each other (--force deletes the run --resume continues)");
  const auto tasks = task_list();
  if (std::find(tasks.begin(), tasks.end(), c.task) == tasks.end())
    throw UsageError("unknown task '" + c.task + "'; accepted: " + joined(tasks));
  if (std::find(kAlgorithms.begin(), kAlgorithms.end(), c.algo) == kAlgorithms.end())
    throw UsageError("unknown algorithm '" + c.algo + "'; accepted: " + joined(kAlgorithms));
  return c;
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

/// Fitness offset so that every elite adds positively to the QD-score: minus the lowest
/// return we expect. MaMuJoCo: per-step offsets as QDax uses for these robots (HalfCheetah
/// 9.231, Ant 3.24, Walker2d 1.413, Humanoid 0) times the episode length; the cheap task:
/// its exact lower bound, -(s + c) per coordinate and step.
double fitness_offset(const Config& c) {
  const double T = static_cast<double>(c.episode_length);
  if (c.task == kCheapTask) {
    const miqd::env::CoopPointParams p;
    return -(p.step_size + p.action_cost) * static_cast<double>(p.num_agents * p.dims_per_agent) * T;
  }
  if (c.task.rfind("halfcheetah", 0) == 0) return -9.231 * T;
  if (c.task.rfind("ant", 0) == 0) return -3.24 * T;
  if (c.task.rfind("walker2d", 0) == 0) return -1.413 * T;
  return 0.0;
}

template <class Algo>
int drive(Algo& algo, const Config& cfg, const std::vector<int>& /*picture_bins*/,
          const std::vector<std::string>& axis_names, const std::string& resume_with) {
  const fs::path out = cfg.out;
  const fs::path checkpoint_path = out / "checkpoint.bin";
  std::vector<run::Row> rows;
  double seconds_before = 0;

  // A run killed before its first checkpoint (written right after initialisation) left
  // nothing to continue from: --resume then starts it from the beginning.
  const bool resuming = cfg.resume && (run::exists_at(checkpoint_path) || run::exists_at(checkpoint_path.string() + ".prev"));
  if (cfg.resume && !resuming)
    std::fprintf(stderr, "miqd-run: '%s' holds no checkpoint yet; starting the run from the beginning\n", out.c_str());
  if (resuming) {
    auto latest = miqd::io::read_latest_checkpoint(checkpoint_path);
    if (!latest.fallback_reason.empty())
      std::fprintf(stderr, "miqd-run: %s; resuming from %s\n", latest.fallback_reason.c_str(),
                   latest.source.c_str());
    auto meta = latest.checkpoint.reader("run");
    const std::string saved = meta.get_string();
    if (saved != identity(cfg))
      throw UsageError("--resume: the checkpoint in '" + out.string() + "' belongs to a different run (" +
                       saved + ") than this one (" + identity(cfg) + ")");
    auto history = latest.checkpoint.reader("metrics");
    rows = run::get_rows(history);
    const auto& loop_bytes = latest.checkpoint.get("loop");
    std::istringstream state(std::string(loop_bytes.begin(), loop_bytes.end()));
    algo.load(state);
    rows.resize(std::min<std::size_t>(rows.size(), algo.iteration() + 1));
    if (!rows.empty()) seconds_before = rows.back().seconds;
    std::fprintf(stderr, "miqd-run: resumed at iteration %zu (%zu evaluations)\n", algo.iteration(),
                 algo.evaluations());
  } else {
    run::write_text_atomic(out / "config.json", run::to_json(cfg));
  }

  run::Plotter plotter(out);
  auto save_checkpoint = [&] {
    miqd::io::Checkpoint ck;
    miqd::io::BinaryWriter meta;
    meta.put_string(identity(cfg));
    ck.set("run", meta.take());
    miqd::io::BinaryWriter history;
    run::put_rows(history, rows);
    ck.set("metrics", history.take());
    std::ostringstream state;
    algo.save(state);
    const std::string s = state.str();
    ck.set("loop", std::vector<std::uint8_t>(s.begin(), s.end()));
    miqd::io::write_checkpoint(checkpoint_path, ck);
    run::write_archive_folder(out / "archive", algo.archive(), algo.layout(),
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
    rows.push_back(run::to_row(algo.initialise(), elapsed()));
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
    rows.push_back(run::to_row(algo.step(), elapsed()));
    metrics.append(rows.back());
    progress.update(algo.iteration() - first, fields());
    if (cfg.checkpoint_every && algo.iteration() % cfg.checkpoint_every == 0) save_checkpoint();
  }
  progress.finish(fields());
  save_checkpoint();
  const bool pictures = plotter.finish();
  if (const int sig = g_stop_signal; sig != 0 && algo.iteration() < cfg.iterations) {
    std::fprintf(stderr,
                 "miqd-run: stopped by %s after iteration %zu of %zu; checkpoint written to %s\n"
                 "continue with:\n  %s\n",
                 sig == SIGINT ? "SIGINT" : "SIGTERM", algo.iteration(), cfg.iterations,
                 checkpoint_path.c_str(), resume_with.c_str());
    return 128 + sig;
  }
  const auto m = algo.metrics();
  std::printf("done: %zu iterations, %zu evaluations, QD-score %.6g, coverage %.4f, max fitness %.6g\n",
              algo.iteration(), algo.evaluations(), m.qd_score, m.coverage, m.max_fitness);
  std::printf("wrote %s/{config.json,metrics.csv,checkpoint.bin,archive/%s}\n", out.c_str(),
              pictures ? ",archive.png,curves.png" : "");
  return 0;
}

template <class Env>
int run_task(const Config& cfg, Env env, const std::vector<std::string>& axis_names,
             const std::string& resume_with) {
  const std::size_t dims = env.feature_size();
  const auto shape = run::parse_archive(cfg.archive, dims);
  miqd::algorithm::LoopParams params;
  params.batch_size = cfg.batch;
  params.init_teams = cfg.init_teams;
  params.threads = cfg.threads;
  params.seed = cfg.seed;
  params.fitness_offset = fitness_offset(cfg);
  params.rollout.episode_length = cfg.episode_length;
  params.rollout.action_noise = cfg.params.loop.action_noise;
  params.actor_hidden = cfg.params.loop.actor_hidden;
  params.init_gain = cfg.params.loop.init_gain;

  // Refuse before allocating what the machine cannot hold, naming the flags that size it.
  const auto& em = cfg.params.emitters;
  const std::size_t capacity = cfg.algo == "dcg-me"                   ? em.dcg.buffer_capacity
                               : cfg.algo.rfind("miqd", 0) == 0       ? em.miqd.buffer_capacity
                                                                      : em.pg.buffer_capacity;
  const auto need = run::estimate_memory(run::memory_inputs(
      env, cfg.algo, run::archive_cells(shape.cells, shape.cvt), shape.cvt, cfg.batch, cfg.init_teams,
      cfg.episode_length, params.actor_hidden, capacity));
  if (const std::string why = run::memory_refusal(need, run::mem_available()); !why.empty()) {
    throw UsageError(why);
  }

  g_doing = "building the archive (--archive) and the algorithm (--batch, --threads)";
  return run::with_archive(shape, dims, cfg.seed, [&](auto archive, const std::vector<int>& bins) {
    return run::with_algorithm(cfg.algo, params, std::move(env), std::move(archive),
                               cfg.params.emitters,
                               [&](auto& algo) { return drive(algo, cfg, bins, axis_names, resume_with); });
  }, stderr);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    bool list = false, help = false, force = false;
    const Config cfg = parse(argc, argv, list, help, force);
    if (help) { print_help(); return 0; }
    if (list) {
      std::printf("tasks: %s\nalgorithms: %s\n", joined(task_list()).c_str(), joined(kAlgorithms).c_str());
      return 0;
    }
    // Before any work: the folder exists, is writable, is ours alone until we exit, and
    // holds nothing a fresh start would overwrite.
    const run::OutputFolder folder(cfg.out, cfg.resume ? run::FolderMode::resume
                                            : force    ? run::FolderMode::force
                                                       : run::FolderMode::fresh);
    install_stop_handlers();
    const std::string resume_with = resume_command(argc, argv);
    if (cfg.task == kCheapTask) {
      miqd::env::CoopPointParams p;
      p.episode_length = cfg.episode_length;
      return run_task(cfg, miqd::env::CoopPoint(p), {"mean x0", "mean x1"}, resume_with);
    }
#ifdef MIQD_HAS_MUJOCO
    g_doing = "building the task (--task)";
    miqd::env::mujoco::TaskOptions options;
    options.episode_length = cfg.episode_length;
    auto env = miqd::env::mujoco::make_task(cfg.task, options);
    std::vector<std::string> feet;
    for (std::size_t k = 0; k < env.feature_size(); ++k) feet.push_back("foot " + std::to_string(k) + " contact");
    return run_task(cfg, std::move(env), feet, resume_with);
#else
    throw UsageError("this build has no MuJoCo; only --task coop-point is available");
#endif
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
