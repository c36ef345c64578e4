"""Files that ship inside the package (package data): link traces and checkpoint sets.

Layout (under ``teleop_sim/data/``, installed with the package by ``pip install .``)::

    traces/SOURCE.md                      origin, licences and format of the traces
    traces/mahimahi/*.{up,down}           mahimahi cellular traces (GPL-3+), COPYING.GPL-3, SHA256SUMS
    traces/indigo/*                       Pantheon/Indigo traces (Apache-2.0 / GPL-3+), COPYING.Apache-2.0,
                                          SHA256SUMS
    checkpoints/<set>/{method}-{category}.pt   a checkpoint set, with each model's .log.csv / .log.json
    checkpoints/<set>/train_all.sh             the command that made the set

The paths are found with :mod:`importlib.resources`, so they hold for an editable checkout and for
an installed wheel alike; nothing here depends on the working directory or on files beside the
repository. The asset library needs no data: it is built from its seed
(:func:`teleop_sim.world.asset_library.build_asset_database`).
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

#: Checkpoint sets shipped with the package -> what the models were trained on.
CHECKPOINT_SETS: dict[str, str] = {
    "oracle": "procedural rooms with the oracle robot's input noise (inc3d.train.augment defaults)",
}

#: The set the evaluator and ``teleop-sim run`` use unless told otherwise.
DEFAULT_CHECKPOINT_SET = "oracle"


class PackageDataError(RuntimeError):
    """Package data that cannot be found (a broken or unusual install)."""


def data_dir() -> Path:
    """``teleop_sim/data`` of the imported package, as a filesystem path."""
    root = importlib.resources.files("teleop_sim") / "data"
    if not isinstance(root, Path):  # e.g. a zip import: the traces must be real files
        raise PackageDataError(f"teleop_sim's package data is not on the filesystem ({root!r}); "
                               "install the package as a directory (pip install .)")
    if not root.is_dir():
        raise PackageDataError(f"teleop_sim's package data directory {root} is missing; reinstall the package")
    return root


def packaged_traces_dir() -> Path:
    """Directory holding ``mahimahi/`` and ``indigo/`` (names of :data:`teleop_sim.link.traces.TRACE_NAMES`)."""
    return data_dir() / "traces"


def checkpoint_dir(set_name: str = DEFAULT_CHECKPOINT_SET) -> Path:
    """Directory of a shipped checkpoint set (``{method}-{category}.pt`` files).

    Raises:
        ValueError: ``set_name`` is not in :data:`CHECKPOINT_SETS`.
    """
    if set_name not in CHECKPOINT_SETS:
        raise ValueError(f"unknown checkpoint set {set_name!r}; expected one of: {', '.join(CHECKPOINT_SETS)}")
    return data_dir() / "checkpoints" / set_name
