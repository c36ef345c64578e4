"""Tiny random scenes for tests and examples of models and methods (no simulator needed).

These scenes are *not* realistic rooms: classes, sizes, positions, predicates and shape features
are drawn at random. What they do guarantee:

- object ids ``0 .. n-1``, fine classes from :data:`inc3d.vocab.FINE_CLASSES`;
- boxes standing on the floor (bottom at z = 0), yaw a multiple of pi/2, with pairwise
  non-overlapping axis-aligned footprints (kept at least ``gap`` metres apart), all inside
  ``scene.floor``;
- a few relations (about ``relations_per_object * n``) between objects whose centres are within
  ``relation_radius`` metres, with random predicates, no duplicate (subject, object) pair;
- a float32 shape feature of length ``feature_dim`` per object (None when ``feature_dim`` is 0).

Everything comes from ``numpy.random.default_rng(seed)``: the same arguments give the same scene.
"""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import Box, Relation, Scene, SceneObject
from inc3d.vocab import FINE_CLASSES, NUM_PREDICATES


def fake_scene(seed: int, n_objects: int, feature_dim: int = 16, *, room_type: str = "unknown",
               scene_id: str | None = None, gap: float = 0.05, relation_radius: float = 2.5,
               relations_per_object: float = 1.5, max_tries: int = 200) -> Scene:
    """One random scene.

    Args:
        seed: random seed.
        n_objects: number of objects (>= 0).
        feature_dim: length of each object's shape feature (>= 0; 0 gives ``None`` features).
        room_type: stored on the scene.
        scene_id: defaults to ``"fake-<seed>-<n_objects>"``.
        gap: minimum clearance between footprints, metres (>= 0).
        relation_radius: only objects with centres closer than this (metres) get relations.
        relations_per_object: target number of relations per object (>= 0).
        max_tries: placement attempts per object before the room is enlarged.
    """
    if isinstance(n_objects, bool) or not isinstance(n_objects, (int, np.integer)) or n_objects < 0:
        raise ValueError(f"n_objects must be an integer >= 0, got {n_objects!r}")
    if isinstance(feature_dim, bool) or not isinstance(feature_dim, (int, np.integer)) or feature_dim < 0:
        raise ValueError(f"feature_dim must be an integer >= 0, got {feature_dim!r}")
    if gap < 0 or relation_radius < 0 or relations_per_object < 0:
        raise ValueError(f"gap, relation_radius and relations_per_object must be >= 0, got "
                         f"{gap}, {relation_radius}, {relations_per_object}")
    rng = np.random.default_rng(seed)
    side = max(4.0, 1.6 * math.sqrt(max(n_objects, 1)))
    placed_lo: list[np.ndarray] = []
    placed_hi: list[np.ndarray] = []
    objects: list[SceneObject] = []
    for i in range(n_objects):
        cls = FINE_CLASSES[int(rng.integers(len(FINE_CLASSES)))]
        size = rng.uniform([0.4, 0.4, 0.3], [1.8, 1.8, 2.0])
        yaw = float(rng.integers(4)) * math.pi / 2 - math.pi  # in [-pi, pi)
        half = size[:2] / 2 if int(round(abs(yaw) / (math.pi / 2))) % 2 == 0 else size[1::-1] / 2
        while True:
            lo_arr = np.array(placed_lo).reshape(-1, 2)
            hi_arr = np.array(placed_hi).reshape(-1, 2)
            for _ in range(max_tries):
                xy = rng.uniform(half, side - half)
                lo, hi = xy - half, xy + half
                clash = np.all((lo[None] < hi_arr + gap) & (lo_arr - gap < hi[None]), axis=1)
                if not clash.any():
                    break
            else:
                side *= 1.25  # crowded: enlarge the room and try again
                continue
            break
        placed_lo.append(lo)
        placed_hi.append(hi)
        feature = rng.standard_normal(feature_dim).astype(np.float32) if feature_dim else None
        objects.append(SceneObject(i, cls, Box([xy[0], xy[1], size[2] / 2], size, yaw), feature, None))

    relations: list[Relation] = []
    if n_objects >= 2 and relations_per_object > 0:
        centres = np.array([o.box.centre[:2] for o in objects])
        d = np.linalg.norm(centres[:, None] - centres[None, :], axis=-1)
        iu, ju = np.nonzero(np.triu(d < relation_radius, 1))
        want = min(len(iu), int(round(relations_per_object * n_objects)))
        pick = np.sort(rng.choice(len(iu), size=want, replace=False)) if want else np.zeros(0, int)
        for p in pick:
            a, b = int(iu[p]), int(ju[p])
            if rng.random() < 0.5:
                a, b = b, a
            relations.append(Relation(a, int(rng.integers(NUM_PREDICATES)), b))
    return Scene(scene_id or f"fake-{seed}-{n_objects}", room_type, objects, relations,
                 [0.0, 0.0, side, side])


def fake_scenes(n: int, seed: int, n_objects: int | tuple[int, int] = (3, 12), feature_dim: int = 16,
                **kwargs) -> list[Scene]:
    """``n`` random scenes with ids ``fake-<seed>-<i>``.

    Args:
        n: number of scenes (>= 0).
        seed: random seed for the whole list.
        n_objects: a fixed count, or an inclusive ``(low, high)`` range drawn per scene.
        feature_dim, **kwargs: passed to :func:`fake_scene`.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an integer >= 0, got {n!r}")
    if isinstance(n_objects, tuple):
        if len(n_objects) != 2 or n_objects[0] < 0 or n_objects[1] < n_objects[0]:
            raise ValueError(f"n_objects range must be (low, high) with 0 <= low <= high, got {n_objects}")
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, 2**31 - 1, size=n)
    scenes = []
    for i in range(n):
        k = int(rng.integers(n_objects[0], n_objects[1] + 1)) if isinstance(n_objects, tuple) else n_objects
        scenes.append(fake_scene(int(seeds[i]), k, feature_dim, scene_id=f"fake-{seed}-{i}", **kwargs))
    return scenes
