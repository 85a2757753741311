"""pytest set-up for the Python package's tests (tests/python/test_*.py).

CTest runs them with PYTHONPATH naming the build's package folder (<build>/python) and
MIQD_RUN naming the miqd-run program of the same build.
"""
import os
import shutil

import pytest

# Tiny critics and MINE for the gradient algorithms: the tests check the machinery (the same
# numbers from Python as from miqd-run), not the learning.
_TINY_PG = {"steps": 3, "batch_size": 16}
_TINY_CRITIC = {"critic_steps": 4, "batch_size": 16, "critic": {"hidden_sizes": [16, 16]},
                "policy_gradient": _TINY_PG}
TINY_PARAMS = {
    "loop": {"actor_hidden": [8]},
    "pg": dict(_TINY_CRITIC),
    "dcg": dict(_TINY_CRITIC),
    "dcrl": dict(_TINY_CRITIC),
    "miqd": {"critic_steps": 4, "batch_size": 16, "policy_gradient": _TINY_PG,
             "critic": {"hidden_sizes": [16, 16]}, "mine": {"hidden": [16, 16]}},
}
# A short run on the cheap task, as keyword arguments of Algorithm() and flags of miqd-run.
TINY_RUN = {"task": "coop-point", "seed": 5, "batch": 6, "init_teams": 12, "episode_length": 16}


@pytest.fixture(scope="session")
def miqd_run():
    """The miqd-run program of this build."""
    path = os.environ.get("MIQD_RUN") or shutil.which("miqd-run")
    if not path or not os.path.exists(path):
        pytest.skip("MIQD_RUN does not name a miqd-run program")
    return path
