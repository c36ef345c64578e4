"""One perceived session: walk, render, segment, classify, estimate, fuse, emit (Algorithm 2).

:func:`perceive_session` runs the whole pipeline of docs/perception.md over one room and returns
a :class:`PerceivedSession`: the updates the robot sends (its own node ids), per-node
diagnostics against the ground truth (never sent), per-frame poses, the measured comparison
streams and counters.

Seeds: ``SeedSequence(seed)`` spawns four independent generators, in this order: depth noise of
the processed frames, odometry drift, classification, depth noise of the stream frames. The same
scene, assets, configs and seed give the same session.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, replace

import numpy as np

from inc3d.graph import IncrementalUpdate, Scene, SceneObject
from inc3d.shape_features import compute_point_shape_feature

from teleop_sim.perception.camera import Intrinsics, camera_pose, sensor
from teleop_sim.perception.codecs import stream_frame_bytes
from teleop_sim.perception.config import PerceptionConfig
from teleop_sim.perception.estimate import class_height_map, estimate_box
from teleop_sim.perception.fusion import Fusion, Track
from teleop_sim.perception.geometry import build_room_geometry, resolve_walls
from teleop_sim.perception.pose import drifted_poses
from teleop_sim.perception.relations import causal_relations
from teleop_sim.perception.render import DepthModel, EmbreeRenderer
from teleop_sim.perception.segment import ConfusionModel, Visibility, segment_instances
from teleop_sim.perception.trajectory import build_trajectory, plan_stops

STREAM_NAMES = ("rgbd_raw", "rgbd_compressed", "pointcloud")


@dataclass
class NodeDiagnostic:
    """What the simulator knows about one emitted node (never sent to the operator side).

    Attributes:
        node_id: the id the robot sent (its own numbering 0, 1, 2 ... in emission order).
        true_id: the true object most of its pixels came from; None when no object has half of
            its pixels, or when an earlier node already claims that object (a duplicate): a false node.
        true_class: that object's class (None with true_id None).
        est_class: the class the robot sent.
        visible_fraction: share of the true object's surface seen so far at emission, 0..1 (of the
            majority object, also for false nodes; 0 when there is none).
        frames_seen: frames the node was seen in up to emission.
        n_points: voxels it held at emission.
        emit_frame: index of the confirming frame.
        emit_time_ns: send time of the update that carried it, integer ns.
        majority_true_id: the object most of its pixels came from (also for duplicates).
        majority_share: that object's share of the node's pixels, 0..1.
    """

    node_id: int
    true_id: int | None
    true_class: str | None
    est_class: str
    visible_fraction: float
    frames_seen: int
    n_points: int
    emit_frame: int
    emit_time_ns: int
    majority_true_id: int | None = None
    majority_share: float = 0.0

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class FrameRecord:
    """One processed frame.

    Attributes:
        index: frame number; time_ns: integer ns (robot clock, from RobotConfig.start_time_ns).
        true_pose: (x, y, yaw) of the camera base, metres and radians; est_pose: the robot's estimate.
        skipped: None, or why the frame was not processed (``"camera_inside_object"``).
    """

    index: int
    time_ns: int
    true_pose: tuple[float, float, float]
    est_pose: tuple[float, float, float]
    skipped: str | None = None


@dataclass
class PerceivedSession:
    """The result of :func:`perceive_session` (see the module docstring).

    Attributes:
        updates: :class:`teleop_sim.robot.SentUpdate` in send order; step k = k; robot node ids.
        diagnostics: one per emitted node, in node-id order.
        frames: every frame of the walk.
        stream_frame_bytes: stream name -> (F,) int64 encoded bytes of each stream frame (empty
            dict when stream measurement is off).
        stream_frame_times_ns: (F,) int64 send times of the stream frames.
        counters: event counts (docs/perception.md lists them).
        sample_frame: ``{"depth": (H, W) float32 m NaN invalid, "colour": (H, W, 3) uint8,
            "instance": (H, W) int32}`` at the stream resolution: the stream keyframe that shows the
            most object pixels (without stream measurement: the processed frame that does,
            rendered again at the stream resolution); empty when no frame was rendered.
        warnings: notes (walls synthesised, nothing confirmed, ...).
        duration_ns: length of the walk, integer ns.
    """

    updates: list
    diagnostics: list
    frames: list
    stream_frame_bytes: dict
    stream_frame_times_ns: np.ndarray
    counters: dict
    sample_frame: dict
    warnings: list
    duration_ns: int = 0


def _inside_object(scene: Scene, point: np.ndarray) -> int | None:
    """Id of the first object (by id) whose box contains ``point`` (3,), else None."""
    for o in sorted(scene.objects, key=lambda o: o.id):
        c, s = math.cos(o.box.yaw), math.sin(o.box.yaw)
        d = point - o.box.centre
        local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
        if np.all(np.abs(local) <= o.box.size / 2):
            return o.id
    return None


def _pixel_normals(points_cam: np.ndarray, rays: np.ndarray, pixels: np.ndarray, width: int) -> np.ndarray:
    """(n, 3) unit normals at the flat pixel indices ``pixels`` of an (H*W, 3) camera-frame point
    image (NaN where invalid), by central differences of the neighbouring points, facing the
    camera; where a neighbour is missing or invalid, the reversed unit ray."""
    n_pix = len(points_cam)
    col = pixels % width
    left = np.where(col > 0, pixels - 1, pixels)
    right = np.where(col < width - 1, pixels + 1, pixels)
    up = np.maximum(pixels - width, 0)
    down = np.minimum(pixels + width, n_pix - 1)
    du = points_cam[right] - points_cam[left]
    dv = points_cam[down] - points_cam[up]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    r = rays[pixels]
    ok = np.isfinite(norm) & (norm > 1e-12) & ((right != left) & (up != down))[:, None]
    fallback = -r / np.linalg.norm(r, axis=1, keepdims=True)
    n = np.where(ok, n / np.where(ok, norm, 1.0), fallback)
    flip = np.einsum("ij,ij->i", n, r) > 0
    return np.where(flip[:, None], -n, n)


class ClassPriors:
    """What the robot knows of each class from the asset library, computed on first use: the
    median depth / width of its assets and their mean height map
    (:func:`teleop_sim.perception.estimate.class_height_map`). Cached per database."""

    _cache: weakref.WeakKeyDictionary | None = None

    def __init__(self, assets):
        self.assets = assets
        self.aspect: dict[str, float | None] = {}
        self.template: dict[str, np.ndarray | None] = {}

    @classmethod
    def of(cls, assets) -> "ClassPriors":

        if cls._cache is None:
            cls._cache = weakref.WeakKeyDictionary()
        try:
            if assets not in cls._cache:
                cls._cache[assets] = cls(assets)
            return cls._cache[assets]
        except TypeError:  # not weak-referenceable
            return cls(assets)

    def get(self, name: str) -> tuple[float | None, np.ndarray | None]:
        if name not in self.aspect:
            recs = self.assets.by_class(name) if hasattr(self.assets, "by_class") else []
            if recs:
                ext = np.stack([r.extents for r in recs])
                self.aspect[name] = float(np.median(ext[:, 0] / np.maximum(ext[:, 1], 1e-9)))
                try:
                    self.template[name] = class_height_map([self.assets.mesh(r.asset_id) for r in recs])
                except Exception:  # a database without meshes: no template
                    self.template[name] = None
            else:
                self.aspect[name], self.template[name] = None, None
        return self.aspect[name], self.template[name]


def _node_object(track: Track, node_id: int, cls: str, scene_objects: dict, priors: ClassPriors,
                 cfg: PerceptionConfig, feature_dim: int) -> SceneObject:
    pts = track.points()
    aspect, template = priors.get(cls)
    box = estimate_box(pts, track.viewer(), aspect, cfg.floor_snap_m, template=template)
    feature = None
    if len(pts) >= 4:
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box frame
        local = (pts - box.centre) @ rot.T
        normals = track.normals() @ rot.T
        areas = cfg.voxel_size_m ** 2 / np.maximum(np.abs(normals).max(axis=1), 1e-6)
        try:
            feature = compute_point_shape_feature(local, normals, areas)
        except ValueError:
            feature = None
        if feature is not None and feature_dim and feature.shape[0] != feature_dim:
            feature = None
    true_id = max(track.truth.items(), key=lambda kv: (kv[1], -kv[0]))[0]
    asset_id = scene_objects[true_id].asset_id if true_id in scene_objects else None
    return SceneObject(node_id, cls, box, feature, asset_id)


def perceive_session(scene: Scene, assets, config: PerceptionConfig | None = None, seed: int = 0,
                     robot_config=None, sequence_config=None, plan=None, relation_config=None) -> PerceivedSession:
    """Run the rendered robot over one room.

    Args:
        scene: the room (ground truth; every object needs an asset with a mesh in ``assets``).
        assets: an :class:`inc3d.assets.AssetDatabase`.
        config: perception parameters (default :class:`PerceptionConfig`).
        seed: the session's perception seed.
        robot_config: :class:`teleop_sim.robot.RobotConfig` (start time, speed, processing
            delay, stress rate, ``send_asset_ids``); its ``relation_scope`` is not used.
        sequence_config, plan: the cluster plan (:func:`inc3d.datasets.sequences.plan_sequence`).
        relation_config: :class:`teleop_sim.world.relations.RelationConfig` for the rules.

    Raises:
        teleop_sim.perception.geometry.GeometryError: an object's mesh is missing or degenerate.
    """
    from inc3d.datasets.sequences import plan_sequence
    from teleop_sim.robot import RobotConfig, SentUpdate

    cfg = config if config is not None else PerceptionConfig()
    rc = robot_config if robot_config is not None else RobotConfig()
    warnings: list[str] = []
    counters = {k: 0 for k in (
        "frames_total", "frames_rendered", "frames_skipped_inside_object", "instances_seen",
        "instances_dropped_small", "instances_associated", "tracks_created", "nodes_emitted",
        "tracks_unconfirmed", "misclassified", "false_nodes", "objects_missed", "frame_labels_confused",
        "pixels_invalid_range", "pixels_invalid_grazing", "stream_keyframes")}
    start_ns = int(rc.start_time_ns)
    if not scene.objects:
        warnings.append(f"scene {scene.scene_id} has no objects: empty session")
        return PerceivedSession([], [], [], {}, np.zeros(0, np.int64), counters, {}, warnings, 0)

    rng_depth, rng_drift, rng_class, rng_stream = (np.random.default_rng(s)
                                                   for s in np.random.SeedSequence(int(seed)).spawn(4))
    spec = sensor(cfg.sensor)
    plan = plan if plan is not None else plan_sequence(scene, sequence_config)
    walls_rect, _, _ = resolve_walls(scene, cfg.walls, cfg.wall_margin_m)
    viewpoints, stop_cluster = plan_stops(scene, plan, walls_rect, cfg.standoff_m, cfg.wall_clearance_m,
                                          cfg.object_clearance_m, cfg.camera_height_m, cfg.far_side_min_radius_m,
                                          cfg.far_side_min_separation_deg, cfg.far_side_min_objects)
    geometry = build_room_geometry(scene, assets, viewpoints[0], cfg.walls, cfg.wall_margin_m, cfg.ceiling_height_m,
                                   cfg.door_width_m, cfg.door_height_m)
    warnings.extend(geometry.warnings)
    targets = plan.cluster_centres[stop_cluster]
    traj = build_trajectory(viewpoints, targets, rc.speed_mps, cfg.turn_rate_dps, cfg.pan_half_angle_deg,
                            cfg.frame_rate_hz)
    est_poses = drifted_poses(traj.poses, traj.travelled_m, cfg.drift_xy_m_per_sqrt_m,
                              math.radians(cfg.drift_yaw_deg_per_sqrt_m), rng_drift)
    lo, hi = cfg.ranges()
    model = DepthModel(lo, hi, cfg.max_incidence_deg, cfg.depth_noise_a_m, cfg.depth_noise_b_per_m,
                       cfg.depth_noise_z0_m, cfg.depth_noise_scale)
    intr = Intrinsics.from_fov(cfg.estimation_width, cfg.estimation_height, spec.hfov_deg, spec.vfov_deg)
    intr_stream = Intrinsics.from_fov(cfg.stream_width, cfg.stream_height, spec.hfov_deg, spec.vfov_deg)
    rays = intr.rays()
    rays_stream = intr_stream.rays()
    renderer = EmbreeRenderer(geometry)
    visibility = Visibility(geometry.object_meshes, cfg.visibility_samples, cfg.visibility_tolerance_m)
    confusion = ConfusionModel(cfg.confusion_groups, cfg.confusion_error_full, cfg.confusion_error_none,
                               cfg.confusion_full_visibility, rng_class)
    fusion = Fusion(cfg.voxel_size_m, cfg.association_margin_m, cfg.association_min_overlap,
                    cfg.confirm_min_frames, cfg.confirm_min_points, cfg.confusion_groups)
    objects = scene.object_by_id()
    priors = ClassPriors.of(assets)
    tilt = math.radians(cfg.camera_tilt_down_deg)
    frame_ns = start_ns + np.round(traj.times_s * 1e9).astype(np.int64)

    # stream keyframes: the first processed frame at or after each multiple of the interval
    key_targets = []
    if cfg.stream_keyframe_interval_s > 0:
        key_targets = list(np.arange(0.0, traj.duration_s + 1e-9, cfg.stream_keyframe_interval_s))
    keyframes: list[tuple[float, dict]] = []
    sample: dict = {}

    frames: list[FrameRecord] = []
    emitted: list[SceneObject] = []
    diagnostics: list[NodeDiagnostic] = []
    updates = []
    claimed: set[int] = set()
    best_candidate = None  # (object pixels, rotation, position) of the processed frame that sees most objects
    for f in range(len(traj.times_s)):
        tp, ep = traj.poses[f], est_poses[f]
        counters["frames_total"] += 1
        rot, pos = camera_pose(tp, cfg.camera_height_m, tilt)
        record = FrameRecord(f, int(frame_ns[f]), tuple(float(v) for v in tp), tuple(float(v) for v in ep))
        frames.append(record)
        if _inside_object(scene, pos) is not None:
            record.skipped = "camera_inside_object"
            counters["frames_skipped_inside_object"] += 1
            continue
        frame = renderer.render(rot, pos, intr, model, rng_depth)
        counters["frames_rendered"] += 1
        counters["pixels_invalid_range"] += frame.invalid_range
        counters["pixels_invalid_grazing"] += frame.invalid_grazing
        n_object_px = int(np.count_nonzero(frame.instance >= 0))
        if best_candidate is None or n_object_px > best_candidate[0]:
            best_candidate = (n_object_px, rot, pos)
        while key_targets and key_targets[0] <= traj.times_s[f] + 1e-9:
            key_targets.pop(0)
            if keyframes and keyframes[-1][0] == traj.times_s[f]:
                continue
            big = renderer.render(rot, pos, intr_stream, model, rng_stream, colour=True)
            keyframes.append((float(traj.times_s[f]), stream_frame_bytes(
                big.colour, big.depth, rays_stream, cfg.jpeg_quality, cfg.depth_codec, cfg.zstd_level,
                cfg.pointcloud_voxel_m, cfg.pointcloud_point_bytes)))
            counters["stream_keyframes"] += 1
            n_big = int(np.count_nonzero(big.instance >= 0))
            if not sample or n_big > sample["object_pixels"]:
                sample = {"depth": big.depth, "colour": big.colour, "instance": big.instance, "object_pixels": n_big}
        vis = visibility.observe(rot, pos, intr, frame.depth_true, frame.depth, frame.instance)
        instances, dropped = segment_instances(frame.instance, frame.depth, cfg.min_instance_pixels)
        counters["instances_dropped_small"] += dropped
        counters["instances_seen"] += len(instances)
        if not instances:
            continue
        erot, epos = camera_pose(ep, cfg.camera_height_m, tilt)
        depth_flat = frame.depth.reshape(-1)
        cam_pts = rays * depth_flat[:, None]
        all_pix = np.concatenate([inst.pixels for inst in instances])
        normals_all = _pixel_normals(cam_pts, rays, all_pix, intr.width)
        offsets = np.cumsum([0] + [len(inst.pixels) for inst in instances])
        observations = []
        for j, inst in enumerate(instances):
            truth = objects[inst.object_id]
            label = confusion.label(inst.object_id, truth.cls, vis.get(inst.object_id, 0.0))
            counters["frame_labels_confused"] += int(label != truth.cls)
            pts = cam_pts[inst.pixels] @ erot.T + epos
            nrm = normals_all[offsets[j]:offsets[j + 1]] @ erot.T
            observations.append({"label": label, "points": pts, "normals": nrm, "pixels": len(inst.pixels),
                                 "true_id": inst.object_id})
        confirmed, associated = fusion.integrate(observations, epos[:2], f)
        counters["instances_associated"] += associated
        if not confirmed:
            continue
        new_objs = []
        for t in confirmed:
            cls = t.cls()
            node = _node_object(t, t.node_id, cls, objects, priors, cfg, getattr(assets, "feature_dim", 0))
            new_objs.append(node)
            emitted.append(node)
            total = sum(t.truth.values())
            major, share = max(t.truth.items(), key=lambda kv: (kv[1], -kv[0]))
            share = share / max(total, 1)
            true_id = major if (share >= 0.5 and major not in claimed) else None
            if true_id is not None:
                claimed.add(true_id)
            diagnostics.append(NodeDiagnostic(
                t.node_id, true_id, objects[true_id].cls if true_id is not None else None, cls,
                visibility.fraction(major), t.frames_seen, t.n_points, f, 0, int(major), float(share)))
        rels = causal_relations(emitted, {o.id for o in new_objs}, assets, relation_config)
        step = len(updates)
        if rc.stress_rate_hz > 0:
            send = start_ns + int(round(step * 1e9 / rc.stress_rate_hz))
        else:
            send = int(frame_ns[f]) + int(round(rc.processing_delay_ms * 1e6))
        for d in diagnostics[-len(confirmed):]:
            d.emit_time_ns = send
        sent = new_objs if rc.send_asset_ids else [replace(o, asset_id=None) for o in new_objs]
        updates.append(SentUpdate(IncrementalUpdate(scene.scene_id, step, sent, rels), send, step))

    # counters over the whole session
    counters["tracks_created"] = len(fusion.tracks)
    counters["nodes_emitted"] = len(diagnostics)
    counters["tracks_unconfirmed"] = sum(t.node_id is None for t in fusion.tracks)
    counters["misclassified"] = sum(d.true_id is not None and d.est_class != d.true_class for d in diagnostics)
    counters["false_nodes"] = sum(d.true_id is None for d in diagnostics)
    counters["objects_missed"] = len(objects) - len(claimed)
    if not updates:
        warnings.append(f"scene {scene.scene_id}: no node was confirmed in {len(frames)} frames "
                        f"({counters['frames_rendered']} rendered): empty session")

    duration_ns = int(round(traj.duration_s * 1e9))
    stream_bytes: dict = {}
    stream_times = np.zeros(0, np.int64)
    if keyframes:
        n = max(1, math.ceil(duration_ns * cfg.stream_rate_hz / 1e9))
        rel_s = np.arange(n) / cfg.stream_rate_hz
        stream_times = start_ns + np.round(rel_s * 1e9).astype(np.int64)
        kt = np.array([k[0] for k in keyframes])
        which = np.maximum(np.searchsorted(kt, rel_s + 1e-9, side="right") - 1, 0)
        for name in STREAM_NAMES:
            per_key = np.array([k[1][name] for k in keyframes], dtype=np.int64)
            stream_bytes[name] = per_key[which]
    if not sample and best_candidate is not None:
        _, rot, pos = best_candidate
        big = renderer.render(rot, pos, intr_stream, model, rng_stream, colour=True)
        sample = {"depth": big.depth, "colour": big.colour, "instance": big.instance}
    sample.pop("object_pixels", None)
    return PerceivedSession(updates, diagnostics, frames, stream_bytes, stream_times, counters, sample, warnings,
                            duration_ns)
