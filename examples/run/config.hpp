// Configuration of miqd-run: the keys a config file may set and the flags that override
// them, with validation that says what is accepted.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "algorithms.hpp"
#include "usage_error.hpp"
#ifdef MIQD_EXAMPLES_HAVE_JSON
#include <nlohmann/json.hpp>

#include "params.hpp"
#endif

namespace run {

/// The machine's hardware threads (at least 1): the default of --threads. Results do not
/// depend on the number of threads, only the time does.
inline std::size_t hardware_threads() {
  return std::max<std::size_t>(std::thread::hardware_concurrency(), 1);
}

/// Everything miqd-run needs, as resolved from defaults, the config file and the flags.
struct Config {
  std::string task = "halfcheetah-2x3";
  std::string algo = "map-elites";
  std::uint64_t seed = 0;
  std::size_t iterations = 300;
  std::size_t batch = 8;
  std::size_t init_teams = 64;
  std::size_t episode_length = 250;
  std::size_t threads = hardware_threads();
  std::string archive = "auto";
  /// miqd-run never uses this default: when neither --out nor the config file names a
  /// folder it takes a new one, runs/<algo>-<task>-<YYYYmmdd-HHMMSS> (run/cli.hpp).
  std::string out = "runs/latest";
  std::size_t checkpoint_every = 20;
  /// When archive.png and curves.png are drawn (run/plots.hpp): "every" checkpoint and at
  /// the end, only at the "end", or "none".
  std::string pictures = "every";
  bool resume = false;
  /// Every algorithm hyper-parameter, set by the config file's "params" object
  /// (run/params.hpp lists the keys) and written back into config.json.
  AlgorithmSettings params{};
};

/// The most worker threads --threads accepts: 4 per hardware thread (at least 4). More
/// only contend; far more exhaust the process's thread limit.
inline std::size_t max_threads() {
  const std::size_t hw = std::thread::hardware_concurrency();
  return 4 * std::max<std::size_t>(hw, 1);
}

/// The keys accepted in a config file and as --flags, in help order.
inline const std::vector<std::pair<std::string, std::string>>& keys() {
  static const std::vector<std::pair<std::string, std::string>> k = {
      {"task", "task name (see --list)"},
      {"algo", "algorithm name (see --list)"},
      {"seed", "root seed (unsigned integer)"},
      {"iterations", "number of QD iterations after initialisation"},
      {"batch", "offspring evaluated per iteration"},
      {"init-teams", "random teams evaluated to initialise the archive"},
      {"episode-length", "control steps per episode"},
      {"threads", "worker threads for evaluation and policy-gradient variation (at most\n"
                  "4 per hardware thread: " + std::to_string(max_threads()) + " here); results do not depend on it"},
      {"archive", "archive shape: grid:AxB[x...], grid:N (N per dimension), cvt:N, or\n"
                  "auto: a grid of about 1024 cells for the task's descriptor (32x32 in\n"
                  "2-D, 6x6x6x6 in 4-D; --list shows each task's)"},
      {"out", "output folder (a new one under runs/ unless given)"},
      {"checkpoint-every", "iterations between checkpoints (0: only after initialisation and\n"
                           "at the end)"},
      {"pictures", "when archive.png and curves.png are drawn: every (checkpoint, and at\n"
                   "the end), end, or none"},
  };
  return k;
}

/// `what` names the value in messages: "--seed", or "--config 'f.json': key 'seed'".
inline std::size_t parse_count(const std::string& what, const std::string& v, std::size_t min,
                               std::size_t max = std::numeric_limits<std::size_t>::max()) {
  std::size_t x = 0;
  const auto* end = v.data() + v.size();
  auto [p, ec] = std::from_chars(v.data(), end, x);
  if (ec != std::errc() || p != end || x < min || x > max) {
    throw UsageError(what + ": expected an integer >= " + std::to_string(min) +
                     (max == std::numeric_limits<std::size_t>::max() ? std::string()
                                                                      : " and <= " + std::to_string(max)) +
                     ", got '" + v + "'");
  }
  return x;
}

/// Sets one key from its text value; unknown keys and bad values are refused. `what` names
/// where the value came from in messages (default: the flag "--key").
inline void set(Config& c, const std::string& key, const std::string& v, std::string what = {}) {
  if (what.empty()) what = "--" + key;
  auto nonempty = [&] {
    if (v.empty()) throw UsageError(what + ": must not be empty");
    return v;
  };
  if (key == "task") c.task = nonempty();
  else if (key == "algo") c.algo = nonempty();
  else if (key == "seed") c.seed = parse_count(what, v, 0);
  else if (key == "iterations") c.iterations = parse_count(what, v, 0);
  else if (key == "batch") c.batch = parse_count(what, v, 1);
  else if (key == "init-teams") c.init_teams = parse_count(what, v, 1);
  else if (key == "episode-length") c.episode_length = parse_count(what, v, 1);
  else if (key == "threads") c.threads = parse_count(what, v, 1, max_threads());
  else if (key == "archive") c.archive = nonempty();
  else if (key == "out") c.out = nonempty();
  else if (key == "checkpoint-every") c.checkpoint_every = parse_count(what, v, 0);
  else if (key == "pictures") {
    if (v != "every" && v != "end" && v != "none")
      throw UsageError(what + ": expected every, end or none, got '" + v + "'");
    c.pictures = v;
  } else {
    std::string accepted;
    for (const auto& [k, _] : keys()) accepted += " " + k;
    throw UsageError((what == "--" + key ? "unknown flag '" + what + "'" : what + ": unknown key '" + key + "'") +
                     "; accepted:" + accepted);
  }
}

/// The text value of one key, as set() reads it (the inverse of set()).
inline std::string get(const Config& c, const std::string& key) {
  if (key == "task") return c.task;
  if (key == "algo") return c.algo;
  if (key == "seed") return std::to_string(c.seed);
  if (key == "iterations") return std::to_string(c.iterations);
  if (key == "batch") return std::to_string(c.batch);
  if (key == "init-teams") return std::to_string(c.init_teams);
  if (key == "episode-length") return std::to_string(c.episode_length);
  if (key == "threads") return std::to_string(c.threads);
  if (key == "archive") return c.archive;
  if (key == "out") return c.out;
  if (key == "checkpoint-every") return std::to_string(c.checkpoint_every);
  if (key == "pictures") return c.pictures;
  throw std::invalid_argument("run::get: unknown key '" + key + "'");
}

#ifdef MIQD_EXAMPLES_HAVE_JSON
/**
 * Sets every key of the JSON object `j` (the keys of a config file: values as strings or
 * unsigned integers, "resume" as true or false, "params" as run/params.hpp reads it);
 * `where` starts the messages ("--config 'f.json'").
 */
inline void apply_json(Config& c, const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw UsageError(where + ": must hold a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const auto& v = it.value();
    const std::string what = where + ": key '" + it.key() + "'";
    if (it.key() == "resume") {
      if (!v.is_boolean()) throw UsageError(what + " must be true or false, got " + v.dump());
      c.resume = v.get<bool>();
      continue;
    }
    if (it.key() == "params") {
      read_params(c.params, v, where + ": params");
      continue;
    }
    std::string value;
    if (v.is_string()) value = v.get<std::string>();
    else if (v.is_number_unsigned()) value = std::to_string(v.get<std::uint64_t>());
    else throw UsageError(what + " must be a string or unsigned integer, got " + v.dump());
    set(c, it.key(), value, what);
  }
}
#endif

/// Reads a JSON object of the same keys (values as strings or unsigned integers; "resume"
/// as true or false). The whole file must be that one object, each key once.
inline void load_file(Config& c, const std::string& path) {
  const std::string where = "--config '" + path + "'";
  {
    // A FIFO would block the read and a device like /dev/zero never end it: only a regular
    // file of a config file's size is read.
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
      throw UsageError(where + ": not a regular file (" +
                       (std::filesystem::is_fifo(st)        ? std::string("a FIFO")
                        : std::filesystem::is_directory(st) ? std::string("a directory")
                                                            : std::string("a device or socket")) +
                       ")");
    constexpr std::uintmax_t kMaxBytes = 16u << 20;
    if (!ec && std::filesystem::is_regular_file(st) && std::filesystem::file_size(path, ec) > kMaxBytes && !ec)
      throw UsageError(where + ": larger than 16 MiB, far more than any config file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError("--config: cannot open '" + path + "'");
#ifdef MIQD_EXAMPLES_HAVE_JSON
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // nlohmann::json keeps the last of repeated keys silently; the callback sees each key of
  // every object as it is read (the top level's and those inside "params"), with the keys
  // of each open object on a stack.
  std::vector<std::vector<std::string>> seen;
  std::vector<std::string> key_path;  // the keys leading to the object being read
  std::string duplicate, last_key;
  using event_t = nlohmann::json::parse_event_t;
  auto on_event = [&](int /*depth*/, event_t event, nlohmann::json& parsed) {
    if (event == event_t::object_start) {
      if (!seen.empty()) key_path.push_back(last_key);
      seen.emplace_back();
    } else if (event == event_t::object_end) {
      seen.pop_back();
      if (!key_path.empty()) key_path.pop_back();
    } else if (event == event_t::key && !seen.empty()) {
      last_key = parsed.get<std::string>();
      auto& keys = seen.back();
      if (std::find(keys.begin(), keys.end(), last_key) != keys.end() && duplicate.empty()) {
        for (const auto& k : key_path) duplicate += k + ".";
        duplicate += last_key;
      }
      keys.push_back(last_key);
    }
    return true;
  };
  nlohmann::json j;
  try {
    // parse() of the whole text, unlike `in >> j`, refuses anything after the object.
    j = nlohmann::json::parse(text, on_event);
  } catch (const std::exception& e) {
    throw UsageError(where + ": not valid JSON (one object expected, nothing after it): " + e.what());
  }
  if (!j.is_object()) throw UsageError(where + ": must hold a JSON object");
  if (!duplicate.empty()) throw UsageError(where + ": duplicate key '" + duplicate + "'");
  apply_json(c, j, where);
#else
  (void)c;
  throw UsageError(where + ": this build of miqd-run has no JSON support (install nlohmann-json3-dev)");
#endif
}

/// A JSON string literal: quotes, backslashes and control characters escaped.
inline std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const unsigned char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += static_cast<char>(ch);
    } else if (ch < 0x20) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\u%04x", ch);
      o += esc;
    } else {
      o += static_cast<char>(ch);
    }
  }
  return o + "\"";
}

/// Writes the resolved configuration as JSON.
inline std::string to_json(const Config& c) {
  std::ostringstream o;
  o << "{\n  \"task\": " << json_string(c.task) << ",\n  \"algo\": " << json_string(c.algo)
    << ",\n  \"seed\": " << c.seed << ",\n  \"iterations\": " << c.iterations << ",\n  \"batch\": " << c.batch
    << ",\n  \"init-teams\": " << c.init_teams << ",\n  \"episode-length\": " << c.episode_length
    << ",\n  \"threads\": " << c.threads << ",\n  \"archive\": " << json_string(c.archive)
    << ",\n  \"out\": " << json_string(c.out) << ",\n  \"checkpoint-every\": " << c.checkpoint_every
    << ",\n  \"pictures\": " << json_string(c.pictures);
#ifdef MIQD_EXAMPLES_HAVE_JSON
  // Every hyper-parameter as resolved, so that the folder says exactly what ran.
  std::string params = write_params(c.params).dump(2);
  for (std::size_t at = params.find('\n'); at != std::string::npos; at = params.find('\n', at + 3)) {
    params.replace(at, 1, "\n  ");
  }
  o << ",\n  \"params\": " << params;
#endif
  o << "\n}\n";
  return o.str();
}

inline ArchiveShape parse_archive(const std::string& s, std::size_t descriptor_dims) {
  ArchiveShape a;
  if (s == "auto") {
    // About 1024 cells whatever the descriptor's dimension, as the paper's 32 x 32 grid
    // for two feet: n per dimension with n^d closest to 1024.
    const double n = std::round(std::pow(1024.0, 1.0 / static_cast<double>(std::max<std::size_t>(descriptor_dims, 1))));
    a.cells.assign(descriptor_dims, std::max<std::size_t>(2, static_cast<std::size_t>(n)));
    return a;
  }
  auto fail = [&](const std::string& why) {
    throw UsageError("--archive '" + s + "': " + why +
                     "; accepted: grid:AxB[x...] (one count per descriptor dimension, here " +
                     std::to_string(descriptor_dims) + "), grid:N, cvt:N or auto");
  };
  const auto colon = s.find(':');
  if (colon == std::string::npos) fail("missing ':'");
  const std::string kind = s.substr(0, colon), rest = s.substr(colon + 1);
  if (kind == "cvt") {
    a.cvt = true;
    a.cells.push_back(parse_count("--archive '" + s + "'", rest, 1));
  } else if (kind == "grid") {
    // Every 'x' separates two counts: "8x8x" or "8xx8" has an empty one.
    std::size_t begin = 0;
    while (true) {
      const auto x = rest.find('x', begin);
      const std::string part = rest.substr(begin, x == std::string::npos ? std::string::npos : x - begin);
      if (part.empty()) fail("empty count (counts are separated by single 'x's)");
      a.cells.push_back(parse_count("--archive '" + s + "'", part, 1));
      if (x == std::string::npos) break;
      begin = x + 1;
    }
    if (a.cells.size() == 1 && descriptor_dims > 1) a.cells.assign(descriptor_dims, a.cells[0]);
    if (a.cells.size() != descriptor_dims) fail("wrong number of grid dimensions");
  } else {
    fail("unknown kind '" + kind + "'");
  }
  return a;
}

}  // namespace run
