"""Start-up time of the command line: ``teleop-sim --help`` as a whole process (not a test).

    python benchmarks/bench_startup.py                      # teleop-sim --help, 10 runs after 2 warm-ups
    python benchmarks/bench_startup.py --runs 20 -- evaluate --help

Each run starts a fresh interpreter (``python -m teleop_sim.cli ARGS``, from this checkout) and
measures its wall time and its CPU time (user + sys of the finished child, from ``os.wait4``);
prints min, median and max of both, the same for a bare ``python -c pass`` (the interpreter's own
start-up, which no code of ours can remove), and the load average. Target (issue 8): the median
wall time of ``teleop-sim --help`` under 0.3 s. On a loaded machine the wall time waits for a
CPU; the CPU time is the steadier figure. ``tests/test_cli_startup.py`` pins the cause (no heavy
library imported while the parser is built) without timing anything.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def time_process(argv: list[str], env: dict) -> tuple[float, float]:
    """(wall s, cpu s) of one run of ``argv`` (its output discarded)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=REPO)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited with {proc.returncode}")
    return wall, usage.ru_utime + usage.ru_stime


def measure(argv: list[str], runs: int, warmup: int, env: dict) -> dict[str, list[float]]:
    for _ in range(warmup):
        time_process(argv, env)
    walls, cpus = zip(*(time_process(argv, env) for _ in range(runs)))
    return {"wall": list(walls), "cpu": list(cpus)}


def fmt(values: list[float]) -> str:
    return f"min {min(values):.3f}  median {statistics.median(values):.3f}  max {max(values):.3f}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10, help="counted runs per command")
    p.add_argument("--warmup", type=int, default=2, help="uncounted runs first (file cache)")
    p.add_argument("args", nargs="*", default=["--help"], help="teleop-sim arguments (after --)")
    a = p.parse_args(argv)
    if a.runs < 1 or a.warmup < 0:
        p.error(f"--runs must be >= 1 and --warmup >= 0, got {a.runs} and {a.warmup}")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    target = [sys.executable, "-m", "teleop_sim.cli", *a.args]
    bare = [sys.executable, "-c", "pass"]
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs, {a.runs} runs after {a.warmup} warm-ups")
    for label, cmd in ((f"teleop-sim {' '.join(a.args)}", target), ("python -c pass", bare)):
        r = measure(cmd, a.runs, a.warmup, env)
        print(f"{label:<28} wall s: {fmt(r['wall'])}   cpu s: {fmt(r['cpu'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
