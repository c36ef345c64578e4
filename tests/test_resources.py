"""Package data: the traces and checkpoints resolve inside the package, never beside the repository."""

import hashlib
import sys
from pathlib import Path

import pytest

import teleop_sim
from teleop_sim import resources
from teleop_sim.link.traces import TRACE_NAMES, TRACES_DIR_ENV, default_traces_dir, load_trace, resolve_trace

PACKAGE = Path(teleop_sim.__file__).resolve().parent
TRAINED = ("incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2")
CATEGORIES = ("bedroom", "livingroom", "diningroom")


def test_traces_resolve_inside_the_package(monkeypatch):
    monkeypatch.delenv(TRACES_DIR_ENV, raising=False)
    base = default_traces_dir().resolve()
    assert base == PACKAGE / "data" / "traces" == resources.packaged_traces_dir().resolve()
    for name, rel in TRACE_NAMES.items():
        path = resolve_trace(name).resolve()
        assert path == base / rel and path.is_relative_to(PACKAGE), name
    assert load_trace("poisson-0.57mbps").period_ms > 0


def test_every_named_trace_matches_its_checksum_and_licences_sit_beside_them(monkeypatch):
    monkeypatch.delenv(TRACES_DIR_ENV, raising=False)
    base = resources.packaged_traces_dir()
    assert (base / "SOURCE.md").is_file()
    assert (base / "mahimahi" / "COPYING.GPL-3").is_file() and (base / "indigo" / "COPYING.Apache-2.0").is_file()
    sums = {}
    for sub in ("mahimahi", "indigo"):
        for line in (base / sub / "SHA256SUMS").read_text().splitlines():
            digest, name = line.split()
            sums[f"{sub}/{name}"] = digest
    assert set(sums) == set(TRACE_NAMES.values())  # every named trace, and no other, is listed
    for rel, digest in sums.items():
        assert hashlib.sha256((base / rel).read_bytes()).hexdigest() == digest, rel


def test_env_variable_still_overrides_the_packaged_traces(tmp_path, monkeypatch):
    monkeypatch.setenv(TRACES_DIR_ENV, str(tmp_path))
    assert default_traces_dir() == tmp_path


def test_checkpoint_sets_resolve_inside_the_package():
    d = resources.checkpoint_dir()
    assert d.resolve() == PACKAGE / "data" / "checkpoints" / resources.DEFAULT_CHECKPOINT_SET
    assert set(resources.CHECKPOINT_SETS) >= {resources.DEFAULT_CHECKPOINT_SET}
    expected = {f"{m}-{c}.pt" for m in TRAINED for c in CATEGORIES}
    assert {p.name for p in d.glob("*.pt")} == expected
    for name in expected:  # each model with its training log
        stem = name[:-3]
        assert (d / f"{stem}.log.csv").is_file() and (d / f"{stem}.log.json").is_file()
    assert (d / "train_all.sh").is_file()
    with pytest.raises(ValueError, match="unknown checkpoint set 'rendered-v9'; expected one of: oracle, rendered"):
        resources.checkpoint_dir("rendered-v9")


def test_defaults_of_evaluate_and_run_choose_the_set_by_perception():
    """No --checkpoints: None, i.e. each log the set of its perception mode; a set name is its directory."""
    from teleop_sim.cli import build_parser
    from teleop_sim.evaluate.command import config_from_args as eval_config
    from teleop_sim.run import RunConfig, checkpoint_dir_for, config_from_args as run_config

    parser = build_parser()
    assert eval_config(parser.parse_args(["evaluate", "x.mcap", "--out", "o"])).checkpoint_dir is None
    assert run_config(parser.parse_args(["run", "--quick"])).checkpoint_dir is None
    assert RunConfig().checkpoint_dir is None
    assert checkpoint_dir_for(RunConfig()) == (str(resources.checkpoint_dir("rendered")), "rendered")
    assert checkpoint_dir_for(RunConfig(perception="oracle")) == (str(resources.checkpoint_dir("oracle")), "oracle")
    assert eval_config(parser.parse_args(["evaluate", "x.mcap", "--out", "o", "--checkpoints", "mine"])
                       ).checkpoint_dir == "mine"
    assert eval_config(parser.parse_args(["evaluate", "x.mcap", "--out", "o", "--checkpoints", "oracle"])
                       ).checkpoint_dir == str(resources.checkpoint_dir("oracle"))


def test_checkpoint_set_registry_maps_sets_to_perception(tmp_path, monkeypatch):
    assert resources.CHECKPOINT_SETS == {"oracle": "oracle", "rendered": "rendered"}
    assert resources.checkpoint_set_for("rendered") == "rendered" and resources.checkpoint_set_for("oracle") == "oracle"
    assert resources.checkpoint_dir("rendered") == PACKAGE / "data" / "checkpoints" / "rendered"
    with pytest.raises(ValueError, match="no checkpoint set for perception 'lidar'; expected one of: oracle, rendered"):
        resources.checkpoint_set_for("lidar")
    missing = tmp_path / "nothing-here"
    monkeypatch.setenv("TELEOP_SIM_CHECKPOINTS_RENDERED", str(missing))
    assert resources.checkpoint_dir("rendered") == missing
    with pytest.raises(resources.CheckpointSetMissing,
                       match=r"checkpoint set 'rendered' \(models trained for the rendered robot\) is not installed: "
                             r"no directory .*nothing-here; train it"):
        resources.require_checkpoint_set("rendered")
    assert resources.checkpoint_set_of_dir(missing) == "rendered"
    assert resources.checkpoint_set_of_dir(resources.checkpoint_dir("oracle")) == "oracle"
    assert resources.checkpoint_set_of_dir(tmp_path) is None


def test_no_module_reads_the_shared_directory():
    """``../shared`` may appear in docstrings and comments, never in code."""
    import ast
    import inc3d

    offenders = []
    for root in (PACKAGE, Path(inc3d.__file__).resolve().parent):
        for path in root.rglob("*.py"):
            tree = ast.parse(path.read_text())
            docs = {id(n.body[0].value) for n in ast.walk(tree)
                    if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                    and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
            for node in ast.walk(tree):
                if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs \
                        and "shared" in node.value and ("../shared" in node.value or node.value == "shared"):
                    offenders.append(f"{path}:{node.lineno}")
    assert offenders == []


def test_packaged_data_is_listed_in_the_wheel_configuration():
    """pyproject's package-data globs match every data file (what `pip install .` copies)."""
    import fnmatch
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        pytest.skip("tomllib needs Python 3.11")
    repo = PACKAGE.parent
    if not (repo / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    globs = tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["teleop_sim"]
    files = [p.relative_to(PACKAGE).as_posix() for p in (PACKAGE / "data").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts]
    assert len(files) >= len(TRACE_NAMES) + 12
    unmatched = [f for f in files if not any(fnmatch.fnmatchcase(f, g) and f.count("/") == g.count("/")
                                             for g in globs)]
    assert unmatched == []
