// miqd-run's command line, parsed by CLI11: the training flags (one per config key, plus
// --config, --resume, --force, --list, --help, --version) and the `evaluate` subcommand.
// CLI11 only splits argv; every value is checked by run::set() as a config file's is, so
// that a flag and a key are refused with the same words. Precedence: defaults < --config
// file < flags; with --resume, the run folder's config.json comes first.
#pragma once

#include <algorithm>
#include <cstdio>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <miqd/version.hpp>

#include "config.hpp"
#include "folder.hpp"
#include "usage_error.hpp"

#ifndef MIQD_GIT_COMMIT
#define MIQD_GIT_COMMIT "unknown"
#endif

namespace run {

/// What `miqd-run evaluate` was asked for.
struct EvaluateRequest {
  std::string out;                             ///< the run folder
  std::optional<std::size_t> cell;             ///< the cell to replay; none: the best elite
  std::optional<std::size_t> episode_length;   ///< none: the run's
  std::optional<std::uint64_t> seed;           ///< none: the stream the run evaluated the elite with
  std::string video;                           ///< a video of the replay (.mp4, or .gif); empty: none
  std::size_t width = 480, height = 480;       ///< the video's frame size
  std::size_t every = 1;                       ///< steps per frame
  double fps = 0.0;                            ///< frames per second; 0: real time, 1 / (dt * every)
  std::size_t cells = 9;                       ///< gallery: how many elites
};

/// What the command line asks for.
struct CommandLine {
  enum class Command { train, evaluate, gallery, list, done };  ///< done: help or version was printed
  Command command = Command::train;
  Config config;              ///< train: the run, as resolved
  bool out_given = false;     ///< train: --out (or the config file's "out") was given
  bool force = false;         ///< train: --force
  EvaluateRequest evaluate;   ///< evaluate: its flags
  EvaluateRequest gallery;    ///< gallery: its flags (out, cells and the video's)
};

/// Levenshtein distance between two strings (insertions, deletions, substitutions).
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// The candidate nearest `word` by edit distance, or "" when none is near enough to be a
/// likely typo (more than half the candidate's length away).
inline std::string nearest(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = 0;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d * 2 > std::max<std::size_t>(c.size(), 2)) continue;
    if (best.empty() || d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

namespace detail {

/// The long flag names of `app`'s options, with their dashes ("--seed").
inline std::vector<std::string> flag_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options())
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  return names;
}

/// Refuses what CLI11 left over: an unknown flag (with the nearest accepted one) or a word
/// that is no flag's value.
inline void refuse_extras(const std::vector<std::string>& extras, const std::vector<std::string>& flags,
                          const std::vector<std::string>& commands) {
  if (extras.empty()) return;
  const std::string& a = extras.front();
  if (a.size() > 1 && a[0] == '-') {
    const std::string name = a.substr(0, a.find('='));
    // "-seed" and "seed" are near "--seed": compare without the dashes.
    std::vector<std::string> bare;
    for (const auto& f : flags) bare.push_back(f.substr(2));
    const std::string guess = nearest(name.substr(std::min(name.find_first_not_of('-'), name.size())), bare);
    std::string accepted;
    for (const auto& f : flags) accepted += (accepted.empty() ? "" : ", ") + f;
    throw UsageError("unknown flag '" + name + "'" + (guess.empty() ? "" : "; did you mean --" + guess + "?") +
                     " (accepted: " + accepted + ")");
  }
  const std::string guess = nearest(a, commands);
  throw UsageError("unexpected argument '" + a + "' (flags start with --" +
                   (guess.empty() ? std::string() : "; did you mean the subcommand '" + guess + "'?") + ")");
}

/// The top-level keys of the config file `path` (already read by load_file()).
inline std::vector<std::string> file_keys([[maybe_unused]] const std::string& path) {
  std::vector<std::string> keys;
#ifdef MIQD_EXAMPLES_HAVE_JSON
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
#endif
  return keys;
}

/// The keys that make a run what it is: a resumed run keeps them (identity() in miqd-run
/// checks the checkpoint against them too).
inline const std::vector<std::string>& identity_keys() {
  static const std::vector<std::string> k = {"task", "algo", "seed", "batch", "init-teams", "episode-length",
                                             "archive"};
  return k;
}

// Whether `out` holds nothing but what a starting run writes before its config.json: its
// lock and config.json's temporary file (or nothing).
inline bool holds_only_start_files(const std::string& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (fs::directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name != "miqd-run.lock" && name != "config.json.tmp") return false;
  }
  return !ec;
}

/// The video flags of `evaluate` and `gallery` as given (parsed by parse_video_flags).
struct VideoFlags {
  std::string gif, size, every, fps;
};

/// Adds --video, --gif, --size, --every and --fps to `cmd`, --video into request.video.
inline void add_video_flags(CLI::App& cmd, VideoFlags& flags, EvaluateRequest& request, const std::string& video_help,
                            const std::string& default_size) {
  CLI::Option* video = cmd.add_option("--video", request.video, video_help)->type_name("FILE");
  cmd.add_option("--gif", flags.gif, "as --video, into a GIF")->type_name("FILE")->excludes(video);
  cmd.add_option("--size", flags.size, "the video's frame size [default: " + default_size + "]")->type_name("WxH");
  cmd.add_option("--every", flags.every, "render every N-th step [default: 1]")->type_name("N");
  cmd.add_option("--fps", flags.fps, "frames per second [default: real time, 1 / (dt x N)]")->type_name("F");
}

/// Checks the video flags of `command` and puts them into `request`.
inline void parse_video_flags(const std::string& command, const VideoFlags& flags, EvaluateRequest& request) {
  if (!flags.gif.empty()) {
    request.video = flags.gif;
    if (!request.video.ends_with(".gif")) request.video += ".gif";
  }
  if (request.video.empty() && (!flags.size.empty() || !flags.every.empty() || !flags.fps.empty()))
    throw UsageError(command + ": --size, --every and --fps set up a video; give --video FILE (or --gif FILE) too");
  if (!flags.size.empty()) {
    const auto x = flags.size.find('x');
    if (x == std::string::npos)
      throw UsageError(command + ": --size must be WxH, e.g. 480x480, got '" + flags.size + "'");
    request.width = parse_count(command + ": --size (width)", flags.size.substr(0, x), 16, 4096);
    request.height = parse_count(command + ": --size (height)", flags.size.substr(x + 1), 16, 4096);
  }
  if (!request.video.empty() && !request.video.ends_with(".gif") && (request.width % 2 != 0 || request.height % 2 != 0))
    throw UsageError(command + ": --size " + flags.size + ": an MP4 needs an even width and height");
  if (!flags.every.empty()) request.every = parse_count(command + ": --every", flags.every, 1);
  if (!flags.fps.empty()) {
    char* end = nullptr;
    request.fps = std::strtod(flags.fps.c_str(), &end);
    if (end == flags.fps.c_str() || *end != '\0' || !(request.fps > 0.0 && request.fps <= 1000.0))
      throw UsageError(command + ": --fps must be a number in (0, 1000], got '" + flags.fps + "'");
  }
}

}  // namespace detail

/// Why --resume refuses `out`, which has no config.json: what the folder holds instead.
inline std::string no_run_to_resume(const std::string& out) {
  namespace fs = std::filesystem;
  std::string held;
  std::error_code ec;
  std::size_t shown = 0, total = 0;
  for (fs::directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec)) {
    if (++total <= 8) {
      held += (held.empty() ? "" : ", ") + it->path().filename().string();
      ++shown;
    }
  }
  if (total > shown) held += ", and " + std::to_string(total - shown) + " more";
  return "--resume: --out '" + out + "' holds no config.json, so it holds no run to continue (" +
         (ec && total == 0 ? std::string("it cannot be read: ") + ec.message()
          : total == 0     ? std::string("it is empty")
                           : "it holds " + held) +
         "); miqd-run writes config.json before any work, so no run has started here: start one "
         "without --resume, with its --task, --algo, --seed and other flags";
}

/**
 * With --resume: the run folder's config.json, with the flags and config-file keys that may
 * change on a resume (iterations, threads, checkpoint-every, pictures, out) taken from `asked`. A key
 * that makes the run (identity_keys(), params) given with another value than config.json's
 * is refused, naming the flag. A folder without config.json holds no run (a run writes it
 * before any work) and is refused: its settings would otherwise be the defaults'; unless it
 * holds only a starting run's lock and temporary file and the command states the run, which
 * then starts from the beginning.
 */
inline Config resume_config(const Config& asked, const std::vector<std::string>& flags_given,
                            const std::vector<std::string>& file_given, const std::string& config_file) {
#ifdef MIQD_EXAMPLES_HAVE_JSON
  const std::filesystem::path saved_path = std::filesystem::path(asked.out) / "config.json";
  auto given = [](const std::vector<std::string>& v, const std::string& k) {
    return std::find(v.begin(), v.end(), k) != v.end();
  };
  if (!exists_at(saved_path)) {
    // A run killed while writing its config.json (its first act) left only the lock and the
    // temporary file, and computed nothing: a --resume that states the run (its task, algo,
    // seed... by flag or config file) starts it from the beginning; a bare one is refused.
    bool states_run = false;
    for (const auto& key : detail::identity_keys()) states_run = states_run || given(flags_given, key) || given(file_given, key);
    if (states_run && detail::holds_only_start_files(asked.out)) {
      std::fprintf(stderr,
                   "miqd-run: --resume: '%s' holds no config.json (the run was stopped before writing it, so "
                   "nothing of it was computed); starting it from the beginning with the settings given\n",
                   asked.out.c_str());
      Config c = asked;
      c.resume = true;
      return c;
    }
    throw UsageError(no_run_to_resume(asked.out));
  }
  Config saved;
  try {
    load_file(saved, saved_path.string());
  } catch (const UsageError& e) {
    throw UsageError("--resume: cannot read the run's " + saved_path.string() + ": " + e.what());
  }
  for (const auto& key : detail::identity_keys()) {
    const bool by_flag = given(flags_given, key), by_file = given(file_given, key);
    if (!by_flag && !by_file) continue;
    if (get(asked, key) == get(saved, key)) continue;
    throw UsageError("--resume: " + (by_flag ? "--" + key : "--config '" + config_file + "''s " + key) + " " +
                     get(asked, key) + " contradicts config.json's " + key + " " + get(saved, key) + " (" +
                     saved_path.string() + "; a resumed run keeps its task, algo, seed, batch, init-teams, "
                     "episode-length, archive and params)");
  }
  if (given(file_given, "params") && write_params(asked.params) != write_params(saved.params))
    throw UsageError("--resume: --config '" + config_file + "''s params contradict config.json's (" +
                     saved_path.string() + "; a resumed run keeps its hyper-parameters)");
  Config c = saved;
  c.out = asked.out;
  for (const std::string key : {"iterations", "threads", "checkpoint-every", "pictures"})
    if (given(flags_given, key) || given(file_given, key)) set(c, key, get(asked, key));
  c.resume = true;
  return c;
#else
  (void)flags_given, (void)file_given, (void)config_file;
  return asked;  // no JSON reader: the flags say everything, as they must match the checkpoint
#endif
}

/// A new folder for a run that names none: runs/<algo>-<task>-<YYYYmmdd-HHMMSS>, with
/// "-2", "-3", ... when that exists. It is created here, so two runs started in the same
/// second get two folders.
inline std::string claim_run_folder(const Config& c) {
  namespace fs = std::filesystem;
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  (void)::localtime_r(&now, &local);
  char stamp[32];
  (void)std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &local);
  const std::string base = "runs/" + c.algo + "-" + c.task + "-" + stamp;
  std::error_code ec;
  fs::create_directories("runs", ec);
  for (int k = 1; k < 10000; ++k) {
    const std::string name = k == 1 ? base : base + "-" + std::to_string(k);
    if (exists_at(name)) continue;
    if (fs::create_directory(name, ec) || ec) return name;  // an error: OutputFolder says which
  }
  return base;
}

/**
 * Parses argv. Prints the help (-h/--help, which wins over every other flag, even a wrong
 * one) or the version and returns Command::done; refuses anything else that is wrong with a
 * UsageError naming it. `tasks` are the accepted --task names.
 */
inline CommandLine parse_command_line(int argc, char** argv, const std::vector<std::string>& tasks) {
  CommandLine cl;
  const Config defaults;
  CLI::App app("Trains a quality-diversity multi-agent algorithm and writes config.json, metrics.csv,\n"
               "checkpoint.bin, archive/ (NumPy files), archive.png and curves.png into the output folder.",
               "miqd-run");
  app.get_formatter()->column_width(26);
  app.allow_extras();
  app.set_version_flag("--version", std::string("miqd-run (miqd ") + MIQD_VERSION_STRING + ", commit " +
                                        MIQD_GIT_COMMIT + ")");
  std::map<std::string, std::string> values;
  auto placeholder = [](const std::string& key) -> std::string {
    if (key == "task" || key == "algo") return "NAME";
    if (key == "archive") return "SHAPE";
    if (key == "out") return "DIR";
    if (key == "pictures") return "WHEN";
    return "N";
  };
  for (const auto& [key, help] : keys()) {
    const std::string shown = key == "out"       ? "runs/<algo>-<task>-<YYYYmmdd-HHMMSS>"
                              : key == "threads" ? get(defaults, key) + ", the hardware threads"
                                                 : get(defaults, key);
    const std::size_t last_line = help.size() - (help.rfind('\n') == std::string::npos ? 0 : help.rfind('\n') + 1);
    app.add_option("--" + key, values[key], help + (last_line + shown.size() > 60 ? "\n" : " ") +
                                                "[default: " + shown + "]")
        ->type_name(placeholder(key))
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  }
  std::string config_file;
  app.add_option("--config", config_file, "JSON object with the keys above (flags win over it)")
      ->type_name("FILE")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  bool resume = false, list = false;
  app.add_flag("--resume", resume,
               "continue the run in --out from its last checkpoint, with the settings of\n"
               "its config.json (flags may change --iterations, --threads,\n"
               "--checkpoint-every and --pictures; any other that contradicts\n"
               "config.json is refused)");
  app.add_flag("--force", cl.force, "start a new run in --out even though it holds run files: deletes\nthem first");
  app.add_flag("--list", list, "list the tasks (agents' sizes, descriptor, default archive) and the\nalgorithms");
  app.footer("A fresh run refuses an --out that holds any run file unless --resume or --force\n"
             "is given (run files: " + [] {
               std::string s;
               for (const auto& f : run_files()) s += (s.empty() ? "" : ", ") + f;
               return s;
             }() + ", archive, archives/).\n"
             "One miqd-run at a time may use a folder (lock: " + kLockFile + ").\n"
             "Ctrl-C, SIGTERM or SIGUSR1: the current iteration finishes, a checkpoint is written\n"
             "and the program prints the command that resumes, then exits 130 (SIGINT), 143\n"
             "(SIGTERM) or 138 (SIGUSR1, which mpirun forwards to miqd-run-mpi's ranks); a second\n"
             "signal exits at once, leaving the last checkpoint.\n"
             "`miqd-run evaluate --help`: replay one elite of a run folder as CSV (--video: filmed).\n"
             "`miqd-run gallery --help`: film elites spread over the descriptor space side by side.");

  EvaluateRequest& ev = cl.evaluate;
  CLI::App* evaluate = app.add_subcommand(
      "evaluate", "replay one elite of a run folder and print its episode as CSV (evaluate --help)");
  evaluate->footer(
      "Reads the run folder's config.json and latest checkpoint (the run may still be going) and\n"
      "prints CSV on stdout: a header and one row per step (step, reward, the step's features\n"
      "phi(s_t), whose mean over the episode is the descriptor), a blank line, then a summary: the\n"
      "cell, the iteration and batch index whose evaluation put the elite there, the return, the\n"
      "fitness the archive holds, the steps and the descriptor (descriptor_k is the k-th of\n"
      "archive/archive.json's descriptor_names).\n"
      "With the run's episode length and no --seed the return equals the archive's fitness: the\n"
      "episode's reset noise is drawn from the very stream the run evaluated the elite with\n"
      "(iteration i, offspring j: miqd::Rng(seed, 2i+1).split(j); the checkpoint records i, j is\n"
      "found by trying them).\n"
      "--video FILE (or --gif FILE) films that same episode as it runs, on MaMuJoCo tasks: the\n"
      "reset state and every --every-th state after it, rendered by MuJoCo without a display (EGL,\n"
      "else OSMesa; MIQD_GL=egl|osmesa chooses), encoded by ffmpeg, with the cell, the archive's\n"
      "fitness and descriptor and the running step, return and descriptor in a corner.");
  evaluate->allow_extras();
  std::string ev_cell, ev_length, ev_seed;
  evaluate->add_option("--out", ev.out, "the run folder [required]")->type_name("DIR");
  CLI::Option* cell_option =
      evaluate->add_option("--cell", ev_cell, "the archive cell to replay (archive/cells.npy lists the occupied ones)")
          ->type_name("N");
  bool best = false;
  evaluate->add_flag("--best", best, "replay the elite of highest fitness [default]")->excludes(cell_option);
  evaluate->add_option("--episode-length", ev_length, "steps of the replayed episode [default: the run's]")
      ->type_name("N");
  evaluate->add_option("--seed", ev_seed,
                       "reset the episode from miqd::Rng(S) instead of the run's stream (the\n"
                       "return then differs by the reset noise) [default: the run's stream]")
      ->type_name("S");
  detail::VideoFlags ev_video_flags;
  detail::add_video_flags(*evaluate, ev_video_flags, ev,
                          "also film the replayed episode into FILE (.mp4: H.264; .gif: an animated GIF),\n"
                          "every frame rendered from the state the return is computed from (MaMuJoCo\n"
                          "tasks; needs ffmpeg)",
                          "480x480");

  CLI::App* gallery = app.add_subcommand(
      "gallery", "film elites spread over the descriptor space side by side in one video (gallery --help)");
  gallery->footer(
      "Picks --cells elites of the run folder's archive spread over the descriptor space: the\n"
      "fittest first, then each time the elite farthest from those picked (the smallest distance\n"
      "to a picked one, in the descriptor box scaled to [0, 1] per dimension, is the largest;\n"
      "ties to the lower cell), replays each as evaluate does (its return is its archive\n"
      "fitness) and films them into one tiled video, each tile labelled with its cell, fitness\n"
      "and descriptor. Tiles are laid out row by row in the order picked.");
  EvaluateRequest& ga = cl.gallery;
  ga.width = ga.height = 240;
  std::string ga_cells;
  gallery->add_option("--out", ga.out, "the run folder [required]")->type_name("DIR");
  gallery->add_option("--cells", ga_cells, "how many elites [default: 9]")->type_name("K");
  detail::VideoFlags ga_video_flags;
  detail::add_video_flags(*gallery, ga_video_flags, ga, "the video (.mp4, or .gif) [required]", "240x240 per tile");

  auto help_asked = [&] {
    for (int i = 1; i < argc; ++i)
      if (std::string_view a = argv[i]; a == "-h" || a == "--help") return true;
      else if (a == "--") break;
    return false;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    cl.command = CommandLine::Command::done;
    return cl;
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << '\n';
    cl.command = CommandLine::Command::done;
    return cl;
  } catch (const CLI::ParseError& e) {
    if (help_asked()) {  // even a flag CLI11 could not read does not hide the help
      std::cout << app.help();
      cl.command = CommandLine::Command::done;
      return cl;
    }
    throw UsageError(e.what());
  }

  if (evaluate->parsed()) {
    if (const auto extras = evaluate->remaining(); !extras.empty()) {
      const std::string name = extras.front().substr(0, extras.front().find('='));
      const auto training = detail::flag_names(app);
      if (std::find(training.begin(), training.end(), name) != training.end())
        throw UsageError("evaluate: " + name + " is a training flag; evaluate takes --out, --cell, --best, "
                         "--episode-length, --seed and the video's --video, --gif, --size, --every and --fps "
                         "(see miqd-run evaluate --help)");
      detail::refuse_extras(extras, detail::flag_names(*evaluate), {});
    }
    if (ev.out.empty()) throw UsageError("evaluate: --out DIR is required (the run folder to read)");
    if (!ev_cell.empty()) ev.cell = parse_count("evaluate: --cell", ev_cell, 0);
    if (!ev_length.empty()) ev.episode_length = parse_count("evaluate: --episode-length", ev_length, 1);
    if (!ev_seed.empty()) ev.seed = parse_count("evaluate: --seed", ev_seed, 0);
    detail::parse_video_flags("evaluate", ev_video_flags, ev);
    cl.command = CommandLine::Command::evaluate;
    return cl;
  }
  if (gallery->parsed()) {
    if (ga.out.empty()) throw UsageError("gallery: --out DIR is required (the run folder to read)");
    if (!ga_cells.empty()) ga.cells = parse_count("gallery: --cells", ga_cells, 1, 64);
    detail::parse_video_flags("gallery", ga_video_flags, ga);
    if (ga.video.empty()) throw UsageError("gallery: --video FILE (or --gif FILE) is required");
    cl.command = CommandLine::Command::gallery;
    return cl;
  }
  detail::refuse_extras(app.remaining(), detail::flag_names(app), {"evaluate", "gallery"});
  if (list) {
    cl.command = CommandLine::Command::list;
    return cl;
  }

  Config& c = cl.config;
  std::vector<std::string> from_file, from_flags;
  if (app.count("--config") > 0) {
    if (config_file.empty()) throw UsageError("--config: must not be empty");
    load_file(c, config_file);
    from_file = detail::file_keys(config_file);
  }
  for (const auto& [key, value] : values) {
    if (app.count("--" + key) == 0) continue;
    set(c, key, value);
    from_flags.push_back(key);
  }
  c.resume = c.resume || resume;
  if (cl.force && c.resume)
    throw UsageError("--force and --resume exclude each other (--force deletes the run --resume continues)");
  auto has = [](const std::vector<std::string>& v, const char* k) { return std::find(v.begin(), v.end(), k) != v.end(); };
  cl.out_given = has(from_flags, "out") || has(from_file, "out");
  if (c.resume) {
    if (!cl.out_given) throw UsageError("--resume needs --out DIR, the folder of the run to continue");
    c = resume_config(c, from_flags, from_file, config_file);
  }
  auto accepted = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  if (std::find(tasks.begin(), tasks.end(), c.task) == tasks.end())
    throw UsageError("unknown task '" + c.task + "'; accepted: " + accepted(tasks));
  const auto& algos = algorithm_names();
  if (std::find(algos.begin(), algos.end(), c.algo) == algos.end())
    throw UsageError("unknown algorithm '" + c.algo + "'; accepted: " + accepted(algos));
  return cl;
}

}  // namespace run
