"""miqd.run and miqd.open_run: the folder miqd-run writes, from Python."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import miqd
from conftest import TINY_PARAMS, TINY_RUN

ALIASES = [a["name"] for a in miqd.algorithms()]
ARRAYS = ("cells", "solutions", "fitnesses", "descriptors", "centroids")


def flags(**extra):
    out = dict(TINY_RUN, threads=1, pictures="none", **extra)
    return [f"--{k.replace('_', '-')}={v}" for k, v in out.items()]


def untimed(path):
    """metrics.csv without its timing columns (the first time_ column on)."""
    lines = open(path).read().splitlines()
    cut = lines[0].split(",").index(next(c for c in lines[0].split(",") if c.startswith("time_")))
    return [line.split(",")[:cut] for line in lines]


@pytest.mark.parametrize("name", ALIASES)
def test_run_writes_miqd_runs_folder(name, miqd_run, tmp_path):
    """miqd.run and miqd-run with the same flags: identical archives and metrics."""
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"params": TINY_PARAMS}))
    subprocess.run([miqd_run, *flags(algo=name, iterations=2), f"--config={config}", f"--out={tmp_path / 'cli'}"],
                   check=True, capture_output=True)
    run = miqd.run(algo=name, iterations=2, out=tmp_path / "py", params=TINY_PARAMS, threads=1, pictures="none",
                   **{k: v for k, v in TINY_RUN.items()})
    assert isinstance(run, miqd.Run) and run.folder == str(tmp_path / "py")
    cli = miqd.open_run(tmp_path / "cli")
    for key in ARRAYS:
        np.testing.assert_array_equal(run.archive[key], cli.archive[key], err_msg=key)
    assert untimed(tmp_path / "py" / "metrics.csv") == untimed(tmp_path / "cli" / "metrics.csv")
    py_config, cli_config = dict(run.config), dict(cli.config)
    py_config.pop("out"), cli_config.pop("out")
    assert py_config == cli_config


def test_open_run_reads_every_file(tmp_path):
    run = miqd.run(algo="map-elites", iterations=3, out=tmp_path / "r", threads=1, pictures="none", **TINY_RUN)
    metrics = run.metrics
    assert metrics["iteration"].tolist() == [0, 1, 2, 3]
    assert metrics["evaluations"].tolist() == [12, 18, 24, 30]
    raw = np.loadtxt(tmp_path / "r" / "metrics.csv", delimiter=",", skiprows=1)
    header = open(tmp_path / "r" / "metrics.csv").readline().strip().split(",")
    np.testing.assert_array_equal(metrics["qd_score"], raw[:, header.index("qd_score")])
    frame = run.dataframe()
    assert list(frame.columns) == header and len(frame) == 4
    archive = run.archive
    assert archive["info"]["iteration"] == 3
    assert archive["solutions"].shape == (archive["cells"].size, archive["info"]["solution_size"])
    assert run.config["algo"] == "map-elites" and run.config["task"] == "coop-point"


def test_evaluate_replays_the_archive_fitness(tmp_path):
    run = miqd.run(algo="pga-me", iterations=2, out=tmp_path / "r", params=TINY_PARAMS, threads=1,
                   pictures="none", **TINY_RUN)
    archive = run.archive
    for cell in archive["cells"][:5]:
        replay = run.evaluate(int(cell))
        assert replay["cell"] == cell
        assert replay["fitness"] == replay["archive_fitness"] == archive["fitnesses"][cell]
        np.testing.assert_array_equal(replay["descriptor"], archive["descriptors"][cell])
        assert replay["transitions"]["rewards"].sum(dtype=np.float64) == pytest.approx(replay["fitness"], rel=1e-5)
    best = run.evaluate()
    assert best["archive_fitness"] == archive["fitnesses"][archive["cells"]].max()
    with pytest.raises(ValueError, match="holds no elite|empty"):
        run.evaluate(int(np.setdiff1d(np.arange(archive["fitnesses"].size), archive["cells"])[0]))


def test_policy_acts_as_the_numpy_rebuild_of_formats_md(tmp_path):
    """Run.policy(cell) computes the actions formats.md's numpy rebuild computes."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "elite_actions", os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python", "elite_actions.py"))
    rebuild = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rebuild)
    run = miqd.run(algo="map-elites", iterations=1, out=tmp_path / "r", params=TINY_PARAMS, threads=1,
                   pictures="none", **TINY_RUN)
    cell = int(run.archive["cells"][0])
    policy = run.policy(cell)
    team = rebuild.load_team(os.path.realpath(tmp_path / "r" / "archive"), cell)
    env = miqd.make("coop-point", episode_length=16)
    obs, _ = env.reset(seed=3)
    actions = policy.act(obs)
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_allclose(actions[agent], rebuild.act(team[i], obs[agent]), rtol=1e-5, atol=1e-6)


def test_run_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="unknown algorithm 'nope'"):
        miqd.run(algo="nope", task="coop-point", iterations=1, out=tmp_path / "a")
    with pytest.raises(ValueError, match="--batch"):
        miqd.run(algo="map-elites", task="coop-point", iterations=1, batch=0, out=tmp_path / "b")
    with pytest.raises(TypeError, match="unexpected keyword"):
        miqd.run(algo="map-elites", task="coop-point", iteratons=1)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    with pytest.raises(ValueError, match="open_run: .* no config.json"):
        miqd.open_run(tmp_path)


SCRIPT = """
import os, signal, sys, time, miqd
try:
    miqd.run(algo="map-elites", iterations=100000, out=sys.argv[1], threads=1, pictures="none",
             checkpoint_every=0, task="coop-point", seed=5, batch=6, init_teams=12, episode_length=16)
except KeyboardInterrupt as e:
    print("KeyboardInterrupt:", e)
# The interpreter's own SIGINT handling is back: a second Ctrl-C is Python's again.
try:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(5)
except KeyboardInterrupt:
    sys.exit(7)
"""


def test_ctrl_c_checkpoints_and_raises_keyboard_interrupt(tmp_path):
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ)
    deadline = time.time() + 60
    while time.time() < deadline:
        if (out / "metrics.csv").exists() and len(open(out / "metrics.csv").readlines()) > 5:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 7, stderr
    assert "resume=True" in stdout
    reached = miqd.Algorithm.resume(str(out)).iteration
    assert reached >= 4
    rows = open(out / "metrics.csv").read().splitlines()
    assert len(rows) == reached + 2  # header, iteration 0 .. reached
