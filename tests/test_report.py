import json
import re

import numpy as np
import pytest

from inc3d.noise import NoiseConfig
from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep
from teleop_sim.report import build_report
from teleop_sim.report import tables
from test_evaluate import ASSETS, MS, Passthrough, Shifted, _session


def fake_factory(name, *, assets, checkpoint_dir, category):
    return {"incremental3d": Passthrough, "incremental3d_nocurriculum": Shifted, "baseline1": Shifted,
            "passthrough": Passthrough}[name](assets)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("rep")
    assets_dir = str(ASSETS.save(root / "assets"))
    sessions = []
    for i, link in enumerate(["ideal", "lte"]):
        s = _session(sid=f"r{i}", arrive_ms=(5 + 20 * i, 15 + 20 * i, 25 + 20 * i))
        s.config["link"] = link
        s.streams = {"rgbd_raw": {"bytes_per_msg": 921600.0 * 1.67, "wire_bytes_per_msg": 1.6e6, "rate_hz": 30.0,
                                  "frames": 10, "lost": 1, "offered_kbps": 368000.0,
                                  "latencies_ns": [int(x * MS) for x in (100, 200, 300, 400)]}}
        sessions.append(s)
    out = root / "results"
    run_sweep(SweepConfig(sessions, ["incremental3d", "incremental3d_nocurriculum", "baseline1", "passthrough"], out,
                          eval=EvalConfig(n_points=60), workers=0, method_factory=fake_factory, assets_dir=assets_dir))
    noises = [NoiseConfig(k, r, 0) for k in ("missing_node", "node_label", "missing_edge", "edge_predicate")
              for r in (0.2, 0.4)]
    run_sweep(SweepConfig(sessions[:1], ["incremental3d"], out, noises=noises, eval=EvalConfig(n_points=60),
                          workers=0, method_factory=fake_factory, assets_dir=assets_dir))
    (out / "run.json").write_text(json.dumps({"elapsed_s": 12.5, "stages_s": {"record": 2.0, "evaluate": 9.0},
                                              "config": {"quick": True}, "quick": True}))
    return out


def test_tables_from_results(results):
    t = read_results(results)
    lay = tables.layout_table(t["objects"]).set_index(["method", "category"])
    assert lay.loc[("Incremental3D", "all"), "E_pos cm"] == 0.0
    assert lay.loc[("Incremental3D w/o curriculum", "all"), "E_pos cm"] == pytest.approx(5.0)
    shape = tables.shape_table(t["objects"]).set_index(["method", "category"])
    assert shape.loc[("Incremental3D", "all"), "F-score"] == 1.0
    long = tables.noise_table(t["objects"])
    mn = long[long["noise"] == "missing nodes"].set_index("rate %")
    assert list(mn.index) == [0, 20, 40]
    assert mn.loc[40, "F-score"] == pytest.approx(3 / 5)  # floor(0.4 * 5) = 2 of 5 objects removed
    assert mn.loc[40, "F_i/F_0"] == pytest.approx(3 / 5) and mn.loc[40, "CD_0/CD_i"] < 0.1
    counts = tables.noise_counts(t["sessions"]).set_index("noise")
    assert counts.loc["missing nodes", "40 %"] == "2/5" and counts.loc["missing edges", "20 %"] == "0/4"
    link = tables.link_table(t["sessions"], __import__("teleop_sim.evaluate.sweep", fromlist=["x"]).load_units(results))
    raw = link[link["stream"] == "raw RGB-D 30 Hz (nominal)"].set_index("link")
    assert raw.loc["lte", "latency p50 ms"] == pytest.approx(250.0) and raw.loc["lte", "lost %"] == 10.0
    sg = link[link["stream"].str.startswith("scene-graph")].set_index("link")
    assert sg.loc["ideal", "bytes/msg"] == pytest.approx(101.0)  # wire bytes 100, 101, 102


def test_report_written_with_every_section(results, tmp_path):
    readme = build_report(results, "unit", reports_root=tmp_path)
    text = readme.read_text()
    for title in ("Table 1: runtime", "Table 2: layout", "Table 3: shape", "Table 4: curriculum",
                  "Table 5: noise", "Link comparison", "Scenes from above", "The paper's figures beside ours",
                  "Provenance"):
        assert f"## {title}" in text
    assert "_No results of this kind" not in text  # every table filled
    assert "took 12 s" in text and "Other data and other hardware" in text
    assert "paper (RTX 3070, SG-FRONT)" in text and "this run (CPU" in text
    for png in re.findall(r"\]\(([^)]+\.png)\)", text):
        assert (readme.parent / png).stat().st_size > 1000
    assert (readme.parent / "noise_robustness.png").is_file() and len(list(readme.parent.glob("topdown_*.png"))) == 2
    # a regenerated report reflects the results, not typed-in numbers
    row = [ln for ln in text.splitlines() if ln.startswith("| Incremental3D w/o curriculum | all |")][0]
    assert "| 5.00 |" in row


def test_report_errors(tmp_path):
    from teleop_sim.evaluate import EvaluationError
    with pytest.raises(EvaluationError, match="no finished evaluation units"):
        build_report(tmp_path, "x", reports_root=tmp_path / "r")
    with pytest.raises(ValueError, match="plain directory name"):
        build_report(tmp_path, "../x", reports_root=tmp_path / "r")


def test_markdown_formatting():
    import pandas as pd
    md = tables.markdown(pd.DataFrame({"a": ["x", "y"], "b": [1.23456, np.nan], "c": [3, 4]}), 2)
    assert md.splitlines() == ["| a | b | c |", "|---|---|---|", "| x | 1.23 | 3 |", "| y | – | 4 |"]


def test_graph_use_section_written_when_the_data_is_there(results, tmp_path):
    import shutil

    import pandas as pd

    from teleop_sim.evaluate.graph_use import GRAPH_USE_FILE, GRAPH_USE_JOB, measure_session
    from teleop_sim.evaluate.sweep import load_units
    from test_evaluate import Passthrough as Fake

    assert "## Graph use" not in build_report(results, "nogu", reports_root=tmp_path).read_text()
    res = tmp_path / "res"
    shutil.copytree(results, res)
    session = _session(sid="r0")
    rows, _ = measure_session(session, ["incremental3d"], lambda m: Fake(ASSETS),
                              modes_of=lambda m: ["full", "no_edges"])
    pd.DataFrame(rows).to_parquet(res / GRAPH_USE_FILE)
    (res / GRAPH_USE_JOB).write_text(json.dumps({"checkpoint_dir": "/x/oracle", "elapsed_s": 1.0}))
    text = build_report(res, "gu", reports_root=tmp_path).read_text()
    assert "## Graph use: edges and context removed at test time" in text and "1 sessions (oracle 1)" in text
    assert "| Incremental3D | no edges | 5 |" in text and "ground-truth grouping" in text
    assert "| Passthrough (robot estimates) | no sibling |" in text
    assert len(load_units(res)) == len(load_units(results))
