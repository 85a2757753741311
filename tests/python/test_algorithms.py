"""miqd.Algorithm: every alias of miqd-run --list, stepped, asked and told, saved and loaded."""
import json
import subprocess
import sys

import numpy as np
import pytest

import miqd
from conftest import TINY_PARAMS, TINY_RUN

ALIASES = [a["name"] for a in miqd.algorithms()]


def make(name, **overrides):
    kwargs = dict(TINY_RUN, params=TINY_PARAMS, threads=1)
    kwargs.update(overrides)
    return miqd.Algorithm(name, **kwargs)


def test_version_is_miqd_runs(miqd_run):
    out = subprocess.run([miqd_run, "--version"], capture_output=True, text=True, check=True).stdout
    assert out.strip() == f"miqd-run (miqd {miqd.__version__}, commit {miqd.commit})"


def test_algorithms_are_miqd_runs_list(miqd_run):
    listed = subprocess.run([miqd_run, "--list"], capture_output=True, text=True, check=True).stdout
    section = listed.split("algorithms:")[1]
    names = [line.split()[0] for line in section.strip().splitlines()]
    assert names == ALIASES
    assert len(ALIASES) == 9  # 4 baselines + DCRL-ME, MIQD and its 3 ablations


def test_default_params_are_the_config_files():
    params = miqd.default_params()
    # the same object config.json holds, every emitter's parameters in it
    assert set(params) >= {"loop", "ga", "pg", "dcg", "dcrl", "miqd", "cem"}
    assert params["loop"]["actor_hidden"] == [64, 64]
    config = miqd.default_config()
    assert int(config["episode-length"]) == 250 and config["algo"] == "map-elites"


@pytest.mark.parametrize("name", ALIASES)
def test_ask_evaluate_tell_is_step(name):
    """ask() + evaluate() + tell() is step(): the same archive, iteration by iteration."""
    stepped, told = make(name), make(name)
    for _ in range(3):  # the initialisation, then two iterations
        row = stepped.step() if stepped.iteration or stepped.evaluations else stepped.initialise()
        request = told.ask()
        assert request["teams"].shape == (12 if request["iteration"] == 0 else 6, told.team_size)
        assert request["teams"].dtype == np.float32
        told_row = told.tell(told.evaluate())
        for column in row:
            if not column.startswith("time_") and column != "seconds":
                np.testing.assert_equal(told_row[column], row[column], err_msg=column)
    for key in ("cells", "fitness", "descriptors", "solutions"):
        np.testing.assert_array_equal(stepped.archive[key], told.archive[key])


def test_step_rows_are_metrics_rows():
    algo = make("pga-me")
    first = algo.step()  # initialises first
    assert algo.iteration == 1 and first["iteration"] == 1
    history = algo.history
    assert [r["iteration"] for r in history] == [0, 1]
    assert history[-1]["qd_score"] == algo.metrics["qd_score"]
    assert history[0]["evaluations"] == 12 and history[1]["evaluations"] == 18
    # per emitter: genetic, then policy gradient (PGA-ME), 3 + 3 of 6
    assert first["emitter0_offspring"] + first["emitter1_offspring"] == 6
    assert np.isfinite(first["emitter1_critic_loss"]) and np.isnan(first["emitter0_critic_loss"])


def test_tell_checks_the_results():
    algo = make("pga-me")
    with pytest.raises(RuntimeError, match="no batch is pending"):
        algo.tell({"fitness": np.zeros(12), "descriptors": np.zeros((12, 2))})
    algo.ask()
    with pytest.raises(ValueError, match=r"results\['fitness'\] must have shape \(12,\)"):
        algo.tell({"fitness": np.zeros(3), "descriptors": np.zeros((12, 2))})
    with pytest.raises(ValueError, match="needs 'transitions'"):
        algo.tell({"fitness": np.zeros(12), "descriptors": np.zeros((12, 2))})
    with pytest.raises(RuntimeError, match="tell\\(\\) its results first"):
        algo.step()
    # nothing was inserted: the batch is still pending and can be told
    assert algo.pending and algo.archive["cells"].size == 0
    algo.tell(algo.evaluate())
    assert not algo.pending and algo.archive["cells"].size > 0


def test_tell_takes_results_computed_elsewhere():
    """Results from Python enter the archive as given (MAP-Elites needs no transitions)."""
    algo = make("map-elites")
    request = algo.ask()
    assert request["transitions"] is False
    n = request["teams"].shape[0]
    fitness = np.arange(n, dtype=np.float64)
    descriptors = np.full((n, 2), 0.51, dtype=np.float32)  # all into one cell: the best wins
    descriptors[0] = (0.01, 0.01)
    algo.tell({"fitness": fitness, "descriptors": descriptors})
    archive = algo.archive
    assert archive["cells"].size == 2
    best = np.argmax(archive["fitness"])
    assert archive["fitness"][best] == n - 1
    np.testing.assert_array_equal(archive["solutions"][best], request["teams"][n - 1])


def test_bad_arguments_name_what_is_wrong():
    with pytest.raises(ValueError, match="unknown algorithm 'nope'"):
        miqd.Algorithm("nope", task="coop-point")
    with pytest.raises(ValueError, match="unknown task 'nope'"):
        miqd.Algorithm("miqd", task="nope")
    with pytest.raises(TypeError, match="unexpected keyword argument 'iterations'"):
        miqd.Algorithm("miqd", task="coop-point", iterations=3)
    with pytest.raises(ValueError, match=r"params.miqd: unknown key 'mi_wieght'"):
        miqd.Algorithm("miqd", task="coop-point", params={"miqd": {"mi_wieght": 1}})
    with pytest.raises(ValueError, match="--config|batch"):
        miqd.Algorithm("miqd", task="coop-point", batch=0)


def test_save_load_continues_exactly(tmp_path):
    a = make("miqd")
    for _ in range(2):
        a.step()
    a.save(str(tmp_path / "ck.bin"))
    b = make("miqd")
    b.load(str(tmp_path / "ck.bin"))
    assert b.iteration == 2
    np.testing.assert_equal(b.history, a.history)  # NaN where an emitter has no critic
    a.step()
    b.step()
    np.testing.assert_array_equal(a.archive["solutions"], b.archive["solutions"])
    assert a.metrics == b.metrics
    other = make("miqd", seed=6)
    with pytest.raises(ValueError, match="belongs to a different run"):
        other.load(str(tmp_path / "ck.bin"))
    (tmp_path / "bad.bin").write_bytes((tmp_path / "ck.bin").read_bytes()[:100])
    with pytest.raises(ValueError):
        make("miqd").load(str(tmp_path / "bad.bin"))


def test_resume_continues_a_miqd_run_folder(miqd_run, tmp_path):
    """Algorithm.resume(folder) after 2 iterations, stepped once, is the 3-iteration run."""
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"params": TINY_PARAMS}))
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in TINY_RUN.items()] + \
        ["--algo=qd-pg", "--threads=1", "--pictures=none", f"--config={config}"]
    subprocess.run([miqd_run, *flags, "--iterations=2", f"--out={tmp_path / 'two'}"], check=True,
                   capture_output=True)
    subprocess.run([miqd_run, *flags, "--iterations=3", f"--out={tmp_path / 'three'}"], check=True,
                   capture_output=True)
    algo = miqd.Algorithm.resume(str(tmp_path / "two"))
    assert algo.iteration == 2
    algo.step()
    three = miqd.open_run(tmp_path / "three").archive
    np.testing.assert_array_equal(algo.archive["cells"], three["cells"])
    np.testing.assert_array_equal(algo.archive["solutions"], three["solutions"])
    np.testing.assert_array_equal(algo.archive["fitness"], three["fitnesses"][three["cells"]])


def test_ctrl_c_during_step_is_raised_after_the_iteration():
    """The GIL is released during step(): Ctrl-C lands in Python once the iteration is done."""
    code = """
import os, signal, threading, time, miqd
algo = miqd.Algorithm("map-elites", task="coop-point", batch=400, init_teams=8, episode_length=200)
algo.initialise()
threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
start = time.perf_counter()
try:
    algo.step()
    print("not interrupted")
except KeyboardInterrupt:
    print(f"interrupted at iteration {algo.iteration}, pending {algo.pending}, "
          f"after {time.perf_counter() - start:.2f} s")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.startswith("interrupted at iteration 1, pending False"), out
    assert float(out.split("after ")[1].split(" s")[0]) > 0.1  # the step ran past the signal
