// Configuration of miqd-run: the keys a config file may set and the flags that override
// them, with validation that says what is accepted.
#pragma once

#include <charconv>
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#ifdef MIQD_EXAMPLES_HAVE_JSON
#include <nlohmann/json.hpp>

#include "run/algorithms.hpp"
#endif

namespace run {

/// Raised for anything wrong on the command line or in the config file.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Everything miqd-run needs, as resolved from defaults, the config file and the flags.
struct Config {
  std::string task = "halfcheetah-2x3";
  std::string algo = "map-elites";
  std::uint64_t seed = 0;
  std::size_t iterations = 300;
  std::size_t batch = 8;
  std::size_t init_teams = 64;
  std::size_t episode_length = 250;
  std::size_t threads = 2;
  std::string archive = "grid:32x32";
  std::string out = "runs/latest";
  std::size_t checkpoint_every = 20;
  bool resume = false;
};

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
      {"threads", "worker threads for evaluation and policy-gradient variation"},
      {"archive", "archive shape: grid:AxB[x...] or cvt:N"},
      {"out", "output folder"},
      {"checkpoint-every", "iterations between checkpoints (0: only at the end)"},
  };
  return k;
}

inline std::size_t parse_count(const std::string& key, const std::string& v, std::size_t min) {
  std::size_t x = 0;
  const auto* end = v.data() + v.size();
  auto [p, ec] = std::from_chars(v.data(), end, x);
  if (ec != std::errc() || p != end || x < min) {
    throw UsageError("--" + key + ": expected an integer >= " + std::to_string(min) + ", got '" +
                     v + "'");
  }
  return x;
}

/// Sets one key from its text value; unknown keys and bad values are refused.
inline void set(Config& c, const std::string& key, const std::string& v) {
  if (key == "task") c.task = v;
  else if (key == "algo") c.algo = v;
  else if (key == "seed") c.seed = parse_count(key, v, 0);
  else if (key == "iterations") c.iterations = parse_count(key, v, 0);
  else if (key == "batch") c.batch = parse_count(key, v, 1);
  else if (key == "init-teams") c.init_teams = parse_count(key, v, 1);
  else if (key == "episode-length") c.episode_length = parse_count(key, v, 1);
  else if (key == "threads") c.threads = parse_count(key, v, 1);
  else if (key == "archive") c.archive = v;
  else if (key == "out") c.out = v;
  else if (key == "checkpoint-every") c.checkpoint_every = parse_count(key, v, 0);
  else {
    std::string accepted;
    for (const auto& [k, _] : keys()) accepted += " " + k;
    throw UsageError("unknown key '" + key + "'; accepted:" + accepted);
  }
}

/// Reads a JSON object of the same keys (values as strings or numbers).
inline void load_file(Config& c, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError("--config: cannot open '" + path + "'");
#ifdef MIQD_EXAMPLES_HAVE_JSON
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw UsageError("--config: '" + path + "' is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw UsageError("--config: '" + path + "' must hold a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const auto& v = it.value();
    std::string text;
    if (v.is_string()) text = v.get<std::string>();
    else if (v.is_number_unsigned()) text = std::to_string(v.get<std::uint64_t>());
    else if (v.is_boolean() && it.key() == "resume") { c.resume = v.get<bool>(); continue; }
    else throw UsageError("--config: key '" + it.key() + "' must be a string or unsigned integer");
    set(c, it.key(), text);
  }
#else
  throw UsageError("--config: this build of miqd-run has no JSON support (install nlohmann-json3-dev)");
#endif
}

/// Writes the resolved configuration as JSON.
inline std::string to_json(const Config& c) {
  std::ostringstream o;
  o << "{\n  \"task\": \"" << c.task << "\",\n  \"algo\": \"" << c.algo << "\",\n  \"seed\": "
    << c.seed << ",\n  \"iterations\": " << c.iterations << ",\n  \"batch\": " << c.batch
    << ",\n  \"init-teams\": " << c.init_teams << ",\n  \"episode-length\": " << c.episode_length
    << ",\n  \"threads\": " << c.threads << ",\n  \"archive\": \"" << c.archive
    << "\",\n  \"out\": \"" << c.out << "\",\n  \"checkpoint-every\": " << c.checkpoint_every
    << "\n}\n";
  return o.str();
}

inline ArchiveShape parse_archive(const std::string& s, std::size_t descriptor_dims) {
  ArchiveShape a;
  auto fail = [&](const std::string& why) {
    throw UsageError("--archive '" + s + "': " + why +
                     "; accepted: grid:AxB[x...] (one count per descriptor dimension, here " +
                     std::to_string(descriptor_dims) + ") or cvt:N");
  };
  const auto colon = s.find(':');
  if (colon == std::string::npos) fail("missing ':'");
  const std::string kind = s.substr(0, colon), rest = s.substr(colon + 1);
  if (kind == "cvt") {
    a.cvt = true;
    a.cells.push_back(parse_count("archive", rest, 1));
  } else if (kind == "grid") {
    std::stringstream ss(rest);
    std::string part;
    while (std::getline(ss, part, 'x')) a.cells.push_back(parse_count("archive", part, 1));
    if (a.cells.size() == 1 && descriptor_dims > 1) a.cells.assign(descriptor_dims, a.cells[0]);
    if (a.cells.size() != descriptor_dims) fail("wrong number of grid dimensions");
  } else {
    fail("unknown kind '" + kind + "'");
  }
  return a;
}

}  // namespace run
