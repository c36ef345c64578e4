"""Estimation and fusion: partial views give partial boxes, full views give the truth."""

import math

import numpy as np
import pytest

from perception_fixtures import box_assets, obj, room
from teleop_sim.perception.camera import Intrinsics, camera_pose
from teleop_sim.perception.estimate import estimate_box, min_area_rectangle
from teleop_sim.perception.fusion import Fusion
from teleop_sim.perception.geometry import build_room_geometry
from teleop_sim.perception.render import DepthModel, EmbreeRenderer
from teleop_sim.perception.segment import CONFUSION_GROUPS, segment_instances
from teleop_sim.perception.session import _pixel_normals

INTR = Intrinsics.from_fov(160, 120, 57.0, 43.0)
IDEAL = DepthModel(0.3, 10.0, 89.9, scale=0.0)

#: Tolerances of the ideal case (no noise, no drift, full visibility, 160x120, 1 cm voxels):
#: centre and size within 2 cm per axis, yaw within 1 degree.
CENTRE_TOL_M, SIZE_TOL_M, YAW_TOL_DEG = 0.02, 0.02, 1.0


def _observe(scene, poses, height=1.6, tilt_deg=30.0, voxel=0.01):
    geo = build_room_geometry(scene, box_assets(), entry_xy=(0.0, 0.0))
    r = EmbreeRenderer(geo)
    rays = INTR.rays()
    fusion = Fusion(voxel, 0.1, 0.3, 1, 10 ** 9, CONFUSION_GROUPS)
    for f, p in enumerate(poses):
        rot, pos = camera_pose(p, height, math.radians(tilt_deg))
        fr = r.render(rot, pos, INTR, IDEAL)
        inst, _ = segment_instances(fr.instance, fr.depth, 20)
        cam = rays * fr.depth.reshape(-1)[:, None]
        obs = [{"label": scene.object_by_id()[i.object_id].cls, "points": cam[i.pixels] @ rot.T + pos,
                "normals": _pixel_normals(cam, rays, i.pixels, INTR.width) @ rot.T, "pixels": len(i.pixels),
                "true_id": i.object_id} for i in inst]
        fusion.integrate(obs, pos[:2], f)
    return fusion


def _ring(centre, radius, angles_deg):
    return [(centre[0] + radius * math.cos(math.radians(a)), centre[1] + radius * math.sin(math.radians(a)),
             math.radians(a) + math.pi) for a in angles_deg]


def test_min_area_rectangle_of_a_rotated_rectangle():
    yaw = 0.4
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[x, y] for x in np.linspace(-0.3, 0.3, 7) for y in np.linspace(-0.5, 0.5, 11)])
    pts = local @ np.array([[c, s], [-s, c]]) + [1.0, -2.0]
    a, centre, ext = min_area_rectangle(pts)
    assert a == pytest.approx(yaw, abs=1e-5)
    assert np.allclose(centre, [1.0, -2.0], atol=1e-5) and np.allclose(ext, [0.6, 1.0], atol=1e-5)


def test_full_visibility_without_noise_matches_the_truth():
    truth = obj(3, "cabinet", [0.2, -0.1, 0.4], [0.6, 1.0, 0.8], yaw=0.3)
    scene = room([truth], floor=(-4, -4, 4, 4))
    # views from the front half all around the top: every face but the back and bottom is seen,
    # and the back's extent shows in the side faces
    fusion = _observe(scene, _ring(truth.box.centre, 2.2, [0.3 * 180 / math.pi + a for a in (-80, -40, 0, 40, 80)]))
    (track,) = fusion.tracks
    aspect = 0.6 / 1.0  # the class prior of box_assets: deeper than wide? no: wider
    box = estimate_box(track.points(), track.viewer(), aspect, floor_snap_m=0.1)
    assert np.all(np.abs(box.centre - truth.box.centre) <= CENTRE_TOL_M)
    assert np.all(np.abs(box.size - truth.box.size) <= SIZE_TOL_M)
    assert abs(math.degrees(box.yaw - truth.box.yaw)) <= YAW_TOL_DEG


def test_partly_visible_box_is_shorter_along_the_hidden_axis():
    # a 3 m long box whose front face is 1.1 m ahead: the field of view covers under 2.2 m of it
    truth = obj(5, "sofa", [0.0, 0.0, 0.4], [0.6, 3.0, 0.8])
    scene = room([truth], floor=(-3, -3, 3, 3))
    fusion = _observe(scene, [(1.4, 0.0, math.pi)], height=1.2, tilt_deg=15.0)
    (track,) = fusion.tracks
    box = estimate_box(track.points(), track.viewer(), 0.6 / 3.0)
    assert 1.0 < box.size[1] < 0.75 * 3.0
    assert abs(box.size[0] - 0.6) < 0.05  # the depth is seen (top face); the lower part is below the view
    assert box.size[2] < 0.8


def test_floor_snap_and_single_point():
    pts = np.array([[0.0, 0.0, 0.05], [0.5, 0.3, 0.7], [0.5, 0.0, 0.3], [0.0, 0.3, 0.2]])
    assert estimate_box(pts, floor_snap_m=0.1).bottom == 0.0
    assert estimate_box(pts, floor_snap_m=0.0).bottom == pytest.approx(0.05)
    one = estimate_box(np.array([[1.0, 2.0, 3.0]]))
    assert np.allclose(one.size, 0.02)
    with pytest.raises(ValueError, match="at least one point"):
        estimate_box(np.zeros((0, 3)))


def test_fusion_associates_by_class_group_and_overlap():
    f = Fusion(0.05, 0.1, 0.3, 2, 10 ** 9, CONFUSION_GROUPS)
    pts = np.random.default_rng(0).random((50, 3))
    ob = lambda label, shift, tid: {"label": label, "points": pts + shift, "normals": np.tile([0, 0, 1.0], (50, 1)),
                                    "pixels": 50, "true_id": tid}
    confirmed, _ = f.integrate([ob("chair", 0.0, 1)], np.zeros(2), 0)
    assert confirmed == [] and len(f.tracks) == 1
    # same group (stool ~ chair), overlapping: associated, confirmed at its second frame
    confirmed, assoc = f.integrate([ob("stool", 0.05, 1), ob("sofa", 0.0, 2)], np.zeros(2), 1)
    assert assoc == 1 and [t.node_id for t in confirmed] == [0] and len(f.tracks) == 2
    assert f.tracks[0].cls() == "chair"  # 50 chair pixels tie 50 stool pixels: alphabetical
    # far away: a new track
    f.integrate([ob("chair", 5.0, 1)], np.zeros(2), 2)
    assert len(f.tracks) == 3
