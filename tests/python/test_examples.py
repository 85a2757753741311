"""The Python examples (examples/python/*.py) run as scripts, as docs/pages/python.md shows
them, with budgets small enough for the suite. own_simulator.py is checked in
test_python_task.py and elite_actions.py in test_runs.py."""
import json
import os
import subprocess
import sys

import pytest

from conftest import TINY_PARAMS

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python")


def script(name, *args, cwd=None):
    return subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], capture_output=True, text=True,
                          check=True, cwd=cwd).stdout


def test_miqd_halfcheetah_runs_plots_and_continues(tmp_path):
    pytest.importorskip("matplotlib")
    import miqd
    if "halfcheetah-2x3" not in [t["name"] for t in miqd.tasks()]:
        pytest.skip("this build has no MuJoCo")
    png, ckpt = tmp_path / "archive.png", tmp_path / "run.ckpt"
    args = ["--episode-length", "20", "--batch", "4", "--threads", "1", "--params", json.dumps(TINY_PARAMS),
            "--checkpoint", str(ckpt), "--out", str(png)]
    out = script("miqd_halfcheetah.py", "--iterations", "2", *args)
    assert "wrote" in out and png.stat().st_size > 10000 and ckpt.exists()
    # started again with more iterations, it continues from its checkpoint, and its archive
    # is the one an uninterrupted run of 4 iterations reaches
    out = script("miqd_halfcheetah.py", "--iterations", "4", *args)
    assert "continuing" in out and "iteration 2" in out
    whole = miqd.Algorithm("miqd", task="halfcheetah-2x3", seed=1, batch=4, init_teams=4, episode_length=20,
                           archive="grid:32x32", params=TINY_PARAMS)
    for _ in range(4):  # the first step() initialises, then runs iteration 1
        whole.step()
    resumed = miqd.Algorithm("miqd", task="halfcheetah-2x3", seed=1, batch=4, init_teams=4, episode_length=20,
                             archive="grid:32x32", params=TINY_PARAMS)
    resumed.load(str(ckpt))
    assert resumed.iteration == whole.iteration == 4
    assert resumed.archive["fitness"].tolist() == whole.archive["fitness"].tolist()


def test_arm_map_elites_fills_its_archive(tmp_path):
    pytest.importorskip("matplotlib")
    png = tmp_path / "arm.png"
    out = script("arm_map_elites.py", "--dof", "10", "--iterations", "30", "--batch", "64", "--out", str(png))
    coverages = [float(line.split("coverage ")[1].split(",")[0]) for line in out.splitlines()
                 if line.startswith("iteration")]
    assert coverages[-1] > 2 * coverages[0] > 0 and png.exists()
