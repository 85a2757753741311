"""The archive files read by numpy agree with the C++ side.

    check_archive_numpy.py TEST_IO WORK_DIR

Runs test_io's fixture case, which writes WORK_DIR/archive (the files miqd-run writes) and,
per agent, observations and the actions nn::TeamPolicy computes for every elite; then
loads the archive with numpy and computes every elite's actions with the documented
example (examples/python/elite_actions.py, included verbatim in docs/pages/formats.md),
which must equal the C++ actions within float rounding. Exits 77 (skipped) without numpy.
"""
import importlib.util
import json
import math
import os
import pathlib
import subprocess
import sys

try:
    import numpy as np
except ImportError:
    print("numpy is missing (Debian: apt-get install python3-numpy); skipping")
    sys.exit(77)

test_io, work = sys.argv[1], pathlib.Path(sys.argv[2])
subprocess.run([test_io, "-tc=archive files: fixture for the numpy check"],
               env={**os.environ, "MIQD_ARCHIVE_FIXTURE": str(work)}, check=True)

here = pathlib.Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location("elite_actions", here.parent.parent / "examples/python/elite_actions.py")
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)

folder = work / "archive"
meta = json.load(open(folder / "archive.json"))
fitness = np.load(folder / "fitnesses.npy")
descriptors = np.load(folder / "descriptors.npy")
cells = np.load(folder / "cells.npy")
solutions = np.load(folder / "solutions.npy")
centroids = np.load(folder / "centroids.npy")
n = meta["cells"]
assert fitness.dtype == np.float64 and fitness.shape == (n,)
assert descriptors.dtype == np.float32 and descriptors.shape == (n, meta["descriptor_size"])
assert cells.dtype == np.int64 and solutions.dtype == np.float32
assert solutions.shape == (meta["occupied"], meta["team"]["parameters"]) == (len(cells), meta["solution_size"])
# Occupied cells: finite fitness and descriptor; empty: -inf and NaN.
occupied = np.isfinite(fitness)
assert np.array_equal(np.flatnonzero(occupied), cells)
assert np.all(fitness[~occupied] == -np.inf) and np.all(np.isnan(descriptors[~occupied]))
assert not np.any(np.isnan(descriptors[occupied]))
# Each elite lies in its grid cell (row-major, first dimension most significant), and the
# centroid is the cell's centre.
lower, upper, shape = (np.array(meta[k]) for k in ("lower", "upper", "cells_per_dim"))
assert meta["kind"] == "grid"
index = np.clip(np.floor((descriptors[cells] - lower) / (upper - lower) * shape), 0, shape - 1).astype(int)
assert np.array_equal(np.ravel_multi_index(index.T, shape), cells)
centre = lower + (np.array(np.unravel_index(np.arange(n), shape)).T + 0.5) * (upper - lower) / shape
assert np.allclose(centroids, centre, atol=1e-6)

worst = 0.0
for row, cell in enumerate(cells):
    team = example.load_team(str(folder), int(cell))
    for a, layers in enumerate(team):
        observations = np.load(work / f"observations_{a}.npy")
        expected = np.load(work / f"actions_{a}.npy")[row]
        got = np.array([example.act(layers, o) for o in observations])
        assert got.shape == expected.shape, (got.shape, expected.shape)
        worst = max(worst, float(np.max(np.abs(got - expected))))
assert math.isfinite(worst) and worst < 1e-5, f"numpy and C++ actions differ by {worst}"
print(f"{len(cells)} elites x {len(team)} agents: numpy actions equal nn::TeamPolicy's (max diff {worst:.2e})")
