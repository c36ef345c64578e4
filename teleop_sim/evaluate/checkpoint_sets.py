"""Which checkpoints evaluate a log: the set of its perception mode, or the user's own directory.

Every trained checkpoint says which robot it was trained for (its metadata ``perception``,
:func:`inc3d.train.checkpoint.checkpoint_perception`; legacy files without it are oracle
checkpoints), and every log says which robot recorded it (``perception`` metadata ``mode``,
:attr:`teleop_sim.evaluate.session.SessionData.perception_mode`; a log without it is an oracle log).

- Without ``--checkpoints``, each log gets the registered set of its own mode
  (:func:`teleop_sim.resources.checkpoint_set_for`: ``rendered`` logs the ``rendered`` set, oracle
  logs the ``oracle`` set), so one evaluation of logs of both modes uses both sets. The set
  directories are resolved on the client (:func:`teleop_sim.resources.checkpoint_set_dirs`) and
  travel with each unit, so a local worker or a Dask worker opens the same directory.
- With ``--checkpoints DIR`` (or a set name, ``--checkpoints oracle``) every log uses that
  directory, and a checkpoint trained for the other robot than the log's is refused, with a
  message naming both (:func:`perception_mismatch`), unless ``allow_perception_mismatch``
  (``--allow-perception-mismatch``: e.g. the oracle set on rendered logs, to measure what
  training on the robot's own perception is worth). The same check holds in automatic mode (a
  set directory holding a checkpoint of the other robot).

:func:`precheck` runs the checks on the client before any unit (a missing set directory, a
mismatch), reading only the head of each log (:func:`read_log_head`), so that the command
line refuses in one line. Each unit records what it used: ``checkpoint_set`` (the set name, or
the directory for a user's own), ``checkpoint_dir`` and ``checkpoint_perception`` in its session
row (``sessions.parquet``), next to the log's ``perception``; ``summary.json`` lists them under
``checkpoint_sets`` (:func:`checkpoint_set_rows`).
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from teleop_sim.evaluate.session import EvaluationError
from teleop_sim.resources import (CHECKPOINT_SET_ENV_PREFIX, CHECKPOINT_SETS, checkpoint_set_dirs,
                                  checkpoint_set_for, checkpoint_set_of_dir, require_checkpoint_set)

#: The flag that lets checkpoints of the other robot evaluate a log (named in the refusal).
ALLOW_FLAG = "--allow-perception-mismatch"


@dataclass(frozen=True)
class CheckpointChoice:
    """The checkpoints one log is evaluated with.

    Attributes:
        directory: absolute directory of ``{method}-{category}.pt``.
        set_name: the registered set it is (:data:`teleop_sim.resources.CHECKPOINT_SETS`), else
            None (a user's own directory).
        log_perception: the log's perception mode (``oracle`` / ``rendered``).
        explicit: chosen by ``--checkpoints`` (else by the log's mode).
    """

    directory: str
    set_name: str | None
    log_perception: str
    explicit: bool

    @property
    def label(self) -> str:
        """The set name, or the directory of a user's own checkpoints (``checkpoint_set`` column)."""
        return self.set_name or self.directory


def resolve_checkpoints_arg(value: str | os.PathLike | None) -> str | None:
    """``--checkpoints``: a registered set name (``oracle``, ``rendered``; a directory of that name
    is written ``./oracle``) -> that set's directory, which must exist; else the directory as given;
    None -> None (by the logs' perception)."""
    if value is None:
        return None
    text = os.fspath(value)
    if text in CHECKPOINT_SETS and os.sep not in text:
        return str(require_checkpoint_set(text))
    return text


def choose_checkpoints(log_perception: str, explicit_dir: str | None,
                       set_dirs: dict[str, str] | None = None) -> CheckpointChoice:
    """The checkpoints of a log of ``log_perception`` (module docstring).

    Args:
        log_perception: the log's mode.
        explicit_dir: ``--checkpoints`` (absolute), or None.
        set_dirs: set name -> directory as the client resolved them (default: resolved here).

    Raises:
        EvaluationError: automatic mode and no set was trained for ``log_perception``.
    """
    set_dirs = checkpoint_set_dirs() if set_dirs is None else set_dirs
    if explicit_dir is not None:
        return CheckpointChoice(str(explicit_dir), checkpoint_set_of_dir(explicit_dir, set_dirs), log_perception, True)
    try:
        name = checkpoint_set_for(log_perception)
    except ValueError as e:
        raise EvaluationError(str(e)) from None
    return CheckpointChoice(str(set_dirs[name]), name, log_perception, False)


def missing_set(choice: CheckpointChoice, log: str) -> str | None:
    """Why the automatically chosen set cannot be used (its directory is absent), else None."""
    if choice.explicit or Path(choice.directory).is_dir():
        return None
    env = CHECKPOINT_SET_ENV_PREFIX + str(choice.set_name).upper()
    return (f"checkpoint set {choice.set_name!r} (for {choice.log_perception} logs such as {Path(log).name}) is not "
            f"installed: no directory {choice.directory}; train it (docs/model.md), point {env} at it, or pass "
            f"--checkpoints DIR")


def checkpoint_trained_for(path: str | os.PathLike) -> str:
    """The perception mode a checkpoint file was trained for (its metadata; legacy: ``oracle``)."""
    from inc3d.train.checkpoint import CheckpointError, checkpoint_perception, read_checkpoint_meta

    try:
        return checkpoint_perception(read_checkpoint_meta(path), path)
    except CheckpointError as e:
        raise EvaluationError(str(e)) from None


def perception_mismatch(checkpoint: str | os.PathLike, choice: CheckpointChoice, log: str,
                        subject: str | None = None) -> str | None:
    """The refusal of a checkpoint trained for another robot than the log's, else None.

    The message names the checkpoint, the robot it was trained for (and its set), the log (or
    ``subject``, e.g. the sessions of a whole job) and its mode, and the way out (the matching
    set, or :data:`ALLOW_FLAG`).
    """
    trained = checkpoint_trained_for(checkpoint)
    if trained == choice.log_perception:
        return None
    where = f" (set {choice.set_name!r})" if choice.set_name else ""
    try:
        fix = f"use the {checkpoint_set_for(choice.log_perception)!r} set"
    except ValueError:
        fix = f"use checkpoints trained for {choice.log_perception} perception"
    if choice.explicit:
        fix += " (leave out --checkpoints)"
    subject = subject or f"log {Path(log).name}"
    return (f"checkpoint {checkpoint} was trained for the {trained} robot{where}, but {subject} was "
            f"recorded with {choice.log_perception} perception; {fix} or pass {ALLOW_FLAG}")


# -- on the client, before any unit ---------------------------------------------------------------
_U64_LEN = 9  # opcode (1 byte) + record length (uint64 little-endian)


def read_log_head(path: str | os.PathLike) -> dict | None:
    """A log's session metadata (str -> str) from the first records of the file (the session
    metadata record comes right after the header), without reading the rest. None when the head
    cannot be read that way (a damaged or foreign file: the worker, which reads the whole log,
    decides)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Metadata

    from teleop_sim.log.scan import MCAP_MAGIC
    from teleop_sim.log.topics import SESSION_METADATA

    try:
        with open(path, "rb") as fh:
            if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                return None
            for _ in range(64):  # header, schemas, channels: a handful of records
                head = fh.read(_U64_LEN)
                if len(head) < _U64_LEN:
                    return None
                opcode, length = head[0], int.from_bytes(head[1:], "little")
                if opcode in (0x05, 0x06, 0x0F) or length > (64 << 20):  # a message, a chunk, the end
                    return None
                body = fh.read(length)
                if len(body) < length:
                    return None
                if opcode == 0x0C:
                    md = Metadata.read(ReadDataStream(io.BytesIO(body)))
                    if md.name == SESSION_METADATA:
                        return dict(md.metadata)
    except Exception:  # noqa: BLE001 - unreadable here: the worker's full read says what is wrong
        return None
    return None


def head_perception_mode(metadata: dict) -> str:
    """The perception mode a log's raw session metadata gives (none: ``oracle``, as
    :attr:`~teleop_sim.evaluate.session.SessionData.perception_mode`)."""
    raw = metadata.get("perception")
    try:
        mode = json.loads(raw).get("mode") if raw else None
    except (ValueError, AttributeError):
        mode = None
    return str(mode) if mode else "oracle"


def _source_info(src) -> tuple[str, str | None, str | None]:
    """(name, perception mode, room category) of a sweep source (a path or a SessionData); the
    mode None when it cannot be read cheaply, the category None when the log does not say."""
    from teleop_sim.evaluate.session import SessionData

    if isinstance(src, SessionData):
        return src.source or src.session_id, src.perception_mode, src.room_type
    md = read_log_head(src)
    if md is None:
        return str(src), None, None
    return str(src), head_perception_mode(md), md.get("category") or md.get("room_type") or None


def precheck(sources: Sequence, methods: Sequence[str], explicit_dir: str | None, allow_mismatch: bool,
             set_dirs: dict[str, str] | None = None) -> list[CheckpointChoice]:
    """Refuse, before any unit runs, what every unit of a trained method of a log would fail on.

    For each source whose head can be read (:func:`read_log_head`): the chosen set must be
    installed, and (unless ``allow_mismatch``) the checkpoint each built-in trained method would
    load for the log's category (``{method}-{category}.pt``, else ``{method}-all.pt``; every
    ``{method}-*.pt`` when the log names no category) must be trained for the log's mode.

    Returns:
        the distinct choices made.

    Raises:
        EvaluationError: the first problem, in one line.
    """
    from inc3d.methods import METHODS
    from inc3d.methods.incremental3d import resolve_checkpoint

    trained = [m for m in methods if m in METHODS and METHODS[m].trainable]
    choices: dict[tuple, CheckpointChoice] = {}
    checked: set[tuple] = set()
    for src in sources:
        name, mode, category = _source_info(src)
        if mode is None:
            continue
        choice = choose_checkpoints(mode, explicit_dir, set_dirs)
        choices.setdefault((choice.directory, mode), choice)
        if not trained:
            continue
        why = missing_set(choice, name)
        if why:
            raise EvaluationError(why)
        if allow_mismatch:
            continue
        for m in trained:
            if category:
                files = [resolve_checkpoint(choice.directory, m, category)[0]]
            else:
                files = [f for f in Path(choice.directory).glob(f"{m}-*.pt") if "-" not in f.stem[len(m) + 1:]]
            for ckpt in files:
                if (ckpt, mode) in checked or not ckpt.is_file():  # a missing file: the unit says so
                    continue
                checked.add((ckpt, mode))
                why = perception_mismatch(ckpt, choice, name)
                if why:
                    raise EvaluationError(why)
    return list(choices.values())


def checkpoint_set_rows(sessions) -> list[dict]:
    """``summary.json``'s ``checkpoint_sets``: one row per (set or directory, checkpoint perception,
    log perception) used, with its number of units (session rows without a checkpoint: none)."""
    import pandas as pd

    need = {"checkpoint_set", "checkpoint_dir", "checkpoint_perception"}
    if sessions is None or not need <= set(sessions.columns):
        return []
    s = sessions[sessions["checkpoint_set"].notna()]
    if not len(s):
        return []
    log_mode = s["perception"] if "perception" in s else pd.Series("oracle", index=s.index)
    s = s.assign(_log=log_mode.fillna("oracle"))
    rows = []
    for (label, d, ck, lp), g in s.groupby(["checkpoint_set", "checkpoint_dir", "checkpoint_perception", "_log"],
                                           dropna=False, sort=True):
        rows.append({"checkpoint_set": label, "checkpoint_dir": d, "checkpoint_perception": ck,
                     "log_perception": lp, "units": int(len(g)), "methods": sorted(set(g["method"]))})
    return rows


def describe_sets(rows: Sequence[dict]) -> str:
    """One line: which checkpoints evaluated which logs (from :func:`checkpoint_set_rows`)."""
    if not rows:
        return "checkpoints: none used (no trained method evaluated)"
    parts = []
    for r in rows:
        what = f"set {r['checkpoint_set']!r} ({r['checkpoint_dir']})" if r["checkpoint_set"] != r["checkpoint_dir"] \
            else f"directory {r['checkpoint_dir']}"
        mismatch = f", trained for {r['checkpoint_perception']} perception" \
            if r["checkpoint_perception"] != r["log_perception"] else ""
        parts.append(f"{what} on {r['log_perception']} logs ({r['units']} units{mismatch})")
    return "checkpoints: " + "; ".join(parts)
