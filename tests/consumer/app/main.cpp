// A downstream program: uses only what an installed miqd exports.
#include <miqd/core/rng.hpp>
#include <miqd/version.hpp>

#include <cstdio>

int main() {
  miqd::Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) {
    if (a() != b()) return 1;
  }
  std::printf("miqd %s consumer ok\n", MIQD_VERSION_STRING);
  return 0;
}
