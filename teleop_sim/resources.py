"""Files that ship inside the package (package data): link traces and checkpoint sets.

Layout (under ``teleop_sim/data/``, installed with the package by ``pip install .``)::

    traces/SOURCE.md                      origin, licences and format of the traces
    traces/mahimahi/*.{up,down}           mahimahi cellular traces (GPL-3+), COPYING.GPL-3, SHA256SUMS
    traces/indigo/*                       Pantheon/Indigo traces (Apache-2.0 / GPL-3+), COPYING.Apache-2.0,
                                          SHA256SUMS
    checkpoints/<set>/{method}-{category}.pt   a checkpoint set, with each model's .log.csv / .log.json
    checkpoints/<set>/train_all.sh             the command that made the set

Checkpoint sets (:data:`CHECKPOINT_SETS`, set name -> the perception mode its models were trained
for): ``oracle`` (``checkpoints/oracle``: trained on Gaussian-perturbed ground truth, what the
oracle robot sends) and ``rendered`` (``checkpoints/rendered``: trained on sessions perceived by
the rendered robot, Algorithm 2). The evaluator uses the set of a log's perception mode
(:func:`checkpoint_set_for`). A set's directory may be absent (a build without it, or an
environment override pointing nowhere): :func:`require_checkpoint_set` says so in one line. The environment variable
``TELEOP_SIM_CHECKPOINTS_<SET>`` (e.g. ``TELEOP_SIM_CHECKPOINTS_RENDERED=/data/my-rendered-set``)
points one set at another directory (a set trained elsewhere; the tests).

The paths are found with :mod:`importlib.resources`, so they hold for an editable checkout and for
an installed wheel alike; nothing here depends on the working directory or on files beside the
repository. The asset library needs no data: it is built from its seed
(:func:`teleop_sim.world.asset_library.build_asset_database`).
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

#: Checkpoint sets of the package: set name -> the perception mode (``teleop_sim.log.topics.
#: PERCEPTION_MODES``) its models were trained for, which is the checkpoints' metadata
#: ``perception`` (:func:`inc3d.train.checkpoint.checkpoint_perception`). Directory:
#: ``checkpoints/<set name>``.
CHECKPOINT_SETS: dict[str, str] = {
    "oracle": "oracle",
    "rendered": "rendered",
}

#: The set of a session without perception metadata (an oracle log) and of ``checkpoint_dir()``.
DEFAULT_CHECKPOINT_SET = "oracle"

#: ``TELEOP_SIM_CHECKPOINTS_<SET>``: the directory of set ``<set>`` instead of the packaged one.
CHECKPOINT_SET_ENV_PREFIX = "TELEOP_SIM_CHECKPOINTS_"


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


class CheckpointSetMissing(ValueError):
    """A registered checkpoint set whose directory does not exist (not trained or not installed)."""


def checkpoint_dir(set_name: str = DEFAULT_CHECKPOINT_SET) -> Path:
    """Directory of a checkpoint set (``{method}-{category}.pt`` files); it may not exist yet
    (:func:`require_checkpoint_set` checks). ``TELEOP_SIM_CHECKPOINTS_<SET>`` overrides it.

    Raises:
        ValueError: ``set_name`` is not in :data:`CHECKPOINT_SETS`.
    """
    if set_name not in CHECKPOINT_SETS:
        raise ValueError(f"unknown checkpoint set {set_name!r}; expected one of: {', '.join(CHECKPOINT_SETS)}")
    override = os.environ.get(CHECKPOINT_SET_ENV_PREFIX + set_name.upper())
    if override:
        return Path(override).expanduser()
    return data_dir() / "checkpoints" / set_name


def require_checkpoint_set(set_name: str) -> Path:
    """:func:`checkpoint_dir` of a set that must exist.

    Raises:
        CheckpointSetMissing: its directory is absent (one line naming the set and the directory).
    """
    d = checkpoint_dir(set_name)
    if not d.is_dir():
        env = CHECKPOINT_SET_ENV_PREFIX + set_name.upper()
        raise CheckpointSetMissing(
            f"checkpoint set {set_name!r} (models trained for the {CHECKPOINT_SETS[set_name]} robot) is not "
            f"installed: no directory {d}; train it (docs/model.md), point {env} at it, or pass --checkpoints DIR")
    return d


def checkpoint_set_for(perception: str) -> str:
    """The set whose models were trained for a perception mode (``rendered`` -> ``rendered``).

    Raises:
        ValueError: no set was trained for ``perception``.
    """
    for name, mode in CHECKPOINT_SETS.items():
        if mode == perception:
            return name
    raise ValueError(f"no checkpoint set for perception {perception!r}; expected one of: "
                     f"{', '.join(sorted(set(CHECKPOINT_SETS.values())))}")


def checkpoint_set_dirs() -> dict[str, str]:
    """Every set's directory (absolute; present or not), set name -> path, as resolved in this
    process (the evaluator resolves them on the client and sends them to the workers)."""
    return {name: os.path.abspath(checkpoint_dir(name)) for name in CHECKPOINT_SETS}


def checkpoint_set_of_dir(directory: str | os.PathLike, sets: dict[str, str] | None = None) -> str | None:
    """The set name whose directory ``directory`` is (same file after resolving links), else None."""
    sets = checkpoint_set_dirs() if sets is None else sets
    try:
        target = Path(directory).resolve()
    except OSError:
        return None
    for name, d in sets.items():
        try:
            if Path(d).resolve() == target:
                return name
        except OSError:
            continue
    return None
