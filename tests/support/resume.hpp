// A loop's whole saved state as bytes, and the exact-resume property every algorithm has,
// shared by the algorithm tests on CoopPoint and the MaMuJoCo ones.
#pragma once

#include <sstream>
#include <string>

#include <doctest/doctest.h>

namespace miqd::test {

// The loop's whole saved state (archive, counters, every emitter), for exact comparisons.
template <class Algo>
std::string saved(const Algo& algo) {
  std::ostringstream os;
  algo.save(os);
  return os.str();
}

// A run saved after initialise() and `before` iterations, then continued for `after` more,
// ends in the very state (every byte of save()) of a fresh loop that loads the saved one
// and runs the same `after` iterations. `make()` builds the loop with a fixed seed.
template <class Make>
void check_exact_resume(Make make, int before = 3, int after = 2) {
  auto original = make();
  original.initialise();
  for (int i = 0; i < before; ++i) original.step();
  const std::string state = saved(original);
  for (int i = 0; i < after; ++i) original.step();
  // The continued run must have changed the state, or equal bytes would prove nothing.
  REQUIRE(saved(original) != state);
  auto resumed = make();
  std::istringstream in(state);
  resumed.load(in);
  REQUIRE(saved(resumed) == state);
  for (int i = 0; i < after; ++i) resumed.step();
  CHECK(resumed.iteration() == original.iteration());
  CHECK(resumed.evaluations() == original.evaluations());
  CHECK(saved(resumed) == saved(original));
}

}  // namespace miqd::test
