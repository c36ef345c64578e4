import re
import time

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from inc3d.assets import AssetDatabase
from inc3d.shape_features import SHAPE_FEATURE_DIM, compute_shape_feature
from inc3d.vocab import FINE_TO_COARSE
from teleop_sim.world.asset_library import (
    FAMILIES,
    N_MATERIALS,
    N_STYLES,
    WORLD_CLASSES,
    AssetLibraryError,
    asset_id,
    asset_mesh,
    build_asset_database,
)

REQUIRED = ("double_bed", "single_bed", "nightstand", "wardrobe", "desk", "chair", "lamp", "pendant_lamp", "sofa",
            "armchair", "coffee_table", "corner_side_table", "tv_stand", "bookshelf", "shelf", "cabinet",
            "dining_table", "dining_chair", "stool")

# REAL_STATS.md size percentiles (p10, p90), converted to (depth x, width y, height z), for
# classes whose coarse class one fine class dominates.
REAL_P10_P90 = {
    "double_bed": ((1.98, 1.64, 0.78), (2.44, 2.37, 1.56)),
    "nightstand": ((0.32, 0.38, 0.44), (0.52, 0.65, 0.71)),
    "wardrobe": ((0.39, 1.00, 1.92), (0.71, 3.18, 2.59)),
    "bookshelf": ((0.30, 0.81, 1.70), (0.54, 4.07, 2.80)),
    "sofa": ((0.81, 1.80, 0.73), (1.56, 2.87, 0.97)),
    "tv_stand": ((0.36, 1.62, 0.40), (0.51, 2.63, 0.90)),
    "cabinet": ((0.31, 0.48, 0.76), (0.53, 1.90, 2.46)),
    "desk": ((0.50, 1.18, 0.72), (1.08, 2.63, 1.02)),
    "dining_chair": ((0.43, 0.44, 0.49), (0.77, 0.79, 1.02)),
}


@pytest.fixture(scope="module")
def built():
    t = time.process_time()  # CPU time: robust to other jobs on a shared machine
    db = build_asset_database(seed=0)
    return db, time.process_time() - t


@pytest.fixture(scope="module")
def db(built):
    return built[0]


def _points(mesh: trimesh.Trimesh, n: int, seed: int) -> np.ndarray:
    return trimesh.sample.sample_surface(mesh, n, seed=seed)[0]


def _chamfer_fscore(tree_a, a, tree_b, b, t=0.1):
    """Local reference: CD = mean NN distance a->b + b->a (metres); F-score at threshold t."""
    d_ab = tree_b.query(a)[0]
    d_ba = tree_a.query(b)[0]
    precision, recall = np.mean(d_ab < t), np.mean(d_ba < t)
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return d_ab.mean() + d_ba.mean(), f


def test_classes_and_counts(db, built):
    assert set(REQUIRED) <= set(WORLD_CLASSES)
    assert all(c in FINE_TO_COARSE for c in WORLD_CLASSES)
    for cls in WORLD_CLASSES:
        recs = db.by_class(cls)
        assert len(recs) >= 8, cls
        assert len(FAMILIES[cls].variants) >= 8, cls
        for i, r in enumerate(recs):
            assert r.asset_id == asset_id(cls, i) and re.fullmatch(rf"{cls}-\d\d", r.asset_id)
    assert asset_id("dining_chair", 3) == "dining_chair-03"
    assert built[1] < 5.0, f"building the library took {built[1]:.2f} s of CPU time"


def test_unit_box_meshes_and_features(db):
    assert db.feature_dim == SHAPE_FEATURE_DIM
    for r in db.records:
        m = db.mesh(r.asset_id)
        np.testing.assert_allclose(m.bounds, [[-0.5] * 3, [0.5] * 3], atol=1e-9, err_msg=r.asset_id)
        assert m.area > 0 and np.all(np.isfinite(m.vertices))
        np.testing.assert_array_equal(r.feature, compute_shape_feature(m))
        # native extents are what the builder produced, in metres
        np.testing.assert_allclose(r.extents, asset_mesh(r.cls, int(r.asset_id[-2:])).extents, rtol=1e-9)


def test_sizes_are_realistic(db):
    for r in db.records:
        assert np.all(r.extents > 0.05) and np.all(r.extents < 3.5), (r.asset_id, r.extents)
    for cls, (p10, p90) in REAL_P10_P90.items():
        med = np.median(np.stack([r.extents for r in db.by_class(cls)]), axis=0)
        assert np.all(med >= 0.85 * np.array(p10)) and np.all(med <= 1.15 * np.array(p90)), (cls, med)
    beds = np.stack([r.extents for r in db.by_class("single_bed")])
    assert np.all(beds[:, 1] < np.median([r.extents[1] for r in db.by_class("double_bed")]))
    tall = [r.extents[2] for r in db.by_class("lamp")]
    assert min(tall) < 0.8 and max(tall) > 1.3  # table lamps and floor lamps


def test_pendant_lamps_hang_from_a_cord():
    for i in range(10):
        m = asset_mesh("pendant_lamp", i)
        top = m.bounds[1, 2]
        # 10 cm under the ceiling mount only cords cross: a few tiny circles
        cut = m.section(plane_origin=[0, 0, top - 0.1], plane_normal=[0, 0, 1])
        assert cut is not None, i
        assert 0 < cut.length < 0.12, (i, cut.length)
        # the shade itself is much wider than the cords
        low = m.section(plane_origin=[0, 0, m.bounds[0, 2] + 0.02], plane_normal=[0, 0, 1])
        assert low is not None and low.length > 3 * cut.length, i


def test_determinism_and_save_bytes(db, tmp_path):
    again = build_asset_database(seed=0)
    assert [r.to_dict() for r in again.records] == [r.to_dict() for r in db.records]
    db.save(tmp_path / "a")
    again.save(tmp_path / "b")
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    assert len(files) == len(db) + 1
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    back = AssetDatabase.load(tmp_path / "a")
    r = db.by_class("sofa")[3]
    assert back.retrieve("sofa", r.feature).asset_id == r.asset_id
    np.testing.assert_allclose(back.mesh(r.asset_id).vertices, db.mesh(r.asset_id).vertices, atol=1e-6)


def test_seed_changes_shapes_and_classes_are_independent(db):
    other = build_asset_database(seed=1, per_class=3, classes=("stool", "sofa"))
    assert not np.allclose(other["stool-00"].extents, db["stool-00"].extents)
    small = build_asset_database(seed=0, per_class=3, classes=("sofa",))
    for r in small.records:  # the same asset whatever else is built
        assert r.to_dict() == db[r.asset_id].to_dict()


def test_styles_and_materials_are_shared(db):
    styles = np.array([r.style_id for r in db.records])
    materials = np.array([r.material_id for r in db.records])
    assert set(styles) <= set(range(N_STYLES)) and set(materials) <= set(range(N_MATERIALS))
    assert len(set(styles)) == N_STYLES and len(set(materials)) == N_MATERIALS
    assert np.bincount(styles).min() >= 5 and np.bincount(materials).min() >= 5
    # tags are not a function of the class: a class mixes several styles
    for cls in WORLD_CLASSES:
        assert len({r.style_id for r in db.by_class(cls)}) >= 3, cls


def test_features_separate_shapes_and_retrieve_themselves(db):
    rng = np.random.default_rng(0)
    for cls in WORLD_CLASSES:
        recs = db.by_class(cls)
        feats = np.stack([r.feature for r in recs])
        dist = np.linalg.norm(feats[:, None] - feats[None], axis=-1)
        np.fill_diagonal(dist, np.inf)
        assert dist.min() > 0.015, (cls, dist.min())
        assert np.median(dist[np.isfinite(dist)]) > 0.15, cls
        for r in recs:
            assert db.retrieve(cls, r.feature).asset_id == r.asset_id
            noisy = r.feature + rng.normal(0, 0.002, size=r.feature.shape)
            assert db.retrieve(cls, noisy).asset_id == r.asset_id


def test_shapes_distinguishable_by_chamfer(db):
    """In the same 1 m box, distinct assets of a class are farther apart (Chamfer) than two
    independent samplings of one asset, and rarely agree everywhere at F-score@0.1 m."""
    n = 1000
    for cls in WORLD_CLASSES:
        meshes = [db.mesh(r.asset_id) for r in db.by_class(cls)]
        a = [_points(m, n, 1) for m in meshes]
        b = [_points(m, n, 2) for m in meshes]
        ta, tb = [cKDTree(p) for p in a], [cKDTree(p) for p in b]
        k = len(meshes)
        cd = np.zeros((k, k))
        fs = []
        for i in range(k):
            for j in range(k):
                cd[i, j], f = _chamfer_fscore(ta[i], a[i], tb[j], b[j])
                if i < j:
                    fs.append(f)
        own = np.diag(cd)
        off = cd[~np.eye(k, dtype=bool)]
        # every asset is identified by Chamfer distance against the resampled set
        assert np.all(np.argmin(cd, axis=1) == np.arange(k)), cls
        # and on average distinct shapes lie well beyond the sampling noise
        assert off.mean() - own.mean() > 0.03, (cls, off.mean(), own.mean())
        fs = np.array(fs)
        assert np.mean(fs < 0.99) >= 0.6 and fs.mean() < 0.95, (cls, fs)


def test_bad_arguments():
    with pytest.raises(AssetLibraryError, match="no mesh family for class 'throne'; expected one of: .*sofa"):
        build_asset_database(classes=("throne",))
    with pytest.raises(AssetLibraryError, match="per_class must be an integer >= 1, got 0"):
        build_asset_database(per_class=0)
    with pytest.raises(AssetLibraryError, match="must not repeat"):
        build_asset_database(per_class=1, classes=("sofa", "sofa"))
    with pytest.raises(AssetLibraryError, match="asset index must be an integer >= 0, got -1"):
        asset_mesh("sofa", -1)
