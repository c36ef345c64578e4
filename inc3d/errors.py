"""Bad input at the command line: one error class, one line on stderr, exit status 2.

:class:`InputError` is raised for input the user gave that cannot be used (an option value, a
file, a directory). The command lines (``inc3d`` and ``teleop-sim``) catch it, together with a
short list of the project's other input error classes (a trace, an SG-FRONT file, a log ...),
:class:`OSError` and :class:`UnicodeDecodeError`, and print :func:`error_line`; anything else is
a bug and keeps its traceback. This module imports nothing heavy (the command lines load it
before ``--help``).
"""

from __future__ import annotations

import contextlib
import sys


class InputError(ValueError):
    """Input that cannot be used; the message names the value or path and what was expected."""


@contextlib.contextmanager
def bad_input(prefix: str = ""):
    """Inside the block, a ValueError (a config's ``__post_init__`` check, a parse) is bad input.

    Re-raises it as :class:`InputError` with ``prefix`` before its message. Use it around the
    code that turns what the user gave into configs, not around the computation.
    """
    try:
        yield
    except InputError:
        raise
    except ValueError as e:
        raise InputError(f"{prefix}{e}") from e


def check_output_dir(path, what: str = "output directory", create: bool = True):
    """Refuse an output directory that cannot be used, before any work is done.

    A path that exists and is not a directory, or a directory that is not writable, raises
    :class:`InputError` naming it; with ``create`` the directory (and its parents) is made, and
    an OSError (a parent that is a file, a read-only parent) names the path. Returns a Path.
    """
    import os
    from pathlib import Path

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{what} {p} exists and is not a directory")
    for parent in p.parents:  # a file among the parents: say which
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{what} {p}: {parent} is a file, not a directory")
            break
    if create:
        p.mkdir(parents=True, exist_ok=True)
    probe = p if p.exists() else next((q for q in p.parents if q.exists()), None)
    if probe is not None and not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{what} {p} is not writable ({probe}: permission denied)")
    return p


def check_input_path(path, what: str, kind: str = "file"):
    """Refuse a missing input, or a file where a directory belongs (``kind='dir'``) or the reverse.

    Raises :class:`InputError` naming the path; returns a Path.
    """
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} {p} does not exist")
    if kind == "dir" and not p.is_dir():
        raise InputError(f"{what} {p} is not a directory")
    if kind == "file" and p.is_dir():
        raise InputError(f"{what} {p} is a directory, expected a file")
    return p


def check_int(name: str, value, low: int = 0) -> None:
    """Refuse a non-integer or an integer below ``low`` (a bool is not an integer)."""
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise InputError(f"{name} must be an integer >= {low}, got {value!r}")


def one_line(text: str) -> str:
    """``text`` with its lines joined by ``' | '`` (an error message is printed on one line)."""
    return " | ".join(part.strip() for part in str(text).strip().splitlines() if part.strip())


def error_line(prog: str, exc: BaseException) -> str:
    """``'<prog>: error: <message>'``; an OSError names its path, a UnicodeDecodeError its byte."""
    if isinstance(exc, OSError) and exc.filename is not None:
        where = f"{exc.filename}" + (f" -> {exc.filename2}" if exc.filename2 is not None else "")
        msg = f"{where}: {exc.strerror or exc}"
    elif isinstance(exc, UnicodeDecodeError):
        msg = (f"input is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}: {exc.reason})"
               if exc.object else f"input is not UTF-8 text ({exc})")
    else:
        msg = str(exc) or type(exc).__name__
    return f"{prog}: error: {one_line(msg)}"


def input_error_types(names: tuple[tuple[str, str], ...]) -> tuple[type, ...]:
    """The bad-input exception classes: InputError, OSError, UnicodeDecodeError and ``names``.

    ``names`` are (module, class) pairs; only modules already imported are looked at (a module
    that was never imported cannot have raised), so this costs no import.
    """
    found: list[type] = [InputError, OSError, UnicodeDecodeError]
    for module, name in names:
        mod = sys.modules.get(module)
        if mod is not None:
            found.append(getattr(mod, name))
    return tuple(found)


#: The inc3d input error classes (module, class), each a ValueError naming the bad value or path.
INC3D_INPUT_ERRORS: tuple[tuple[str, str], ...] = (
    ("inc3d.datasets.sgfront", "SGFrontError"),
    ("inc3d.vocab", "VocabularyError"),
    ("inc3d.assets", "AssetDatabaseError"),
    ("inc3d.train.checkpoint", "CheckpointError"),
    ("inc3d.datasets.threedssg", "ThreeDSSGError"),
)


def run_main(prog: str, parser, argv, extra_errors: tuple[tuple[str, str], ...] = ()) -> int:
    """Parse ``argv`` with ``parser`` and run the chosen subcommand's ``func``.

    Bad input (see :func:`input_error_types`) prints one :func:`error_line` naming
    ``'<prog> <command>'`` and returns 2; other exceptions propagate with their traceback.
    """
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except Exception as e:  # noqa: BLE001 - re-raised below unless it is a known bad-input class
        if not isinstance(e, input_error_types(INC3D_INPUT_ERRORS + tuple(extra_errors))):
            raise
        print(error_line(f"{prog} {args.command}", e), file=sys.stderr)
        return 2


__all__ = ["INC3D_INPUT_ERRORS", "InputError", "bad_input", "check_input_path", "check_int", "check_output_dir",
           "error_line", "input_error_types", "one_line", "run_main"]
