"""`teleop-sim world` / `world-stats`: files per split, same bytes for the same seed, round trip."""

import hashlib
import math
import json
from pathlib import Path

import numpy as np
import pytest

from inc3d.assets import AssetDatabase
from inc3d.datasets.sgfront import load_split
from teleop_sim.world.command import WorldConfig, run_world, world_stats
from teleop_sim.world.draw import draw_room, insertion_order
from teleop_sim.world.rooms import generate_split
from test_rooms import box_asset_database

QUIET = lambda *a: None  # noqa: E731


def digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def db():
    return box_asset_database(per_class=2)


def test_tiny_run_is_byte_identical_and_round_trips(tmp_path, db):
    cfg = WorldConfig(out=str(tmp_path / "a"), category="diningroom", rooms=4, seed=3, draw=1)
    summary = run_world(cfg, assets=db, log=QUIET)
    assert summary["splits"] == {"train": 4, "val": 1, "test": 1}
    assert summary["ms_per_room"] < 500
    run_world(WorldConfig(out=str(tmp_path / "b"), category="diningroom", rooms=4, seed=3, draw=1), assets=db,
              log=QUIET)
    a, b = digest(tmp_path / "a"), digest(tmp_path / "b")
    assert a == b
    assert "relationships_diningroom_test.json" in a and "draw/diningroom-train-00000.png" in a
    assert "assets/index.json" in a
    back = AssetDatabase.load(tmp_path / "a" / "assets")
    scenes = load_split(tmp_path / "a", "diningroom", "train", assets=back)
    direct = generate_split("diningroom", "train", 4, 3, db)
    assert [s.scene_id for s in scenes] == [s.scene_id for s in direct]
    for s, d in zip(scenes, direct):
        assert [o.cls for o in s.objects] == [o.cls for o in d.objects]
        assert sorted(s.relations) == sorted(d.relations)
        np.testing.assert_allclose([o.box.centre for o in s.objects], [o.box.centre for o in d.objects], atol=1e-4)
        assert [o.asset_id for o in s.objects] == [o.asset_id for o in d.objects]
    manifest = json.loads((tmp_path / "a" / "world_diningroom.json").read_text())
    assert manifest["format"] == "teleop-sim-world" and manifest["splits"]["val"] == 1
    other = run_world(WorldConfig(out=str(tmp_path / "c"), category="diningroom", rooms=4, seed=4), assets=db,
                      log=QUIET)
    assert other["splits"]["train"] == 4
    assert digest(tmp_path / "c")["relationships_diningroom_train.json"] != a["relationships_diningroom_train.json"]
    text = world_stats(tmp_path / "a")
    assert "| diningroom | 6 |" in text and "chairs per table" in text


def test_config_errors():
    with pytest.raises(ValueError, match="unknown room category 'garage'"):
        WorldConfig(out="x", category="garage")
    with pytest.raises(ValueError, match="rooms must be an integer >= 0, got -2"):
        WorldConfig(out="x", rooms=-2)
    assert WorldConfig(out="x", rooms=50).split_sizes() == {"train": 50, "val": 10, "test": 10}
    assert WorldConfig(out="x", rooms=2, val_fraction=0.0).split_sizes() == {"train": 2, "val": 0, "test": 1}


def test_world_stats_empty_dir(tmp_path):
    with pytest.raises(FileNotFoundError, match="no relationships"):
        world_stats(tmp_path)


def test_draw_room(tmp_path, db):
    scene = generate_split("bedroom", "train", 1, 0, db)[0]
    order = insertion_order(scene)
    assert set(order) == {o.id for o in scene.objects}
    p = draw_room(scene, tmp_path / "x" / "room.png", order)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    draw_room(scene, tmp_path / "plain.png")
    with pytest.raises(ValueError, match="object ids \\[99\\]"):
        draw_room(scene, tmp_path / "bad.png", {99: 0})


def test_cli_end_to_end(tmp_path, capsys):
    from teleop_sim.cli import main

    out = tmp_path / "w"
    assert main(["world", "--category", "bedroom", "--rooms", "2", "--seed", "1", "--out", str(out),
                 "--assets-per-class", "1", "--draw", "1"]) == 0
    assert (out / "relationships_bedroom_val.json").is_file() and (out / "draw" / "bedroom-train-00000.png").is_file()
    assert main(["world-stats", str(out)]) == 0
    assert "| bedroom | 4 |" in capsys.readouterr().out


def test_room_stats_on_a_hand_made_room():
    from inc3d.graph import Box, Scene, SceneObject
    from teleop_sim.world.stats import room_stats

    objs = [SceneObject(0, "double_bed", Box([0, 0, 0.5], [2.2, 2.0, 1.0])),
            SceneObject(1, "nightstand", Box([-0.8, 1.3, 0.3], [0.4, 0.5, 0.6])),
            SceneObject(2, "nightstand", Box([-0.8, -1.4, 0.3], [0.4, 0.5, 0.6])),
            SceneObject(3, "chair", Box([1.5, 1.5, 0.4], [0.5, 0.5, 0.8], math.pi / 4))]
    st = room_stats([Scene("b", "bedroom", objs, [], [-2, -2, 2, 2])])
    g = st["regularities"]
    assert g["yaw_on_grid"] == 0.75 and g["bedrooms_with_two_nightstands"] == 1
    assert g["nightstand_pair_diff_median_cm"] == pytest.approx(100 * (np.hypot(0.8, 1.4) - np.hypot(0.8, 1.3)))
    assert st["rooms"]["bedroom"]["objects_median"] == 4 and st["class_means"]["bedroom"]["nightstand"] == 2
    assert st["sizes"]["bed"]["median"] == pytest.approx([2.0, 1.0, 2.2])  # width x height x depth
