"""Package exports imported on first use (PEP 562), written once for every package that needs it.

A package ``__init__`` that must stay cheap to import (the command line's parser imports it, and
``teleop-sim --help`` must not load torch, trimesh, mcap or pandas; tests/test_cli_startup.py)
declares ``public name -> defining submodule`` and installs the two module hooks::

    __getattr__, __dir__ = lazy_exports(__name__, {"LogReader": "reader", ...})
    __all__ = [...]
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` for ``exports`` (name -> submodule).

    A name is imported from ``package.submodule`` on first access and then cached in the package's
    globals, so later accesses are plain attribute look-ups. An unknown name raises AttributeError.
    """

    def __getattr__(name: str):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{exports[name]}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *exports})

    return __getattr__, __dir__
