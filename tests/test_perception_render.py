"""Rendering: analytic depth, Embree through trimesh, the noise and validity model."""

import math

import numpy as np
import pytest
import trimesh

from perception_fixtures import box_assets, obj, room
from teleop_sim.perception.camera import Intrinsics, camera_pose
from teleop_sim.perception.geometry import NOTHING, GeometryError, build_room_geometry
from teleop_sim.perception.render import DepthModel, EmbreeRenderer

INTR = Intrinsics.from_fov(160, 120, 57.0, 43.0)
NO_NOISE = DepthModel(0.3, 10.0, 89.9, scale=0.0)


def _render_box(distance, model=NO_NOISE, rng=None, face_x=None):
    # a box whose front face (x = face_x) is `distance` ahead of a level camera at x = 0, z = 1.0
    face_x = distance if face_x is None else face_x
    size = np.array([0.5, 2.4, 2.4])
    scene = room([obj(7, "cabinet", [face_x + 0.25, 0.0, 1.2], size)], floor=(-1.0, -3.0, 8.0, 3.0))
    geo = build_room_geometry(scene, box_assets(), entry_xy=(0.0, 0.0))
    rot, pos = camera_pose((0.0, 0.0, 0.0), 1.0, 0.0)
    return EmbreeRenderer(geo), geo, rot, pos, EmbreeRenderer(geo).render(rot, pos, INTR, model, rng)


def test_box_at_known_distance_renders_its_depth():
    *_, frame = _render_box(1.7)
    mine = frame.instance == 7
    # the face is perpendicular to the optical axis: every pixel on it has depth 1.7 exactly
    assert mine.mean() > 0.5
    assert np.allclose(frame.depth[mine], 1.7, atol=2e-6)
    assert np.allclose(frame.depth_true[mine], 1.7, atol=2e-6)
    # incidence on a face facing the camera: cos = 1 / |ray| with the ray's x = 1
    ux, vy = np.meshgrid((np.arange(160) + 0.5 - 80) / INTR.fx, (np.arange(120) + 0.5 - 60) / INTR.fy)
    assert np.allclose(frame.cos_incidence[mine], (1 / np.sqrt(1 + ux ** 2 + vy ** 2))[mine], atol=1e-5)


def test_embree_is_what_trimesh_uses_and_agrees_with_it():
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    renderer, geo, rot, pos, frame = _render_box(2.0)
    mesh = trimesh.Trimesh(geo.vertices, geo.faces, process=False)
    tm = RayMeshIntersector(mesh, scale_to_box=False)
    assert type(tm._scene.scene).__module__ == "embreex.rtcore_scene"
    assert type(renderer.scene).__module__ == "embreex.rtcore_scene"
    rays, _ = renderer._camera_rays(INTR)
    dirs = rays @ rot.T
    sel = np.arange(0, len(dirs), 37)
    t, prim = renderer.cast(pos, dirs[sel])
    loc, idx_ray, idx_tri = tm.intersects_location(np.tile(pos, (len(sel), 1)), dirs[sel], multiple_hits=False)
    assert np.array_equal(np.sort(idx_ray), np.flatnonzero(prim >= 0))
    order = np.argsort(idx_ray)
    assert np.array_equal(idx_tri[order], prim[prim >= 0])
    assert np.allclose(np.linalg.norm(loc[order] - pos, axis=1), t[prim >= 0], atol=1e-5)


def test_depth_noise_follows_nguyen_model():
    model = DepthModel(0.3, 10.0, 89.9)
    assert model.sigma(0.4) == pytest.approx(0.0012)
    assert model.sigma(2.0) == pytest.approx(0.0012 + 0.0019 * 1.6 ** 2)
    *_, frame = _render_box(2.0, model, np.random.default_rng(3))
    mine = frame.instance == 7
    err = frame.depth[mine] - 2.0
    assert abs(err.std() / model.sigma(2.0) - 1) < 0.05
    assert abs(err.mean()) < 3 * model.sigma(2.0) / math.sqrt(mine.sum())


def test_beyond_range_and_grazing_pixels_are_invalid():
    model = DepthModel(0.8, 4.0, 70.0, scale=0.0)
    *_, far = _render_box(4.5, model)
    assert np.isnan(far.depth[far.instance == 7]).all() and far.invalid_range > 0
    # looking along a wall 0.3 m to the left: the wall is seen at grazing angles
    scene = room([obj(7, "cabinet", [6.0, 0.0, 0.4], [0.5, 0.5, 0.8])], floor=(-1.0, -3.0, 8.0, 3.0))
    geo = build_room_geometry(scene, box_assets(), entry_xy=(8.0, 0.0))
    rot, pos = camera_pose((0.0, 2.7, 0.0), 1.0, 0.0)
    near = EmbreeRenderer(geo).render(rot, pos, INTR, model)
    hit = near.instance != NOTHING
    in_range = (near.depth_true >= 0.8) & (near.depth_true <= 4.0)
    grazing = hit & in_range & (near.cos_incidence < math.cos(math.radians(70.0)))
    assert grazing.sum() > 100 and near.invalid_grazing == grazing.sum()
    assert np.isnan(near.depth[grazing]).all()
    ok = hit & ~grazing & in_range
    assert ok.sum() > 100 and np.isfinite(near.depth[ok]).all()
    assert np.isnan(near.depth[~ok]).all()


def test_missing_or_degenerate_mesh_names_the_object():
    db = box_assets()
    bad = room([obj(4, "cabinet", [0, 0, 0.4], [0.5, 0.5, 0.8]), obj(9, "sofa", [1, 1, 0.4], [0.5, 0.5, 0.8])])
    bad.objects[1].asset_id = "sofa-missing"
    with pytest.raises(GeometryError, match=r"object 9 \(sofa\).*sofa-missing"):
        build_room_geometry(bad, db)
    bad.objects[1].asset_id = None
    with pytest.raises(GeometryError, match=r"object 9 \(sofa\) has no asset_id"):
        build_room_geometry(bad, db)
    flat = trimesh.Trimesh(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), np.array([[0, 1, 2]]), process=False)
    db._meshes["sofa-box"] = flat
    bad.objects[1].asset_id = "sofa-box"
    with pytest.raises(GeometryError, match=r"object 9 \(sofa\).*zero surface area"):
        build_room_geometry(bad, db)


def test_walls_door_and_footprint_walls():
    scene = room([obj(0, "cabinet", [0, 0, 0.4], [0.5, 0.5, 0.8])], floor=(-2, -2, 2, 2))
    geo = build_room_geometry(scene, box_assets(), entry_xy=(0.0, -1.5))
    assert geo.wall_mode == "floor" and np.array_equal(geo.walls_rect, [-2, -2, 2, 2])
    # the door is in the wall y = -2, nearest to the entry: a ray through it escapes
    r = EmbreeRenderer(geo)
    t, prim = r.cast(np.array([0.0, -1.5, 1.0]), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]))
    assert prim[0] == -1 and t[1] == pytest.approx(2.0, abs=1e-5)
    sg = room([obj(0, "cabinet", [5, 5, 0.4], [0.5, 0.5, 0.8])], floor=(0, 0, 0, 0))
    geo2 = build_room_geometry(sg, box_assets(), wall_margin_m=0.6)
    assert geo2.wall_mode == "footprints"
    assert np.allclose(geo2.walls_rect, [4.15, 4.15, 5.85, 5.85])
    assert any("footprints" in w for w in geo2.warnings)
