// Shared by the fuzz targets: a property check that aborts, so libFuzzer records the input.
#pragma once

#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <istream>
#include <string>

namespace miqd::fuzz {

inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

/// The part of `bytes` a reader consumed from `in`, a stream over them: a reader that
/// accepts a record must write back exactly those bytes.
inline std::string consumed(const std::string& bytes, std::istream& in) {
  const auto at = in.tellg();
  return bytes.substr(0, at < 0 ? bytes.size() : static_cast<std::size_t>(at));
}

}  // namespace miqd::fuzz
