"""Reports: the paper's tables, the link comparison and figures, regenerated from results files.

- :mod:`.tables`: one function per table (DataFrames) and a markdown formatter.
- :mod:`.figures`: noise-robustness curves (paper Fig. 5), rooms from above (Fig. 4), latency CDF.
- :mod:`.paper`: the paper's published figures (other data and hardware; labelled as such).
- :mod:`.builder`: :func:`build_report` -> ``reports/NAME/README.md``.
- :mod:`.command`: ``teleop-sim report``.
"""

from teleop_sim.report.builder import build_report
from teleop_sim.report.command import register

__all__ = ["build_report", "register"]
