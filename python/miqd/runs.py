"""Run folders: writing one (``miqd.run``) and reading one (``miqd.open_run``).

A run folder is what ``miqd-run`` writes (docs/pages/formats.md): config.json, metrics.csv,
checkpoint.bin and the archive as numpy files. ``miqd.run`` writes it with miqd-run's own
program, compiled into this package, so that the same arguments give the same folder.
"""

import json
import os
import tempfile

import numpy as np

from . import _miqd

# miqd-run's flags that miqd.run() takes as keyword arguments (underscores for dashes).
_FLAGS = ("task", "algo", "seed", "iterations", "batch", "init_teams", "episode_length", "threads",
          "archive", "out", "checkpoint_every", "pictures")


def _command_line(kwargs, resume, force, config):
    args = []
    for key in _FLAGS:
        value = kwargs.pop(key, None)
        if value is None:
            continue
        if isinstance(value, bool):
            raise TypeError(f"miqd.run: {key} must be a number or a string, got {value!r}")
        args += ["--" + key.replace("_", "-"), str(os.fspath(value) if key == "out" else value)]
    if kwargs:
        raise TypeError("miqd.run: unexpected keyword argument(s) " + ", ".join(sorted(kwargs)) +
                        "; accepted: " + ", ".join(_FLAGS) + ", params, config, resume, force")
    if config is not None:
        args += ["--config", os.fspath(config)]
    if resume:
        args.append("--resume")
    if force:
        args.append("--force")
    return args


def run(task=None, algo=None, iterations=None, out=None, *, params=None, config=None, resume=False,
        force=False, **flags):
    """Trains one run into a run folder, as ``miqd-run`` does with the same flags.

    Arguments are miqd-run's flags (underscores for dashes): ``task``, ``algo``, ``iterations``,
    ``out``, and ``seed``, ``batch``, ``init_teams``, ``episode_length``, ``threads``, ``archive``,
    ``checkpoint_every``, ``pictures``; ``config`` a config file; ``params`` the config's
    "params" object (a dict of the hyper-parameters it changes, ``miqd.default_params()`` lists
    them); ``resume=True`` continues the folder ``out`` from its last checkpoint; ``force=True``
    overwrites a finished run there. Without ``out`` the run gets a new folder under runs/.

    The progress bar is drawn on stderr when it is a terminal. Ctrl-C finishes the current
    iteration, writes a checkpoint and raises KeyboardInterrupt (``run(out=..., resume=True)``
    continues it); a second Ctrl-C ends the process at once, as in miqd-run.

    Returns the folder as a :class:`Run`. Raises ValueError for a bad argument (with
    miqd-run's message) and RuntimeError when the run fails (its message is printed on
    stderr, as miqd-run prints it).
    """
    flags = dict(flags, task=task, algo=algo, iterations=iterations, out=out)
    config_file = None
    try:
        if params is not None:
            if config is not None:
                raise ValueError("miqd.run: give params or config, not both (a config file holds its params)")
            with tempfile.NamedTemporaryFile("w", suffix=".json", prefix="miqd-params-", delete=False) as f:
                json.dump({"params": params}, f)
                config_file = f.name
            config = config_file
        args = _command_line(flags, resume, force, config)
        folder = _miqd._parse_run(args)  # the program's own checks, raised as ValueError
        status = _miqd._run_program(args)
    finally:
        if config_file is not None:
            os.unlink(config_file)
    if status == 130:
        raise KeyboardInterrupt(f"miqd.run: stopped after an iteration; continue with miqd.run(out={folder!r}, "
                                "resume=True)")
    if status in (138, 143):
        raise RuntimeError(f"miqd.run: stopped by a signal ({status - 128}); the checkpoint in {folder} continues it")
    if status == 2:
        raise ValueError("miqd.run: the run was refused (its reason is printed above)")
    if status != 0:
        raise RuntimeError(f"miqd.run: the run failed with status {status} (its reason is printed above)")
    return open_run(_miqd._last_run_folder() or folder)


class Run:
    """A run folder written by ``miqd-run`` or ``miqd.run``, read as numpy arrays.

    ``config`` (config.json as a dict), ``metrics`` (metrics.csv as a numpy structured array,
    one record per iteration; ``dataframe()`` as a pandas DataFrame), ``archive`` (the archive's
    arrays of one generation, as formats.md describes), ``policy(cell)`` (the elite's team, its
    actions computed in C++) and ``evaluate(cell)`` (its episode replayed).
    """

    def __init__(self, folder):
        self.folder = os.fspath(folder)
        path = os.path.join(self.folder, "config.json")
        if not os.path.isfile(path):
            raise ValueError(f"open_run: '{self.folder}' holds no config.json (not a run folder)")
        with open(path) as f:
            self.config = json.load(f)

    def __repr__(self):
        return f"Run({self.folder!r}: {self.config.get('algo')} on {self.config.get('task')})"

    @property
    def metrics(self):
        """metrics.csv as a numpy structured array: one record per iteration (iteration 0 is the
        initialisation), the columns by name (``run.metrics["qd_score"]``); empty fields are NaN."""
        path = os.path.join(self.folder, "metrics.csv")
        if not os.path.isfile(path):
            raise ValueError(f"Run.metrics: '{self.folder}' holds no metrics.csv yet")
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8",
                             missing_values="", filling_values=np.nan)
        return np.atleast_1d(data)

    def dataframe(self):
        """metrics.csv as a pandas DataFrame (pandas must be installed: Debian's python3-pandas)."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError("Run.dataframe needs pandas (Debian: apt-get install python3-pandas); "
                              "Run.metrics gives the same table as a numpy array") from e
        return pandas.read_csv(os.path.join(self.folder, "metrics.csv"))

    @property
    def archive(self):
        """The archive of the last checkpoint: a dict of the arrays of one generation (the link
        ``archive`` resolved once, so that every array is of the same iteration): cells,
        solutions, fitnesses, descriptors, centroids, and 'info' (archive.json)."""
        link = os.path.join(self.folder, "archive")
        if not os.path.exists(link):
            raise ValueError(f"Run.archive: '{self.folder}' holds no archive yet (written with the first checkpoint)")
        generation = os.path.realpath(link)
        out = {}
        for name in ("cells", "solutions", "fitnesses", "descriptors", "centroids"):
            out[name] = np.load(os.path.join(generation, name + ".npy"))
        with open(os.path.join(generation, "archive.json")) as f:
            out["info"] = json.load(f)
        return out

    def _elite(self, cell):
        archive = self.archive
        cells = archive["cells"]
        if len(cells) == 0:
            raise ValueError(f"Run: the archive of '{self.folder}' is empty")
        if cell is None:
            cell = int(cells[np.argmax(archive["fitnesses"][cells])])
        rows = np.nonzero(cells == cell)[0]
        if len(rows) == 0:
            raise ValueError(f"Run: cell {cell} holds no elite (occupied: {len(cells)} of "
                             f"{len(archive['fitnesses'])} cells; archive['cells'] lists them)")
        return cell, archive["solutions"][rows[0]], archive

    def policy(self, cell=None):
        """The team of cell ``cell`` (default: the fittest elite) as a miqd.TeamPolicy whose
        ``act(observations)`` computes the agents' actions in C++, exactly as the run's
        episodes did."""
        cell, solution, archive = self._elite(cell)
        env = _miqd.make(self.config["task"], episode_length=int(self.config["episode-length"]))
        hidden = [agent["sizes"][1:-1] for agent in archive["info"]["team"]["agents"]][0]
        return _miqd.TeamPolicy(env, solution, hidden=tuple(hidden))

    def evaluate(self, cell=None, seed=None, episode_length=None):
        """Replays the elite of ``cell`` (default: the fittest) as ``miqd-run evaluate`` does: with
        the stream the run evaluated it with, so that the return equals its archive fitness,
        unless ``seed`` asks for another episode. Returns a dict: cell, fitness (the replay's
        return), archive_fitness, descriptor, steps, iteration and batch_index (the evaluation
        that put it there) and transitions (per-step arrays)."""
        return _miqd._evaluate_run(self.folder, cell, seed, episode_length)


def open_run(folder):
    """The run folder ``folder`` as a :class:`Run`."""
    return Run(folder)
