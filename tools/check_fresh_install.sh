#!/usr/bin/env bash
# The project is self-contained: `pip install .` (not editable) into a fresh virtual environment,
# then `teleop-sim run` from an empty directory outside the repository works and writes its output
# (out/, reports/) under that directory. Nothing beside the repository is read: TELEOP_TRACES_DIR
# and PYTHONPATH are unset, so the traces and checkpoints must come from the installed package.
#
# Usage: bash tools/check_fresh_install.sh [RUN_ARGS ...]     e.g. --quick for the tiny job
# Env:   PYTHON (default python3) makes the venv; KEEP=1 keeps the temporary directory.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/teleop-fresh.XXXXXX")
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$tmp"' EXIT
echo "[fresh-install] venv and job under $tmp"

"${PYTHON:-python3}" -m venv "$tmp/venv"
py="$tmp/venv/bin/python"
"$py" -m pip install --quiet "torch==2.13.0"
"$py" -m pip install --quiet "$repo"   # a wheel built from the checkout, copied into site-packages

mkdir "$tmp/job"
cd "$tmp/job"
clean_env=(env -u PYTHONPATH -u TELEOP_TRACES_DIR)
# The installed package, not the checkout, is imported, and its data sits inside it.
"${clean_env[@]}" "$py" - "$repo" <<'EOF'
import sys
from pathlib import Path

import teleop_sim
from teleop_sim.link.traces import TRACE_NAMES, default_traces_dir
from teleop_sim.resources import checkpoint_dir

repo, pkg = Path(sys.argv[1]).resolve(), Path(teleop_sim.__file__).resolve().parent
assert not pkg.is_relative_to(repo), f"imported the checkout ({pkg}), not the installed package"
traces = default_traces_dir().resolve()
missing = [rel for rel in TRACE_NAMES.values() if not (traces / rel).is_file()]
assert traces.is_relative_to(pkg) and not missing, f"traces {traces}: missing {missing}"
assert (traces / "SOURCE.md").is_file() and (traces / "mahimahi" / "COPYING.GPL-3").is_file()
# both checkpoint sets: oracle 12 models, rendered 16 + 6 second-seed models in seed1/
for name, pattern, n in (("oracle", "*.pt", 12), ("rendered", "*.pt", 16), ("rendered", "seed1/*.pt", 6)):
    ckpt = checkpoint_dir(name).resolve()
    got = len(list(ckpt.glob(pattern)))
    assert ckpt.is_relative_to(pkg) and got == n, f"checkpoints {ckpt}/{pattern}: {got}, expected {n}"
print(f"[fresh-install] package {pkg}: {len(TRACE_NAMES)} traces, checkpoints oracle 12, rendered 16 + seed1 6")
EOF

"${clean_env[@]}" "$tmp/venv/bin/teleop-sim" run "$@"

name=default
work=out/run
for a in "$@"; do [ "$a" = --quick ] && name=quick && work=out/run-quick; done
test -f "reports/$name/README.md" || { echo "[fresh-install] no reports/$name/README.md under $PWD" >&2; exit 1; }
test -f "$work/results/run.json" || { echo "[fresh-install] no $work/results/run.json under $PWD" >&2; exit 1; }
ls "$work/logs"/*.mcap >/dev/null
echo "[fresh-install] ok: $PWD/reports/$name/README.md and $PWD/$work/"
