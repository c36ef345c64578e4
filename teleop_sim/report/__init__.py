"""Reports: the paper's tables, the link comparison and figures, regenerated from results files.

- :mod:`.tables`: one function per table (DataFrames) and a markdown formatter.
- :mod:`.figures`: noise-robustness curves (paper Fig. 5), rooms from above (Fig. 4), latency CDF.
- :mod:`.paper`: the paper's published figures (other data and hardware; labelled as such).
- :mod:`.builder`: :func:`build_report` -> ``reports/NAME/README.md``.
- :mod:`.command`: ``teleop-sim report``.

The names below are imported on first use (PEP 562): the command line does not load matplotlib.
"""

from __future__ import annotations

from teleop_sim.lazy_exports import lazy_exports

#: Public name -> the module that defines it.
_EXPORTS = {"build_report": "builder", "register": "command"}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
