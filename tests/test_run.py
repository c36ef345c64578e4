"""The whole job, tiny: `teleop-sim run --quick` end to end (world, record, evaluate, report)."""

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from teleop_sim.cli import main as cli_main
from teleop_sim.run import LINKS, RunConfig, run_job



@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    # the oracle set on the rendered robot's sessions, allowed: the learned methods run whether or
    # not the rendered set is installed (tests/test_checkpoint_sets.py covers the default choice)
    cfg = RunConfig.quick_config(work_dir=str(root / "work"), reports_root=str(root / "reports"),
                                 workers=2, checkpoint_dir="oracle", allow_perception_mismatch=True)
    return cfg, run_job(cfg, progress=False)


def test_quick_run_writes_logs_results_and_report(quick):
    cfg, record = quick
    work = Path(cfg.work_dir)
    # 2 rooms on the default link, 1 on wifi, 1 in stress mode on the default link
    assert len(list((work / "logs").glob("*.mcap"))) == 4
    assert "passthrough" in record["methods"] and not record["failed_units"]
    assert "incremental3d" in record["methods"] and record["checkpoint_set"] == "oracle"
    assert set(record["stages_s"]) == {"world", "record", "evaluate", "evaluate_links", "noise_sweep", "graph_use",
                                      "report"}
    run = json.loads((work / "results" / "run.json").read_text())
    assert run["elapsed_s"] == record["elapsed_s"] and run["default_link"] == "verizon-lte-up"
    units = list((work / "results" / "units").iterdir())
    # 2 sessions x methods, 1 extra-link session x its methods, 1 stress session x methods,
    # 1 session x 4 kinds x 2 rates
    n_other = len([m for m in cfg.other_link_methods if m in record["methods"]])
    assert len(units) == 3 * len(record["methods"]) + n_other + 8
    text = Path(record["report"]).read_text()
    for title in ("Table 1", "Table 2", "Table 3", "Table 5", "Perception (the robot side)", "Link comparison",
                  "Stress test", "Provenance", "Graph use: edges and context removed at test time"):
        assert f"## {title}" in text
    # the graph ablations ran on the default-link sessions with the packaged checkpoints
    gu = pd.read_parquet(work / "results" / "graph_use.parquet")
    assert set(gu["session"]) == {Path(p).stem for p in (work / "logs").glob("*__verizon-lte-up__rendered.mcap")}
    assert {"full", "no_edges", "no_context"} <= set(gu["mode"]) and "sibling_mean" in set(gu["method"])
    assert "| Baseline 2 (local only) | no context | n/a |" in text
    # the default robot is the rendered one: its section, its frames, its measured streams
    assert record["config"]["perception"] == "rendered" and all(p.name.endswith("__rendered.mcap")
                                                               for p in (work / "logs").glob("*.mcap"))
    assert "2 sessions recorded with `--perception rendered` (of 2)" in text  # the default link's
    assert "| visible fraction | nodes | E_pos cm |" in text and "(measured)" in text
    for fn in ("perception_colour.png", "perception_depth.png", "perception_errors.png"):
        assert (Path(record["report"]).parent / fn).is_file()
    assert "verizon-lte-up" in text and re.search(r"raw RGB-D [\d.]+ Hz \(measured\)", text)
    assert f"took {record['elapsed_s']:.0f} s**, wall time" in text and "report " in text
    for m in record["skipped_methods"]:
        assert f"- {m}: no checkpoint" in text


def test_second_run_resumes(quick):
    """Nothing is recorded or evaluated again (files untouched; not a timing, which load changes)."""
    cfg, first = quick
    work = Path(cfg.work_dir)

    def stamps():
        files = [*(work / "logs").glob("*.mcap"), *(work / "results" / "units").glob("*/session.json")]
        return {str(f): f.stat().st_mtime_ns for f in files}

    before = stamps()
    again = run_job(cfg, progress=False)
    assert stamps() == before and len(before) > 4
    assert again["methods"] == first["methods"] and not again["failed_units"]


def test_run_config_errors():
    with pytest.raises(ValueError, match="unknown link 'lora'; expected one of: ideal, verizon-lte-up"):
        RunConfig(link="lora")
    with pytest.raises(ValueError, match="unknown category 'kitchen'"):
        RunConfig(categories=("kitchen",))
    with pytest.raises(ValueError, match=r"noise_sessions \(3\) must be <= sessions_per_category \(2\)"):
        RunConfig(sessions_per_category=2, noise_sessions=3)
    assert "verizon-lte-up" in LINKS


def test_cli_run_help(capsys):
    with pytest.raises(SystemExit):
        cli_main(["run", "--help"])
    assert "--quick" in capsys.readouterr().out
