// Shared doctest runner: prints the library versions and the test seed before running.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <miqd/version.hpp>

#include <cstdio>

#include "support/seed.hpp"

int main(int argc, char** argv) {
  std::printf("miqd %s, Eigen %d.%d.%d, test seed %llu (set MIQD_TEST_SEED to change)\n",
              MIQD_VERSION_STRING, EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION,
              static_cast<unsigned long long>(miqd::test::seed()));
  doctest::Context context(argc, argv);
  return context.run();
}
