"""Exceptions of the log layer: one root, messages built from fields."""

from __future__ import annotations

import os


class LogError(Exception):
    """Root of every error raised by :mod:`teleop_sim.log`."""


class LogVersionError(LogError):
    """A log of another format, or of a format version this build cannot read."""

    def __init__(self, path: str | os.PathLike, found: object, supported: tuple[int, ...], what: str = "version"):
        self.path, self.found, self.supported = str(path), found, tuple(supported)
        if what == "format":
            msg = f"{path}: not a teleop-inc3d session log (format {found!r})"
        else:
            msg = (f"{path}: log format version {found!r} is not supported "
                   f"(this build reads versions {', '.join(map(str, supported))})")
        super().__init__(msg)


class LogCorruptError(LogError):
    """A log from which nothing usable could be read."""

    def __init__(self, path: str | os.PathLike, reason: str):
        self.path, self.reason = str(path), reason
        super().__init__(f"{path}: no usable data in log: {reason}")


class LogUsageError(LogError):
    """The writer was used wrongly (unknown topic, write after close, bad timestamps)."""


class LogRecoveryWarning(UserWarning):
    """A damaged log was read partially; the message says what was recovered."""


class BadMessageError(LogError, ValueError):
    """A message refused as a whole: ``kind`` (a :data:`teleop_sim.log.problems.KINDS` key) and
    ``detail`` (what was expected and what arrived)."""

    def __init__(self, kind: str, detail: str):
        self.kind, self.detail = kind, detail
        super().__init__(f"{kind}: {detail}")


class LogValueWarning(UserWarning):
    """Messages, objects or relations with impossible values were skipped; the message counts
    them by kind (``LogReader.problem_counts()`` has the numbers)."""
