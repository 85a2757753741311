"""A task written in Python, evaluated through ask()/tell(), gives exactly the run step() gives.

examples/python/own_simulator.py rewrites env::CoopPoint in numpy from its documented
dynamics (include/miqd/env/coop_point.hpp): the state in float64, rounded to float32 where
agents see it. Each episode draws from Algorithm.ask()'s streams as the library's rollout
does, so the Python run and the C++ run must agree bit for bit: every metrics row and the
whole archive. The example itself is run as a script too.
"""
import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest

import miqd
from conftest import TINY_PARAMS, TINY_RUN, PyRng

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python", "own_simulator.py")
_spec = importlib.util.spec_from_file_location("own_simulator", EXAMPLE)
own_simulator = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(own_simulator)
evaluate_in_python = own_simulator.evaluate


def params_with_noise(noise):
    params = {k: dict(v) for k, v in TINY_PARAMS.items()}
    params["loop"]["action_noise"] = noise
    return params


@pytest.mark.parametrize("name, noise", [("map-elites", 0.0), ("pga-me", 0.2), ("miqd", 0.0)])
def test_python_task_gives_the_cpp_run(name, noise):
    kwargs = dict(TINY_RUN, params=params_with_noise(noise), threads=1)
    stepped, told = miqd.Algorithm(name, **kwargs), miqd.Algorithm(name, **kwargs)
    hidden = told.layout["hidden"]
    rows = [stepped.initialise()] + [stepped.step() for _ in range(3)]
    for row in rows:
        request = told.ask()
        assert request["action_noise"] == noise
        told_row = told.tell(evaluate_in_python(request, hidden))
        for column in row:
            if not column.startswith("time_") and column != "seconds":
                np.testing.assert_equal(told_row[column], row[column], err_msg=column)  # NaN: no critic
    for key in ("cells", "fitness", "descriptors", "solutions"):
        np.testing.assert_array_equal(told.archive[key], stepped.archive[key], err_msg=key)


def test_python_episodes_are_the_cpp_evaluation():
    """Episode by episode, the numpy task's results are Algorithm.evaluate()'s, transitions included."""
    algo = miqd.Algorithm("pga-me", **dict(TINY_RUN, params=params_with_noise(0.3), threads=1))
    request = algo.ask()
    mine, theirs = evaluate_in_python(request, algo.layout["hidden"]), algo.evaluate()
    np.testing.assert_array_equal(mine["fitness"], theirs["fitness"])
    np.testing.assert_array_equal(mine["descriptors"], theirs["descriptors"])
    for a, b in zip(mine["transitions"], theirs["transitions"]):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_env_reset_takes_the_request_streams():
    """The C++ task stepped from Python with a request's stream is the loop's own episode."""
    algo = miqd.Algorithm("map-elites", **dict(TINY_RUN, params=TINY_PARAMS, threads=1))
    request = algo.ask()
    results = algo.evaluate()
    env = miqd.make("coop-point", episode_length=request["episode_length"])
    for j in (0, 5):
        policy = env.policy(request["teams"][j], algo.layout["hidden"])
        obs, _ = env.reset(seed=request["streams"].split(j))
        total, done = 0.0, False
        while not done:
            obs, rewards, terminations, truncations, _ = env.step(policy.act(obs))
            total += rewards["agent_0"]
            done = any(terminations.values()) or any(truncations.values())
        assert total == results["fitness"][j]


def test_rng_is_the_library_stream():
    """miqd.Rng against the pure-Python definition of the stream (conftest.PyRng)."""
    for seed, stream in ((0, None), (7, None), (2**64 - 1, None), (3, 0), (3, 1), (123456789, 2**63)):
        mine = miqd.Rng(seed) if stream is None else miqd.Rng(seed, stream)
        truth = PyRng(seed, stream)
        assert mine.state == tuple(truth.s)
        assert [mine.bits() for _ in range(4)] == [truth.next() for _ in range(4)]
        for key in (0, 1, 2**64 - 1):
            assert mine.split(key).state == tuple(truth.split(key).s)
        assert list(mine.uniform(-0.05, 0.05, size=3)) == [truth.uniform(-0.05, 0.05) for _ in range(3)]
        assert [mine.integers(7) for _ in range(3)] == [truth.uniform_int(7) for _ in range(3)]
    # split() does not advance; equal keys give equal children, distinct keys distinct ones
    rng = miqd.Rng(7)
    before = rng.state
    assert rng.split(3) == rng.split(3) and rng.split(3) != rng.split(4) and rng.state == before
    # normal() is Box-Muller on two uniforms of the stream
    a, b = miqd.Rng(5), PyRng(5)
    for _ in range(3):
        u1, u2 = 1.0 - b.uniform(), b.uniform()
        assert a.normal() == pytest.approx(np.sqrt(-2 * np.log(u1)) * np.cos(2 * np.pi * u2), rel=1e-14)
    z = miqd.Rng(9).normal(2.0, 0.5, size=40000)
    assert abs(z.mean() - 2.0) < 0.01 and abs(z.std() - 0.5) < 0.01
    # copies, pickles and assigned states are the same stream
    import copy
    import pickle
    c, d = rng.copy(), pickle.loads(pickle.dumps(rng))
    e = miqd.Rng()
    e.state = rng.state
    f = copy.deepcopy(rng)
    draws = rng.uniform(size=4).tolist()
    for other in (c, d, e, f):
        assert other.uniform(size=4).tolist() == draws


def test_the_example_runs_as_a_script():
    out = subprocess.run([sys.executable, EXAMPLE, "--algo", "pga-me", "--iterations", "2", "--batch", "4",
                          "--episode-length", "12", "--params", __import__("json").dumps(TINY_PARAMS)],
                         capture_output=True, text=True, check=True).stdout
    assert out.count("= step()") == 3 and "archive is the C++ task's: True" in out


def test_rng_refuses_bad_input():
    with pytest.raises(ValueError, match="seed must be in"):
        miqd.Rng(-1)
    with pytest.raises(TypeError, match="seed must be an integer"):
        miqd.Rng(1.5)
    with pytest.raises(ValueError, match="n must be positive"):
        miqd.Rng(1).integers(0)
    with pytest.raises(ValueError, match="all-zero"):
        miqd.Rng().state = (0, 0, 0, 0)
    with pytest.raises(ValueError, match="4 unsigned"):
        miqd.Rng().state = (1, 2)
