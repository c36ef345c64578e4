"""Asset identity: content hash, the log's asset metadata, the evaluator's check, the asset cache."""

import json
import warnings

import numpy as np
import pytest

from inc3d.assets import AssetDatabase, AssetRecord
from teleop_sim.evaluate import EvaluationError, SweepConfig, run_sweep
from teleop_sim.evaluate.sweep import AssetIdentityWarning, resolve_assets
from teleop_sim.world import asset_cache
from teleop_sim.world.asset_library import build_asset_database

CLASSES = ["chair", "dining_table", "sofa", "stool"]


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TELEOP_CACHE_DIR", str(tmp_path / "cache"))
    asset_cache.clear_memory()
    yield
    asset_cache.clear_memory()


def _small(seed=3):
    return build_asset_database(seed=seed, per_class=2, classes=CLASSES)


def test_content_hash_is_deterministic_survives_save_and_sees_every_change(tmp_path):
    a, b = _small(), _small()
    assert a.content_hash() == b.content_hash() and len(a.content_hash()) == 64
    assert _small(seed=4).content_hash() != a.content_hash()
    back = AssetDatabase.load(a.save(tmp_path / "db"))
    assert back.content_hash() == a.content_hash()  # float32 vertices, exact features in index.json
    assert back.library == {"seed": 3, "per_class": 2, "classes": CLASSES}
    for r in a.records:
        np.testing.assert_array_equal(back[r.asset_id].feature, r.feature)
        np.testing.assert_array_equal(back[r.asset_id].extents, r.extents)

    def variant(change):
        recs = [AssetRecord(r.asset_id, r.cls, r.style_id, r.material_id, r.extents.copy(), r.feature.copy())
                for r in a.records]
        meshes = {r.asset_id: a.mesh(r.asset_id).copy() for r in a.records}
        change(recs, meshes)
        return AssetDatabase(recs, meshes).content_hash()

    assert variant(lambda r, m: None) == a.content_hash()  # the order of records does not matter either
    assert variant(lambda r, m: r.reverse()) == a.content_hash()

    def bump_feature(r, m):
        r[1].feature[0] += 1e-3

    def rename_class(r, m):
        r[2].cls = "armchair"

    def move_vertex(r, m):
        m[r[0].asset_id].vertices[0, 0] += 1e-3

    def drop_face(r, m):
        aid = r[0].asset_id
        m[aid] = type(m[aid])(m[aid].vertices, m[aid].faces[1:], process=False)

    def restyle(r, m):
        r[3].style_id += 1

    hashes = {variant(f) for f in (bump_feature, rename_class, move_vertex, drop_face, restyle)}
    assert len(hashes) == 5 and a.content_hash() not in hashes


def test_cache_second_load_is_identical_and_corruption_is_rebuilt(tmp_path):
    db, src = asset_cache.cached_asset_database(3, 1)
    assert src == "built"
    again, src = asset_cache.cached_asset_database(3, 1)
    assert src == "memory" and again is db
    asset_cache.clear_memory()
    disk, src = asset_cache.cached_asset_database(3, 1)
    assert src == "disk" and disk is not db
    ref = build_asset_database(seed=3, per_class=1)
    assert disk.content_hash() == ref.content_hash() == db.content_hash()
    assert [r.asset_id for r in disk.records] == [r.asset_id for r in ref.records]
    for r in ref.records:  # exact: float64 vertices, not the float32 of a saved database
        np.testing.assert_array_equal(disk.mesh(r.asset_id).vertices, ref.mesh(r.asset_id).vertices)
        np.testing.assert_array_equal(disk.mesh(r.asset_id).faces, ref.mesh(r.asset_id).faces)
        np.testing.assert_array_equal(disk[r.asset_id].feature, r.feature)
        assert (disk[r.asset_id].style_id, disk[r.asset_id].material_id) == (r.style_id, r.material_id)
    entry = tmp_path / "cache" / "assets" / f"{asset_cache.cache_key(3, 1)}.npz"
    assert entry.is_file() and not list(entry.parent.glob(".*tmp*"))  # no temporary left behind
    data = bytearray(entry.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(64)  # a hole of zeroed bytes inside the arrays
    entry.write_bytes(bytes(data))
    asset_cache.clear_memory()
    with pytest.warns(asset_cache.AssetCacheWarning, match="is damaged"):
        fixed, src = asset_cache.cached_asset_database(3, 1)
    assert src == "rebuilt" and fixed.content_hash() == ref.content_hash()
    asset_cache.clear_memory()
    assert asset_cache.cached_asset_database(3, 1)[1] == "disk"  # the rebuilt entry is good again
    entry.write_bytes(b"not a zip")
    asset_cache.clear_memory()
    with pytest.warns(asset_cache.AssetCacheWarning):
        assert asset_cache.cached_asset_database(3, 1)[1] == "rebuilt"
    assert asset_cache.cache_key(3, 1) != asset_cache.cache_key(4, 1) != asset_cache.cache_key(3, None)


def _identity(db):
    return json.dumps(db.identity())


def test_evaluator_builds_the_logs_library_and_refuses_another(tmp_path):
    lib = build_asset_database(seed=5, per_class=1)
    ident = lib.identity()
    assert ident == {"content_hash": lib.content_hash(), "count": len(lib), "seed": 5, "per_class": 1}
    got = resolve_assets(None, {"assets": _identity(lib)}, log="log x.mcap")
    assert got.content_hash() == lib.content_hash() and got.library["seed"] == 5  # seed 5, not 0
    other = _small(seed=5)
    where = other.save(tmp_path / "other")
    with pytest.raises(EvaluationError) as e:
        resolve_assets(str(where), {"assets": _identity(lib)}, log="log x.mcap")
    msg = str(e.value)
    assert lib.content_hash() in msg and other.content_hash() in msg and str(where) in msg and "x.mcap" in msg
    assert resolve_assets(str(where), {"assets": _identity(other)}).content_hash() == other.content_hash()
    forged = {**ident, "content_hash": "0" * 64}
    with pytest.raises(EvaluationError, match="0{64}.*seed 5"):
        resolve_assets(None, {"assets": json.dumps(forged)})
    user = {**ident, "seed": None}
    with pytest.raises(EvaluationError, match="own asset database.*--assets DIR"):
        resolve_assets(None, {"assets": json.dumps(user)})
    for bad in ('{"seed": 1}', "[1, 2]", "not json", json.dumps({**ident, "seed": "5"}),
                json.dumps({**ident, "seed": True})):
        with pytest.raises(EvaluationError, match="metadata 'assets' must be"):
            resolve_assets(None, {"assets": bad})


@pytest.mark.slow
def test_old_log_without_identity_warns_what_it_assumes():
    with pytest.warns(AssetIdentityWarning, match="asset library not named: logs recorded before .* seed 0 \\(assumed\\)"):
        db = resolve_assets(None, {}, log="log old.mcap")
    assert db.library["seed"] == 0 and db.content_hash() == asset_cache.cached_asset_database(0)[0].content_hash()


def test_recorded_log_names_its_library_and_a_sweep_uses_it(tmp_path):
    from teleop_sim.log.reader import LogReader
    from teleop_sim.record import record_session
    from teleop_sim.world.rooms import generate_split

    lib = build_asset_database(seed=7, per_class=1)
    scene = generate_split("bedroom", "test", 1, 11, lib)[0]
    log = record_session(scene, tmp_path / "logs" / "a.mcap", seed=2, assets=lib).path
    meta = json.loads(LogReader(log).metadata["assets"])
    assert meta == json.loads(json.dumps(lib.identity()))
    out = tmp_path / "res"
    with warnings.catch_warnings():
        warnings.simplefilter("error", AssetIdentityWarning)  # the log names its library: nothing assumed
        res = run_sweep(SweepConfig([str(log)], ["passthrough"], out, workers=0))
    assert res.failed == {} and len(res.computed) == 1
    info = json.loads(next((out / "units").glob("*/session.json")).read_text())
    assert info["inputs"]["assets"] == lib.content_hash()
    wrong = _small(seed=7).save(tmp_path / "wrong")
    res = run_sweep(SweepConfig([str(log)], ["passthrough"], tmp_path / "res2", workers=0, assets_dir=str(wrong)))
    (err,) = res.failed.values()
    assert lib.content_hash() in err and str(wrong) in err
