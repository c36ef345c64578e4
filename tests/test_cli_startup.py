"""`teleop-sim --help` stays fast: building the parser imports no heavy library.

Not a timed test (the timing is a benchmark, see README's Benchmarks): a fresh interpreter prints
the help of ``teleop-sim`` and of every subcommand, then reports which heavy modules it imported.
"""

import json
import subprocess
import sys

#: Libraries the command modules may import only inside the functions that use them.
HEAVY = ("torch", "trimesh", "matplotlib", "pandas", "dask", "distributed", "mcap", "scipy", "sklearn", "pyarrow")

_PROBE = """
import contextlib, io, json, sys
from teleop_sim.cli import COMMAND_MODULES, build_parser, main

names = list(build_parser()._subparsers._group_actions[0].choices)
for argv in (["--help"], *([n, "--help"] for n in names)):
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main(argv)
        except SystemExit as e:
            assert e.code == 0, (argv, e.code)
print(json.dumps({{"commands": names, "heavy": sorted(m for m in {heavy!r} if m in sys.modules)}}))
"""


def test_help_of_every_command_imports_no_heavy_module():
    out = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=HEAVY)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"world", "record", "evaluate", "report", "run"} <= set(found["commands"])
    assert found["heavy"] == []
