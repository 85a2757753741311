// Fuzz target: miqd-run's configuration parsing (examples/run/config.hpp). Each input is
// read three ways: as a --config JSON file, as one "key=value" flag (run::set), and, after
// the '=', as an --archive shape (run::parse_archive). Every input must either be accepted
// or raise run::UsageError; an accepted config file must read back from its own to_json().
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <string>
#include <unistd.h>

#include "run/algorithms.hpp"
#include "run/config.hpp"

#include "fuzz_support.hpp"

namespace {

// load_file() reads a path, as miqd-run does; each fuzzer process has its own file. It is
// kept in memory (tmpfs) where there is one: rewriting a file on ext4 waits for the disk on
// every close, which cuts the executions per second a hundredfold.
const std::string& scratch_path() {
  static const std::string path = [] {
    std::error_code ec;
    const bool shm = std::filesystem::is_directory("/dev/shm", ec);
    return std::string(shm ? "/dev/shm" : "/tmp") + "/miqd-fuzz-config-" + std::to_string(::getpid()) + ".json";
  }();
  return path;
}

void write_scratch(const std::string& text) {
  std::FILE* f = std::fopen(scratch_path().c_str(), "wb");
  miqd::fuzz::require(f != nullptr, "cannot create the scratch config file");
  miqd::fuzz::require(std::fwrite(text.data(), 1, text.size(), f) == text.size(), "cannot write the scratch file");
  std::fclose(f);
}

// Reads `text` as a config file into `c`; the file is gone again afterwards, however the
// fuzzer exits (libFuzzer skips static destructors).
void load_text(run::Config& c, const std::string& text) {
  write_scratch(text);
  try {
    run::load_file(c, scratch_path());
  } catch (...) {
    std::remove(scratch_path().c_str());
    throw;
  }
  std::remove(scratch_path().c_str());
}

void as_config_file(const std::string& text) {
  run::Config c;
  try {
    load_text(c, text);
  } catch (const run::UsageError&) {
    return;
  }
  const std::string json = run::to_json(c);
  run::Config back;
  load_text(back, json);  // must not throw: it is what miqd-run writes
  miqd::fuzz::require(run::to_json(back) == json, "config.json does not read back to the same config");
}

void as_flag(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos) return;
  const std::string key = text.substr(0, eq), value = text.substr(eq + 1);
  run::Config c;
  try {
    run::set(c, key, value);
  } catch (const run::UsageError&) {
  }
  for (std::size_t dims = 1; dims <= 3; ++dims) {
    try {
      const auto shape = run::parse_archive(value, dims);
      miqd::fuzz::require(!shape.cells.empty() && (shape.cvt || shape.cells.size() == dims),
                          "an accepted archive shape has the wrong number of counts");
    } catch (const run::UsageError&) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  as_config_file(text);
  as_flag(text);
  return 0;
}
