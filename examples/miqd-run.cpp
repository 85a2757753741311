// miqd-run: trains a QD-MARL algorithm on a task and writes what a researcher looks at.
//
//   miqd-run --task halfcheetah-2x3 --algo map-elites --iterations 60 --out runs/hc
//
// Output folder: config.json (as resolved), metrics.csv (one row per iteration),
// checkpoint.bin (+ checkpoint.bin.prev), archive/ (the archive as NumPy files), and, drawn
// by scripts/miqd_plot.py where matplotlib is installed, archive.png (Figure-4-style
// heatmap) and curves.png (QD-score, coverage, max fitness). `--resume` continues a killed run from its
// last checkpoint, exactly as if it had not stopped: `miqd-run --out DIR --resume` alone
// continues it with the settings of DIR/config.json. Without --out a run gets a new folder,
// runs/<algo>-<task>-<YYYYmmdd-HHMMSS>. `miqd-run evaluate --out DIR` replays one elite of a
// run folder and prints its episode as CSV (run/evaluate.hpp).
//
// The folder is locked for the run's life (miqd-run.lock) and proved writable before any
// work. Ctrl-C, SIGTERM or SIGUSR1 finishes the current iteration, checkpoints and exits
// 130 / 143 / 138 with the command that resumes; a second signal exits at once (the last checkpoint stays
// valid: every file is replaced atomically).
//
// Built with MIQD_RUN_MPI (the miqd-run-mpi program, -DMIQD_WITH_MPI=ON) it runs under
// mpirun: rank 0 is this program, every other rank evaluates its share of each batch
// (run/mpi.hpp, docs/pages/cluster.md).
#include <cstdio>
#include <optional>

#include "run/program.hpp"

int main(int argc, char** argv) {
#ifdef MIQD_RUN_MPI
  std::optional<miqd::parallel::MpiSession> mpi;
  try {
    mpi.emplace(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "miqd-run: %s\n", e.what());
    return 1;
  }
  if (mpi->rank() != 0) {
    const int rc = serve_rank(argc, argv, mpi->rank());
    if (rc == 1) MPI_Abort(MPI_COMM_WORLD, rc);  // a failure of this rank alone ends the job
    return rc;
  }
  const int rc = run_main(argc, argv);
  // The other ranks may be waiting for a loop that never started or that failed: end the
  // job. A run stopped by a signal (130, 143, 138) has checkpointed and released them already.
  const bool stopped = rc == 128 + SIGINT || rc == 128 + SIGTERM || rc == 128 + SIGUSR1;
  if (rc != 0 && !stopped && mpi->size() > 1) MPI_Abort(MPI_COMM_WORLD, rc);
  return rc;
#else
  return run_main(argc, argv);
#endif
}
