"""k-d tree shape metrics and the fast surface sampler against brute-force references; the evaluator's
fast path (cached assets, k-d tree, fast sampler, Arrow unit tables) against the reference path."""

import math

import numpy as np
import pytest

from inc3d import metrics
from inc3d.metrics import chamfer_distance, f_score, nearest_distances, object_shape_metrics, sample_surface


def brute_nn(a, b):
    """All pairs: (N,) distance from each row of ``a`` to its nearest row of ``b``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)).min(axis=1)


def loop_nn(a, b):
    return np.array([min(math.dist(x, y) for y in b) for x in a])


def brute_metrics(p, q, t, directions="sum"):
    d_pq, d_qp = brute_nn(p, q), brute_nn(q, p)
    cd = d_pq.mean() + d_qp.mean()
    prec, rec = float(np.mean(d_pq < t)), float(np.mean(d_qp < t))
    f = 0.0 if prec + rec == 0 else 2 * prec * rec / (prec + rec)
    return float(cd if directions == "sum" else cd / 2), float(f)


def reference_sample_surface(vertices, faces, n=1000, seed=0):
    """The sampler as it was before the fast path: np.cross, np.linalg.norm and rng.choice."""
    v, f = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = area.sum()
    if not total > 0:
        return np.repeat(v.mean(axis=0, keepdims=True), n, axis=0)
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(f), size=n, p=area / total)
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    t = tri[idx]
    return t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])


@pytest.mark.parametrize("seed", [0, 7, 23])
def test_kdtree_metrics_equal_brute_force_on_irregular_clouds(seed):
    rng = np.random.default_rng(seed)
    # irregular: clustered, different sizes, duplicated points, an outlier far away
    p = np.concatenate([rng.normal(0, 0.05, (173, 3)), rng.normal([0.4, 0.1, 0], 0.2, (58, 3)), [[5.0, 5.0, 5.0]]])
    q = np.concatenate([rng.normal(0.02, 0.07, (301, 3)), p[:9]])  # 9 exact coincidences (distance 0)
    np.testing.assert_array_equal(nearest_distances(p, q), brute_nn(p, q))
    np.testing.assert_array_equal(nearest_distances(q, p), brute_nn(q, p))
    for t in (0.01, 0.05, 0.1):
        assert object_shape_metrics(p, q, [0, 0, 0], t) == brute_metrics(p, q, t)
        assert object_shape_metrics(p, q, [0, 0, 0], t, "mean") == brute_metrics(p, q, t, "mean")
        assert f_score(p, q, t).fscore == brute_metrics(p, q, t)[1]
    assert chamfer_distance(p, q) == brute_metrics(p, q, 0.1)[0]


def test_ties_and_a_point_exactly_at_the_threshold():
    # q has two points at exactly 0.5 m from p[0] (a tie) and p[1] sits exactly 0.25 m from q[2];
    # every coordinate is a binary fraction, so the distances are exact.
    p = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    q = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [2.25, 0.0, 0.0], [0.0, 3.0, 0.75], [0.0, 3.0, -0.75]])
    d_pq = nearest_distances(p, q)
    np.testing.assert_array_equal(d_pq, [0.5, 0.25, 0.75])
    np.testing.assert_array_equal(d_pq, loop_nn(p, q))
    np.testing.assert_array_equal(nearest_distances(q, p), loop_nn(q, p))
    np.testing.assert_array_equal(nearest_distances(q, p), [0.5, 0.5, 0.25, 0.75, 0.75])
    # t = 0.25: p[1]'s distance equals t and does not count ("closer than" is strict)
    f = f_score(p, q, 0.25)
    assert (f.precision, f.recall, f.fscore) == (0.0, 0.0, 0.0)
    f = f_score(p, q, 0.5)  # p[1] counts; p[0] (exactly 0.5) does not; recall: q[2] only
    assert (f.precision, f.recall) == (1 / 3, 1 / 5)
    assert f.fscore == pytest.approx(2 * (1 / 3) * (1 / 5) / (1 / 3 + 1 / 5), abs=0)
    f = f_score(p, q, 0.5 + 1e-12)  # just above: the ties at 0.5 count now
    assert (f.precision, f.recall) == (2 / 3, 3 / 5)
    cd, fs = object_shape_metrics(p, q, [0, 0, 0], 0.5)
    assert cd == (0.5 + 0.25 + 0.75) / 3 + (0.5 + 0.5 + 0.25 + 0.75 + 0.75) / 5
    assert fs == brute_metrics(p, q, 0.5)[1]


def test_fast_sampler_draws_exactly_what_rng_choice_drew():
    import trimesh
    rng = np.random.default_rng(3)
    meshes = [trimesh.creation.box(extents=(1, 2, 3)), trimesh.creation.cylinder(0.3, 1.2, sections=7),
              trimesh.creation.capsule(1.0, 0.4), trimesh.creation.icosphere(1)]
    for i, m in enumerate(meshes):
        for k in range(4):
            v = m.vertices @ rng.normal(size=(3, 3)).T + rng.normal(size=3)  # anisotropic, sheared, moved
            n = int(rng.integers(1, 1500))
            np.testing.assert_array_equal(sample_surface(v, m.faces, n, seed=i * 10 + k),
                                          reference_sample_surface(v, m.faces, n, seed=i * 10 + k))
    flat = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])  # zero area: the mean vertex, as before
    np.testing.assert_array_equal(sample_surface(flat, [[0, 1, 2]], 4), reference_sample_surface(flat, [[0, 1, 2]], 4))


def test_evaluator_fast_path_equals_reference_path(tmp_path, monkeypatch):
    """Per-object metrics of a few sessions: cached assets + k-d tree + fast sampler vs a rebuilt
    library + brute-force distances + the old sampler, through the whole sweep (written and read back)."""
    import pandas as pd
    import torch

    from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
    from inc3d.train.checkpoint import save_checkpoint
    from inc3d.vocab import DEFAULT_VOCABULARY
    from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep
    from teleop_sim.evaluate import playback, sweep
    from teleop_sim.record import record_session
    from teleop_sim.world import asset_cache
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    monkeypatch.setenv("TELEOP_CACHE_DIR", str(tmp_path / "cache"))
    asset_cache.clear_memory()
    lib = build_asset_database(seed=4, per_class=1)
    logs = []
    for cat, n in (("bedroom", 2), ("diningroom", 1)):
        for i, s in enumerate(generate_split(cat, "test", n, 3, lib)):
            logs.append(str(record_session(s, tmp_path / "logs" / f"{s.scene_id}.mcap", seed=i, assets=lib).path))
    torch.manual_seed(0)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4), DEFAULT_VOCABULARY, lib.feature_dim,
                        NormStats.identity(lib.feature_dim))
    save_checkpoint(tmp_path / "ck" / "incremental3d-all.pt", net, "incremental3d", "all",
                    NormStats.identity(lib.feature_dim))
    cfg = dict(methods=["incremental3d", "passthrough"], eval=EvalConfig(n_points=200), workers=0,
               checkpoint_dir=str(tmp_path / "ck"))
    fast = read_results(run_sweep(SweepConfig(logs, out_dir=tmp_path / "fast", **cfg)).out_dir)

    # the reference path: brute-force distances, the old sampler, the library rebuilt (not cached)
    monkeypatch.setattr(metrics, "nearest_distances", lambda a, b: brute_nn(metrics._points("src", a),
                                                                           metrics._points("dst", b)))
    monkeypatch.setattr(playback, "sample_surface", reference_sample_surface)
    monkeypatch.setattr(sweep, "unit_arrow_table", reference_arrow_table)
    monkeypatch.setattr(asset_cache, "cached_asset_database",
                        lambda seed=0, per_class=None, root=None: (build_asset_database(seed, per_class), "built"))
    sweep._ASSETS.clear()
    ref = read_results(run_sweep(SweepConfig(logs, out_dir=tmp_path / "ref", **cfg)).out_dir)
    key = ["session", "method", "object_id"]
    a = fast["objects"].sort_values(key).reset_index(drop=True)
    b = ref["objects"].sort_values(key).reset_index(drop=True)
    assert len(a) > 12 and a["missing"].sum() < len(a)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    cols = [c for c in fast["updates"].columns if c not in ("compute_ns", "start_ns", "finish_ns", "latency_ns",
                                                           "queue_ns", "rate_hz")]  # timings differ run to run
    pd.testing.assert_frame_equal(fast["updates"][cols].sort_values(["session", "method", "step"]).reset_index(drop=True),
                                  ref["updates"][cols].sort_values(["session", "method", "step"]).reset_index(drop=True),
                                  check_exact=True)
    asset_cache.clear_memory()


def reference_arrow_table(df):
    """How unit tables were converted before the fast path."""
    import pyarrow as pa
    return pa.Table.from_pandas(df, preserve_index=False)


def test_unit_arrow_table_equals_from_pandas_first_and_cached():
    """Schema, pandas metadata and values equal ``from_pandas`` on irregular frames: NaN floats,
    a nullable Int64 with a null, strings with a None, an all-None object column, bools, a column
    that changes type between calls (null, then string) and an empty frame; the first call (schema
    made) and later ones (schema reused) alike, and back to the same pandas frame."""
    import pandas as pd

    from teleop_sim.evaluate.sweep import _TABLE_SCHEMAS, unit_arrow_table

    def frame(k, names):
        return pd.DataFrame({"session": [f"s{k}"] * 3, "object_id": [7, 3, 11 + k],
                             "node_id": pd.array([None, 2, 5 + k], dtype="Int64"),
                             "pred_asset": names, "cd": [math.nan, 0.0, 0.25 * k], "missing": [True, False, k > 1],
                             "gt_cls": ["chair", None, "bed"], "n": np.array([1, -2, 3], dtype=np.int32)})

    _TABLE_SCHEMAS.clear()
    frames = [frame(k, names) for k, names in enumerate(([None, None, None], ["a", None, "b"], [None, None, None],
                                                         ["c", "d", None], ["e", "f", "g"]))]
    frames.append(frames[0].iloc[:0])
    for _ in range(2):
        for df in frames:
            t = unit_arrow_table(df)
            r = reference_arrow_table(df)
            assert t.equals(r, check_metadata=True), df
            pd.testing.assert_frame_equal(t.to_pandas(), r.to_pandas(), check_exact=True)
    assert _TABLE_SCHEMAS  # later calls reused a schema
