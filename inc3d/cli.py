"""The ``inc3d`` command line (training and model utilities); argv is parsed only here.

Each command module exposes ``register(subparsers)``, which adds its subparser and sets ``func``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules that contribute subcommands.
COMMAND_MODULES: list[str] = [
    "inc3d.train.command",
    "inc3d.datasets.threedssg_command",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="inc3d", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``inc3d``; bad input prints one line (``inc3d train: error: ...``) and returns 2."""
    from inc3d.errors import run_main

    return run_main("inc3d", build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
