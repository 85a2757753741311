// miqd-run over MPI (the miqd-run-mpi program, built with MIQD_WITH_MPI): rank 0 runs the
// loop and writes the run folder as miqd-run does; every rank evaluates its share of each
// batch (parallel::MpiEvaluator), so the results are those of a one-process run with the
// same seed. See docs/pages/cluster.md.
#pragma once

#ifdef MIQD_RUN_MPI

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include <miqd/algorithm/qd_loop.hpp>
#include <miqd/parallel/mpi_evaluator.hpp>

#include "run/usage_error.hpp"

namespace run {

/// How long rank 0 waits for a rank's results before it stops the run naming that rank:
/// MIQD_MPI_TIMEOUT seconds from the environment, 600 by default.
inline double mpi_timeout_seconds() {
  const char* text = std::getenv("MIQD_MPI_TIMEOUT");
  if (text == nullptr || *text == '\0') return 600.0;
  char* end = nullptr;
  errno = 0;
  const double seconds = std::strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !std::isfinite(seconds) || !(seconds > 0.0)) {
    throw UsageError(std::string("MIQD_MPI_TIMEOUT must be a positive number of seconds, got '") + text + "'");
  }
  return seconds;
}

/// parallel::MpiEvaluator with the timeout of mpi_timeout_seconds(), constructible as the
/// loop constructs its evaluator.
template <class Env>
class MpiRunEvaluator : public miqd::parallel::MpiEvaluator<Env> {
 public:
  MpiRunEvaluator(const Env& env, miqd::parallel::ThreadPool& pool)
      : miqd::parallel::MpiEvaluator<Env>(env, pool, {.timeout_seconds = mpi_timeout_seconds()}) {}
};

/// The loop type miqd-run-mpi runs for the alias `Algo`: the same bundle, evaluated over MPI.
template <class Algo>
struct run_loop {
  using type = Algo;
};
template <class Parts>
struct run_loop<miqd::algorithm::QdLoop<Parts>> {
  using type = miqd::algorithm::QdLoop<
      miqd::algorithm::WithEvaluator<Parts, MpiRunEvaluator<typename Parts::environment_type>>>;
};

}  // namespace run

#endif  // MIQD_RUN_MPI
