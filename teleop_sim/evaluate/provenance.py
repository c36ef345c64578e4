"""Where and with what a result was produced: machine, versions, git commit."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path


def cpu_model() -> str:
    """CPU model name from /proc/cpuinfo (Linux), else :func:`platform.processor`."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def git_commit(root: str | os.PathLike | None = None) -> str:
    """HEAD commit of the git checkout whose top level is ``root`` (default: the checkout holding this
    package), or ``unknown`` (no git, or an installed package that merely lies inside some repository).

    A ``+dirty`` suffix marks uncommitted changes to tracked files outside ``reports/`` (a report
    that is being rewritten does not make the code that wrote it dirty).
    """
    root = Path(root) if root is not None else Path(__file__).resolve().parents[2]
    try:
        top, head = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel", "HEAD"],
                                   capture_output=True, text=True, timeout=10, check=True).stdout.split()
        if Path(top).resolve() != root.resolve():  # an installed package inside some other repository
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no",
                                "--", ".", ":(exclude)reports"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine_info() -> dict:
    """CPU model, logical cores, OS, Python, numpy, torch and pandas versions."""
    import numpy
    import pandas
    info = {"cpu": cpu_model(), "cores": os.cpu_count(), "os": platform.platform(),
            "python": sys.version.split()[0], "numpy": numpy.__version__, "pandas": pandas.__version__}
    try:
        import torch
        info["torch"] = torch.__version__
        info["torch_threads"] = torch.get_num_threads()
    except ImportError:  # pragma: no cover
        info["torch"] = "not installed"
    return info
