"""miqd: quality-diversity multi-agent reinforcement learning, from Python.

The same C++ as the miqd-run program (the extension module ``miqd._miqd``), so that a run
started here is bit for bit the run miqd-run gives with the same settings:

- ``miqd.tasks()``, ``miqd.make(name)``: the tasks, as parallel multi-agent environments;
- ``miqd.GridArchive``, ``miqd.CvtArchive``: the archives, with batch inserts of numpy arrays;
- ``miqd.Algorithm(name, task=...)``: every algorithm of ``miqd-run --list``, one iteration
  at a time (``step()``), or with the batch evaluated by the caller (``ask()``/``tell()``);
- ``miqd.run(...)``: a whole run into a run folder, as ``miqd-run`` writes it;
- ``miqd.open_run(folder)``: a run folder's config, metrics, archive and elites.

docs/pages/python.md is the guide.
"""

from ._miqd import __version__, commit  # noqa: F401
from ._miqd import *  # noqa: F401,F403  (the module's public names)
from .runs import Run, open_run, run  # noqa: F401
