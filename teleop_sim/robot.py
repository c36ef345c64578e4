"""The robot: perception noise model and incremental update emission (paper Algorithm 2).

The robot walks the insertion path of a room, cluster by cluster, in the order of
:func:`inc3d.datasets.sequences.plan_sequence` (entry cluster farthest from the centroid, greedy
tour plus 2-opt). At step k it perceives the objects of cluster ``order[k]`` and emits an
:class:`inc3d.graph.IncrementalUpdate` with, per new object, its class label and its *estimated*
position, size, yaw and shape descriptor, plus the new relations it infers.

Perception (:class:`PerceptionNoise`), drawn once per object when it is first seen (the robot
keeps its estimate afterwards), from ``numpy.random.default_rng(seed)`` in object-id order:

- position: centre + N(0, ``position_sigma_m``) per axis (metres);
- size: size * (1 + N(0, ``size_sigma_rel``)) per axis, floored at 5 % of the true size;
- yaw: yaw + N(0, ``yaw_sigma_deg``) (degrees), wrapped to [-pi, pi);
- descriptor: the asset's shape feature + N(0, ``descriptor_sigma``) per component (feature units;
  the procedural library's features have a standard deviation of about 0.13 per component).

Defaults (5 cm, 5 %, 5 deg, 0.05) are in the range reported for RGB-D object detection and pose
pipelines on indoor scenes (a few centimetres of centre error, a few degrees of yaw), and equal
the input-noise augmentation the methods are trained with (``inc3d.train.augment``), so the
checkpoints see at playback the noise they were trained on. All zeros gives noise-free perception.

Relations are inferred by the world's rules, :func:`teleop_sim.world.relations.derive_relations`,
applied to the robot's own estimates, and an edge is sent only when the sequence edge-retention
rule keeps it (both ends in one cluster, or in two adjacent clusters; it travels with the later
end). ``relation_scope`` chooses what the rules see (documented choice, configurable):

- ``"room"`` (default): the estimates of all the objects of the room, derived once per session,
  each edge sent at the step its later end is seen. Because the world's rules are not pairwise
  (an object's neighbours are its k nearest), this is the only scope under which zero noise
  gives exactly the ground-truth sequence step, and it costs one rule pass per session instead of
  one per update. It assumes the robot's rule engine has the room's object estimates (for example
  from a prior coarse scan); only the nodes of the current cluster are ever sent.
- ``"seen"``: strictly causal; at step k the rules see only the objects seen so far, and the new
  edges (with at least one end in the new cluster) that the retention rule keeps are sent. Edges
  may then differ from the ground truth even without noise (neighbour sets change as the map grows).
- ``"ground_truth"``: the scene's own relations (perfect relation inference; useful for SG-FRONT
  scenes whose relations come from the dataset rather than from the rules).

Asset ids: the rules use the assets' style and material (``same style as``), which the robot is
assumed to recognise; the ids themselves are sent only with ``send_asset_ids`` (a real robot does
not know database ids, so the default is False).

Timing: the robot starts at the entry cluster's centre at ``start_time_ns``, moves at
``speed_mps`` along the straight segments between consecutive cluster centres, and sends update
k ``processing_delay_ms`` after it reaches cluster k. In stress mode (``stress_rate_hz > 0``)
update k is sent at ``start_time_ns + k / stress_rate_hz`` instead. Times are integer ns.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from inc3d.datasets.sequences import SequenceConfig, SequencePlan, assign_relations, plan_sequence
from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject, wrap_angle

RELATION_SCOPES: tuple[str, ...] = ("room", "seen", "ground_truth")


def _check_nonneg(obj, names):
    for name in names:
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


@dataclass
class PerceptionNoise:
    """Perception noise of the robot (see the module docstring); all zeros = perfect perception."""

    position_sigma_m: float = 0.05  # std of the centre error per axis, metres (= inc3d.train.augment)
    size_sigma_rel: float = 0.05  # std of the relative size error per axis (0.05 = 5 %)
    yaw_sigma_deg: float = 5.0  # std of the yaw error, degrees
    descriptor_sigma: float = 0.05  # std of the shape-descriptor error per component, feature units (= inc3d.train.augment)

    def __post_init__(self):
        _check_nonneg(self, ("position_sigma_m", "size_sigma_rel", "yaw_sigma_deg", "descriptor_sigma"))

    @classmethod
    def none(cls) -> "PerceptionNoise":
        return cls(0.0, 0.0, 0.0, 0.0)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class RobotConfig:
    """How the robot moves, infers relations and times its updates."""

    speed_mps: float = 0.5  # walking speed between cluster centres, m/s (> 0)
    processing_delay_ms: float = 50.0  # perception + graph update time before each send, ms
    start_time_ns: int = 0  # time the robot starts at the entry cluster, integer ns
    stress_rate_hz: float = 0.0  # > 0: stress mode, one update every 1/rate s regardless of walking
    relation_scope: str = "room"  # what the relation rules see: room, seen or ground_truth
    send_asset_ids: bool = False  # put the true asset ids in the sent objects

    def __post_init__(self):
        _check_nonneg(self, ("processing_delay_ms", "stress_rate_hz"))
        if not (isinstance(self.speed_mps, (int, float)) and self.speed_mps > 0 and math.isfinite(self.speed_mps)):
            raise ValueError(f"speed_mps must be a finite number > 0, got {self.speed_mps!r}")
        if not isinstance(self.start_time_ns, int) or self.start_time_ns < 0:
            raise ValueError(f"start_time_ns must be an integer >= 0, got {self.start_time_ns!r}")
        if self.relation_scope not in RELATION_SCOPES:
            raise ValueError(f"relation_scope must be one of: {', '.join(RELATION_SCOPES)}; "
                             f"got {self.relation_scope!r}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class SentUpdate:
    """An update as the robot sends it.

    Attributes:
        update: the incremental update (robot estimates).
        send_time_ns: integer nanoseconds.
        sequence: send counter (0, 1, ...).
    """

    update: IncrementalUpdate
    send_time_ns: int
    sequence: int


def perceive(objects: list[SceneObject], noise: PerceptionNoise, rng: np.random.Generator) -> list[SceneObject]:
    """Noisy estimates of objects (vectorised; one draw per quantity, in the given order).

    Estimates keep the true ``asset_id`` (used by the relation rules; stripped on sending unless
    ``send_asset_ids``). Shape features are the truth plus noise, None where the truth is None.
    """
    n = len(objects)
    if n == 0:
        return []
    centres = np.stack([o.box.centre for o in objects])
    sizes = np.stack([o.box.size for o in objects])
    yaws = np.array([o.box.yaw for o in objects])
    c_err = rng.normal(0.0, 1.0, (n, 3)) * noise.position_sigma_m
    s_err = rng.normal(0.0, 1.0, (n, 3)) * noise.size_sigma_rel
    y_err = rng.normal(0.0, 1.0, n) * math.radians(noise.yaw_sigma_deg)
    new_c = centres + c_err
    new_s = np.maximum(sizes * (1.0 + s_err), 0.05 * sizes)
    new_y = np.asarray(wrap_angle(yaws + y_err)) if noise.yaw_sigma_deg > 0 else yaws
    out = []
    for i, o in enumerate(objects):
        f = o.shape_feature
        if f is not None:
            f = f.copy() if noise.descriptor_sigma == 0 else \
                (f + rng.normal(0.0, noise.descriptor_sigma, f.shape)).astype(np.float32)
        box = Box(new_c[i], new_s[i], float(new_y[i]))
        out.append(SceneObject(o.id, o.cls, box, f, o.asset_id))
    return out


class Robot:
    """Emits the updates of one session over one room.

    Args:
        scene: the room (ground truth).
        assets: the asset database the relation rules use (style/material); may be None.
        noise: perception noise (default :class:`PerceptionNoise`).
        config: motion and timing (default :class:`RobotConfig`).
        sequence_config: clustering and path parameters for :func:`plan_sequence`.
        seed: seeds the perception noise.
        plan: a ready plan for this scene (skips planning).
        relation_config: optional :class:`teleop_sim.world.relations.RelationConfig`.
    """

    def __init__(self, scene: Scene, assets=None, noise: PerceptionNoise | None = None,
                 config: RobotConfig | None = None, sequence_config: SequenceConfig | None = None,
                 seed: int = 0, plan: SequencePlan | None = None, relation_config=None):
        self.scene = scene
        self.assets = assets
        self.noise = noise if noise is not None else PerceptionNoise()
        self.config = config if config is not None else RobotConfig()
        self.relation_config = relation_config
        self.plan = plan if plan is not None else plan_sequence(scene, sequence_config)
        ordered = sorted(scene.objects, key=lambda o: o.id)
        est = perceive(ordered, self.noise, np.random.default_rng(seed))
        self.estimates: dict[int, SceneObject] = {o.id: o for o in est}

    # -- timing -----------------------------------------------------------------------------
    def send_times_ns(self) -> np.ndarray:
        """(K,) int64 send time of each step's update."""
        c = self.config
        k = len(self.plan.order)
        if c.stress_rate_hz > 0:
            return c.start_time_ns + np.round(np.arange(k) * (1e9 / c.stress_rate_hz)).astype(np.int64)
        centres = self.plan.cluster_centres[np.asarray(self.plan.order, dtype=np.int64)]
        seg = np.linalg.norm(np.diff(centres, axis=0), axis=1) if k > 1 else np.zeros(0)
        arrive_s = np.concatenate([[0.0], np.cumsum(seg)]) / c.speed_mps
        return c.start_time_ns + np.round(arrive_s * 1e9 + c.processing_delay_ms * 1e6).astype(np.int64)

    # -- relations --------------------------------------------------------------------------
    def _derive(self, objects: list[SceneObject]) -> list[Relation]:
        from teleop_sim.world.relations import derive_relations

        return derive_relations(objects, self.assets, self.relation_config)

    def _relations_per_step(self) -> list[list[Relation]]:
        scope = self.config.relation_scope
        plan = self.plan
        if scope in ("room", "ground_truth"):
            if scope == "room":
                est = [self.estimates[o.id] for o in sorted(self.scene.objects, key=lambda o: o.id)]
                rels = self._derive(est)
            else:
                rels = list(self.scene.relations)
            view = Scene(self.scene.scene_id, self.scene.room_type, list(self.estimates.values()), rels,
                         self.scene.floor)
            return assign_relations(view, plan)[0]
        # "seen": rules on the objects seen so far, new edges only
        per_step, seen = [], []
        for c in plan.order:
            new_ids = set(plan.clusters[int(c)])
            seen = seen + [self.estimates[i] for i in plan.clusters[int(c)]]
            kept = []
            for r in self._derive(seen):
                if r.subject not in new_ids and r.object not in new_ids:
                    continue
                cs, co = plan.cluster_of(r.subject), plan.cluster_of(r.object)
                if cs == co or plan.adjacency[cs, co]:
                    kept.append(r)
            per_step.append(kept)
        return per_step

    # -- emission ---------------------------------------------------------------------------
    def updates(self) -> list[SentUpdate]:
        """Every update of the session, in send order."""
        rels = self._relations_per_step()
        times = self.send_times_ns()
        strip = not self.config.send_asset_ids
        out = []
        for k, c in enumerate(self.plan.order):
            objs = [self.estimates[i] for i in self.plan.clusters[int(c)]]
            if strip:
                objs = [replace(o, asset_id=None) for o in objs]
            out.append(SentUpdate(IncrementalUpdate(self.scene.scene_id, k, objs, rels[k]), int(times[k]), k))
        return out

    def __iter__(self):
        return iter(self.updates())
