"""Predictions files: evaluate --write-predictions, score, the exact round trip, bad files."""

import json
import math

import numpy as np
import pandas as pd
import pytest
import trimesh

from byo_helpers import robot_log_writer, tiny_assets
from teleop_sim.cli import main as cli
from teleop_sim.evaluate.predictions import (PREDICTIONS_VERSION, PredictionsError, compute_times,
                                             read_predictions, write_predictions)
from teleop_sim.evaluate.score import ScoreConfig, score

MS = 1_000_000
RESULT_TABLES = ("updates", "objects", "sessions", "nodes")
#: provenance: summary.json `machine`, `git_commit`; a scored unit's session.json `predictions`
PROVENANCE = {"machine", "git_commit"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded bedroom session (procedural assets, the oracle robot with its default noise, WiFi-like netem link)."""
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_room
    d = tmp_path_factory.mktemp("rec")
    db = build_asset_database(seed=0, per_class=2, classes=["double_bed", "nightstand", "wardrobe", "ceiling_lamp",
                                                            "lamp", "chair", "desk", "cabinet", "tv_stand"])
    scene = generate_room("bedroom", 5, db)
    (d / "logs").mkdir()
    record_session(scene, d / "logs" / "bed-5.mcap", SessionConfig(perception_mode="oracle", link=LinkConfig(model="netem", rate_mbps=5,
                                                                                   delay_ms=20), streams=()),
                   seed=3, assets=db)
    return d, str(db.save(d / "assets"))


def _unit_jsons(out):
    return {p.parent.name: json.loads(p.read_text()) for p in sorted((out / "units").glob("*/session.json"))}


def test_score_of_builtin_predictions_gives_the_same_results_files(recorded, tmp_path):
    d, adir = recorded
    ev, sc = tmp_path / "evaluated", tmp_path / "scored"
    assert cli(["evaluate", str(d / "logs"), "--methods", "incremental3d,baseline1,passthrough", "--out", str(ev),
                "--assets", adir, "--workers", "0", "--points", "200", "--seed", "4", "--noise", "none",
                "--noise", "missing_node:0.2", "--write-predictions"]) == 0
    pred = ev / "predictions.parquet"
    df, units = read_predictions(pred)
    assert sorted(df["method"].unique()) == ["baseline1", "incremental3d", "passthrough"] and len(units) == 6
    # baseline1 re-places every object at every update: its rows grow with the scene
    b1 = df[(df["method"] == "baseline1") & (df["noise"] == "none")].groupby("sequence").size().to_numpy()
    assert (np.diff(b1) >= 0).all() and b1[-1] > b1[0]
    assert score(ScoreConfig([pred], [d / "logs"], sc, adir)) ["failed"] == {}
    for t in RESULT_TABLES:
        pd.testing.assert_frame_equal(pd.read_parquet(ev / f"{t}.parquet"), pd.read_parquet(sc / f"{t}.parquet"),
                                      check_exact=True)
    a, b = (json.loads((x / "summary.json").read_text()) for x in (ev, sc))
    assert {k: v for k, v in a.items() if k not in PROVENANCE} == {k: v for k, v in b.items() if k not in PROVENANCE}
    ua, ub = _unit_jsons(ev), _unit_jsons(sc)
    assert list(ua) == list(ub) and len(ua) == 6
    for k in ua:
        assert ub[k].pop("predictions") == str(pred)
        assert ua[k].pop("inputs")["method"] == k.split("__")[1]  # evaluated units fingerprint their inputs
        assert ub[k].pop("inputs")["predictions"]["name"] == "predictions.parquet"  # scored ones theirs
        assert ua[k] == ub[k]
    assert not (sc / "predictions.parquet").exists()
    # scoring again resumes: nothing recomputed
    assert score(ScoreConfig([pred], [d / "logs"], sc, adir))["skipped"] and cli(
        ["score", str(pred), "--logs", str(d / "logs"), "--out", str(sc), "--assets", adir]) == 0


def test_compute_times_from_ready_times_exact():
    # realtime: start = max(arrival, previous ready); a slow update makes the next one queue
    assert compute_times([15, 40, 41], [10, 20, 30], "realtime") == [5, 20, 1]
    assert compute_times([10, 20], [10, 20], "realtime") == [0, 0]  # ready at arrival: zero compute
    assert compute_times([15, 16, 30], [10, 20, 30], "afap") == [5, 1, 14]
    with pytest.raises(ValueError, match="update 1 is ready at 19 ns, before its arrival 20 ns"):
        compute_times([15, 19], [10, 20], "realtime")
    with pytest.raises(ValueError, match="update 1 is ready at 30 ns, before the previous update's ready time 40"):
        compute_times([40, 30], [10, 20], "realtime")


@pytest.fixture
def demo(tmp_path):
    """The example robot's demo log (ground truth: unit boxes, no assets) and a tiny asset database."""
    w = robot_log_writer()
    (tmp_path / "logs").mkdir()
    w.write_robot_log(str(tmp_path / "logs" / "demo.mcap"), "demo", "diningroom", *w.demo_session(True))
    return tmp_path, str(tiny_assets().save(tmp_path / "assets"))


def _external(rows):
    """A predictions table as another framework would write it: plain columns, no metadata."""
    base = {"format_version": 1, "session": "demo", "method": "my_net"}
    return pd.DataFrame([{**base, **r} for r in rows])


TRUE = {17: ("dining_table", [2.0, 1.5, 0.375], [1.6, 0.9, 0.75], 0.0),
        4: ("dining_chair", [2.0, 0.8, 0.45], [0.5, 0.5, 0.9], math.pi / 2),
        9: ("dining_chair", [2.0, 2.2, 0.45], [0.5, 0.5, 0.9], -math.pi / 2),
        31: ("pendant_lamp", [2.0, 1.5, 2.2], [0.4, 0.4, 0.5], 0.0)}


def _row(seq, ready_ms, oid, **kw):
    cls, c, s, yaw = TRUE[oid]
    return {"sequence": seq, "ready_ns": ready_ms * MS, "object_id": oid, "cls": cls, "cx": c[0], "cy": c[1],
            "cz": c[2], "sx": s[0], "sy": s[1], "sz": s[2], "yaw": yaw, **kw}


def test_external_predictions_with_mesh_paths_and_exact_timing(demo):
    tmp, adir = demo
    trimesh.creation.box(extents=(2.0, 3.0, 1.0)).export(tmp / "cube.ply")  # any box: fitted to the unit box
    rows = [_row(0, 150, 17, mesh_path="cube.ply"), _row(0, 150, 4, mesh_path="cube.ply"),
            _row(1, 700, 9, mesh_path="cube.ply"),  # update 1 arrives at 655 ms: 45 ms compute
            {"sequence": 2, "ready_ns": 1128 * MS, "object_id": None}]  # placed nothing, ready at arrival
    df = _external(rows)
    df.to_parquet(tmp / "mine.parquet", index=False)
    assert cli(["score", str(tmp / "mine.parquet"), "--logs", str(tmp / "logs"), "--out", str(tmp / "res"),
                "--assets", adir, "--points", "300"]) == 0
    u = pd.read_parquet(tmp / "res" / "updates.parquet")
    assert list(u["compute_ns"]) == [19 * MS, 45 * MS, 0] and list(u["n_placed"]) == [2, 1, 0]
    assert list(u["latency_ns"]) == [50 * MS, 100 * MS, 28 * MS]
    o = pd.read_parquet(tmp / "res" / "objects.parquet").set_index("object_id")
    assert o.loc[[17, 4, 9], "e_pos_cm"].tolist() == [0.0, 0.0, 0.0] and bool(o.loc[31, "missing"])
    assert o.loc[[17, 4, 9], "fscore"].tolist() == [1.0, 1.0, 1.0]  # the unit cube of the truth
    assert o.loc[17, "pred_asset"] == "mesh:cube.ply"
    s = pd.read_parquet(tmp / "res" / "sessions.parquet").iloc[0]
    assert s["method"] == "my_net" and s["n_missing"] == 1 and s["compute_s_mean"] == pytest.approx(64e-3 / 3)
    # resumed: the same file is skipped; a changed file recomputes its unit
    cfg = ScoreConfig([tmp / "mine.parquet"], [tmp / "logs"], tmp / "res", adir, {"n_points": 300})
    assert score(cfg)["skipped"] == ["demo__my_net__none__realtime"]
    df.assign(ready_ns=df["ready_ns"] + 5 * MS).to_parquet(tmp / "mine.parquet", index=False)
    assert score(cfg)["computed"] == ["demo__my_net__none__realtime"]
    u = pd.read_parquet(tmp / "res" / "updates.parquet")
    assert list(u["compute_ns"]) == [24 * MS, 50 * MS, 5 * MS]  # every ready time 5 ms later


@pytest.mark.parametrize("change, match", [
    (lambda df: df.assign(format_version=2), r"format_version \[2\]; this build reads version\(s\) \[1\]"),
    (lambda df: df.drop(columns=["ready_ns", "yaw"]), r"missing columns \['ready_ns', 'yaw'\]"),
    (lambda df: df.assign(session="kitchen-7"), r"session\(s\) \['kitchen-7'\] have no log among --logs "
                                                r"\(sessions there: \['demo'\]\)"),
    (lambda df: df.assign(sy=np.where(df["object_id"] == 9, -0.5, df["sy"])),
     r"1 placed rows have a size <= 0 m, e.g. session 'demo', sequence 1, object 9: size \[0.5, -0.5, 0.9\]"),
    (lambda df: df.assign(cls=np.where(df["object_id"] == 4, "toaster", df["cls"])), r"unknown class 'toaster'"),
    (lambda df: df[df["sequence"] != 1], r"no row for the received updates with sequence \[1\]"),
    (lambda df: df.assign(sequence=np.where(df["sequence"] == 2, 7, df["sequence"])),
     r"sequences \[7\] are not updates the log received"),
    (lambda df: df.assign(ready_ns=np.where(df["sequence"] == 1, 600 * MS, df["ready_ns"])),
     r"update 1 is ready at 600000000 ns, before its arrival 655000000 ns"),
    (lambda df: df.assign(asset_id="sofa-99"), r"asset 'sofa-99' .* is not in the asset database"),
    (lambda df: df.assign(pacing="slow"), r"pacing must be one of \['realtime', 'afap'\], got 'slow'"),
])
def test_bad_predictions_files_name_what_arrived(demo, change, match, capsys):
    tmp, adir = demo
    good = _external([_row(0, 150, 17), _row(0, 150, 4), _row(1, 700, 9), _row(2, 1200, 31)])
    change(good).to_parquet(tmp / "bad.parquet", index=False)
    with pytest.raises(PredictionsError, match=match):
        score(ScoreConfig([tmp / "bad.parquet"], [tmp / "logs"], tmp / "res", adir))
    assert not list((tmp / "res" / "units").glob("*")) if (tmp / "res").exists() else True
    assert cli(["score", str(tmp / "bad.parquet"), "--logs", str(tmp / "logs"), "--out", str(tmp / "r2"),
                "--assets", adir]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("teleop-sim score: error: predictions file ")


def test_not_a_parquet_file_and_a_damaged_metadata_block(demo):
    tmp, adir = demo
    (tmp / "junk.parquet").write_bytes(b"PAR1 but not really")
    with pytest.raises(PredictionsError, match=r"junk.parquet: not a readable Parquet file"):
        read_predictions(tmp / "junk.parquet")
    df = _external([_row(0, 150, 17)])
    write_predictions(df, tmp / "ok.parquet", [{"session": "demo"}])
    back, units = read_predictions(tmp / "ok.parquet")
    assert units == [{"session": "demo"}] and int(back["format_version"].iloc[0]) == PREDICTIONS_VERSION
    assert back["noise"].iloc[0] == "none" and back["pacing"].iloc[0] == "realtime"  # defaults filled


def test_an_explicit_transform_places_the_mesh_apart_from_the_box(demo):
    """The box is scored for layout, the transform for shape (docs/predictions.md)."""
    from inc3d.graph import Box
    tmp, adir = demo
    rows = [_row(0, 150, 17), _row(0, 150, 4), _row(1, 700, 9), _row(2, 1200, 31)]
    cls, c, s, yaw = TRUE[17]
    rows[0].update(cx=c[0] + 0.1, transform=Box(c, s, yaw).transform().reshape(16).tolist())
    for r in rows[1:]:
        r["transform"] = None
    write_predictions(_external(rows), tmp / "t.parquet")
    score(ScoreConfig([tmp / "t.parquet"], [tmp / "logs"], tmp / "res", adir, {"n_points": 200}))
    o = pd.read_parquet(tmp / "res" / "objects.parquet").set_index("object_id")
    assert o.loc[17, "e_pos_cm"] == pytest.approx(10.0) and o.loc[17, "fscore"] == 1.0 and o.loc[17, "cd"] == 0.0
    assert o.loc[4, "e_pos_cm"] == 0.0
