"""Reports: the paper's tables, the link comparison and figures, regenerated from results files.

- :mod:`.tables`: one function per table (DataFrames) and a markdown formatter.
- :mod:`.figures`: noise-robustness curves (paper Fig. 5), rooms from above (Fig. 4), latency CDF.
- :mod:`.paper`: the paper's published figures (other data and hardware; labelled as such).
- :mod:`.builder`: :func:`build_report` -> ``reports/NAME/README.md``.
- :mod:`.command`: ``teleop-sim report``.

The names below are imported on first use (PEP 562): the command line does not load matplotlib.
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {"build_report": "builder", "register": "command"}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
