import numpy as np
import pytest
import trimesh

from inc3d.assets import AssetDatabase, AssetDatabaseError, AssetRecord, normalise_to_unit_box
from inc3d.graph import Box


def _db():
    recs, meshes = [], {}
    for i, (cls, ext) in enumerate([("chair", (0.5, 0.5, 0.9)), ("chair", (0.6, 0.6, 1.2)), ("sofa", (0.9, 2.0, 0.8))]):
        mesh, native = normalise_to_unit_box(trimesh.creation.box(extents=ext))
        aid = f"{cls}-{i}"
        recs.append(AssetRecord(aid, cls, i, 0, native, np.full(4, i, dtype=np.float32)))
        meshes[aid] = mesh
    return AssetDatabase(recs, meshes)


def test_retrieval_nearest_and_fallback():
    db = _db()
    assert db.retrieve("chair", np.full(4, 0.9)).asset_id == "chair-1"
    assert db.retrieve("dining_chair", np.zeros(4)).asset_id == "chair-0"  # same coarse class
    assert db.retrieve("double_bed", np.zeros(4)) is None
    assert db.best_fit("chair", [0.62, 0.58, 1.1]).asset_id == "chair-1"
    with pytest.raises(ValueError, match="length 4, got 3"):
        db.retrieve("chair", np.zeros(3))


def test_save_load_round_trip(tmp_path):
    db = _db()
    db.save(tmp_path / "db")
    first = (tmp_path / "db" / "meshes" / "sofa-2.ply").read_bytes()
    db.save(tmp_path / "db2")
    assert (tmp_path / "db2" / "meshes" / "sofa-2.ply").read_bytes() == first
    back = AssetDatabase.load(tmp_path / "db")
    assert [r.to_dict() for r in back.records] == [r.to_dict() for r in db.records]
    np.testing.assert_allclose(back.mesh("sofa-2").bounds, [[-0.5] * 3, [0.5] * 3], atol=1e-6)
    placed = back.placed_mesh("sofa-2", Box([1, 1, 0.4], [0.9, 2.0, 0.8], 0.0))
    np.testing.assert_allclose(placed.bounds, [[0.55, 0.0, 0.0], [1.45, 2.0, 0.8]], atol=1e-6)


def test_load_errors(tmp_path):
    with pytest.raises(AssetDatabaseError, match="expected .*index.json"):
        AssetDatabase.load(tmp_path)
    (tmp_path / "index.json").write_text('{"format": "inc3d-assets", "version": 99, "assets": []}')
    with pytest.raises(AssetDatabaseError, match="version 99 is not supported"):
        AssetDatabase.load(tmp_path)
