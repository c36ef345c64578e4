"""The ``teleop-sim`` command line: one subcommand per job; argv is parsed only here.

Each command module exposes ``register(subparsers)``, which adds its subparser and sets
``func`` (a callable taking the parsed namespace and returning an exit code). Command modules
import heavy libraries (torch, trimesh, matplotlib, pandas, dask, mcap, scipy, scikit-learn) inside
the functions that need them, so building the parser (``teleop-sim --help``) stays fast;
``tests/test_cli_startup.py`` pins it.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules that contribute subcommands, in the order they appear in ``--help``.
COMMAND_MODULES = [
    "teleop_sim.world.command",
    "teleop_sim.evaluate.command",
    "teleop_sim.evaluate.score",
    "teleop_sim.evaluate.graph_use",
    "teleop_sim.report.command",
    "teleop_sim.run",
    "teleop_sim.record",
    "teleop_sim.inspect",
    "teleop_sim.perception_data",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="teleop-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


#: teleop_sim's input error classes (module, class), besides inc3d's
#: (:data:`inc3d.errors.INC3D_INPUT_ERRORS`), InputError, OSError and UnicodeDecodeError.
INPUT_ERRORS: tuple[tuple[str, str], ...] = (
    ("teleop_sim.link.traces", "TraceError"),
    ("teleop_sim.link.config", "LinkTimeOverflowError"),
    ("teleop_sim.log.errors", "LogError"),
    ("teleop_sim.evaluate.session", "EvaluationError"),
    ("teleop_sim.world.asset_library", "AssetLibraryError"),
)


def main(argv: list[str] | None = None) -> int:
    """Run ``teleop-sim``; bad input prints one line (``teleop-sim record: error: ...``), returns 2.

    Bad input is :class:`inc3d.errors.InputError`, OSError, UnicodeDecodeError and the classes of
    :data:`INPUT_ERRORS`; any other exception is a bug and keeps its traceback.
    """
    from inc3d.errors import run_main

    return run_main("teleop-sim", build_parser(), argv, INPUT_ERRORS)


if __name__ == "__main__":
    sys.exit(main())
