// The seed shared by stochastic tests: MIQD_TEST_SEED if set, otherwise a fixed value.
#pragma once

#include <cstdint>
#include <cstdlib>

namespace miqd::test {

inline std::uint64_t seed() {
  if (const char* s = std::getenv("MIQD_TEST_SEED")) return std::strtoull(s, nullptr, 10);
  return 20261213ULL;
}

}  // namespace miqd::test
