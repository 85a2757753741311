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


class PyRng:
    """miqd::Rng in pure Python, from its documented definition: SplitMix64 seeding,
    xoshiro256**, split() by SplitMix64's mixer, 53-bit uniforms, Lemire's bounded draw."""
    M = (1 << 64) - 1

    def __init__(self, seed, stream=None):
        if stream is not None:
            seed = self.mix(seed) ^ self.mix((stream + 0x632BE59BD9B4E019) & self.M)
        self.s, x = [], seed
        for _ in range(4):
            x = (x + 0x9E3779B97F4A7C15) & self.M
            self.s.append(self.mix(x))

    @classmethod
    def mix(cls, z):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & cls.M
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & cls.M
        return z ^ (z >> 31)

    @classmethod
    def rotl(cls, x, k):
        return ((x << k) | (x >> (64 - k))) & cls.M

    def next(self):
        s = self.s
        result = (self.rotl((s[1] * 5) & self.M, 7) * 9) & self.M
        t = (s[1] << 17) & self.M
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = self.rotl(s[3], 45)
        return result

    def split(self, key):
        h = self.mix((key + 0x9E3779B97F4A7C15) & self.M)
        for word in self.s:
            h = self.mix(h ^ word)
        return PyRng(h)

    def uniform(self, low=0.0, high=1.0):
        return low + (high - low) * ((self.next() >> 11) * 2.0 ** -53)

    def uniform_int(self, n):
        m = self.next() * n
        if (m & self.M) < n:
            threshold = ((1 << 64) - n) % n
            while (m & self.M) < threshold:
                m = self.next() * n
        return m >> 64
