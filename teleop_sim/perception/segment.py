"""Segmentation, classification and visibility.

Segmentation. Instances come from the rendered instance-id image (a perfect 2D segmenter, the
role SAM plays in the paper's Algorithm 2): the pixels of one object id with valid depth form
one instance; instances with fewer than ``min_pixels`` such pixels are dropped (counted).
Floor, walls and ceiling are not instances.

Classification: a confusion model among similar classes (:data:`CONFUSION_GROUPS`). Each true
object has one *confuser*, a class of its group drawn uniformly among the others the first time
the object is seen (a classifier's mistakes about one object are consistent: it looks like that
other class). In each frame the instance is labelled with the confuser with probability::

    p(v) = p_full + (p_none - p_full) * max(0, 1 - v / v_full)

where ``v`` is the fraction of the object's surface visible in that frame, ``p_full`` the error
rate of a well seen object (``v >= v_full``) and ``p_none`` that of a barely seen one; else with
its true class. Classes alone in their group are never confused. A node's class is the vote of
its frames' labels weighted by pixel count (:mod:`teleop_sim.perception.fusion`), so an object
seen well at least once is usually right, and one seen only as a sliver is often wrong.

Visibility. Each object carries ``n`` fixed surface samples (area-weighted, seeded by its id). A
sample is seen in a frame when it projects into the image in front of the camera, the pixel
there shows that object with a valid depth, and the noise-free depth there is within ``tol`` of
the sample's depth. The visible fraction of an object so far is the share of its samples seen in
any frame; in one frame, the share seen in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from inc3d.vocab import FINE_TO_COARSE

from teleop_sim.perception.camera import Intrinsics

#: Groups of fine classes a classifier confuses with one another (every class of the vocabulary
#: is in at most one group; a class in no group, e.g. ``sofa``, is never confused).
CONFUSION_GROUPS: tuple[tuple[str, ...], ...] = (
    ("armchair", "chair", "chinese_chair", "dining_chair", "dressing_chair", "lounge_chair", "stool"),
    ("coffee_table", "console_table", "corner_side_table", "desk", "dining_table", "dressing_table",
     "nightstand", "round_end_table", "table"),
    ("bookshelf", "cabinet", "children_cabinet", "shelf", "tv_stand", "wardrobe", "wine_cabinet"),
    ("double_bed", "kids_bed", "single_bed"),
    ("ceiling_lamp", "lamp", "pendant_lamp"),
)


def check_groups(groups) -> None:
    """ValueError when a group names an unknown class or a class is in two groups."""
    seen = {}
    for g in groups:
        for c in g:
            if c not in FINE_TO_COARSE:
                raise ValueError(f"confusion group {list(g)} names unknown class {c!r}")
            if c in seen:
                raise ValueError(f"class {c!r} is in two confusion groups: {list(seen[c])} and {list(g)}")
            seen[c] = g


def group_of(cls: str, groups=CONFUSION_GROUPS) -> tuple[str, ...]:
    """The confusion group of a class (a group of one when it is in none)."""
    for g in groups:
        if cls in g:
            return tuple(g)
    return (cls,)


def confusion_probability(v, p_full: float, p_none: float, v_full: float):
    """Probability that a frame's label is the confuser, at visible fraction ``v`` (0..1)."""
    v = np.asarray(v, dtype=np.float64)
    p = p_full + (p_none - p_full) * np.maximum(0.0, 1.0 - v / v_full)
    return float(p) if p.ndim == 0 else p


class ConfusionModel:
    """Per-frame class labels with consistent confusions (see the module docstring).

    Args:
        groups: confusion groups; p_full, p_none, v_full: the error curve.
        rng: draws the confusers (once per object, first sight) and the per-frame coin flips.
    """

    def __init__(self, groups, p_full: float, p_none: float, v_full: float, rng: np.random.Generator):
        self.groups = tuple(tuple(g) for g in groups)
        self.p_full, self.p_none, self.v_full = p_full, p_none, v_full
        self.rng = rng
        self._confuser: dict[int, str | None] = {}

    def confuser(self, object_id: int, true_cls: str) -> str | None:
        """The class this object is mistaken for (None when its group has no other class)."""
        if object_id not in self._confuser:
            others = [c for c in group_of(true_cls, self.groups) if c != true_cls]
            self._confuser[object_id] = others[int(self.rng.integers(len(others)))] if others else None
        return self._confuser[object_id]

    def label(self, object_id: int, true_cls: str, v: float) -> str:
        """The label of one frame's instance of an object at visible fraction ``v``."""
        wrong = self.confuser(object_id, true_cls)
        flip = self.rng.random() < confusion_probability(v, self.p_full, self.p_none, self.v_full)
        return wrong if (flip and wrong is not None) else true_cls


@dataclass
class Instance:
    """One frame's segment: an object id and its valid pixels (flat indices, row-major)."""

    object_id: int
    pixels: np.ndarray


def segment_instances(instance: np.ndarray, depth: np.ndarray, min_pixels: int) -> tuple[list[Instance], int]:
    """Instances of one frame (ascending object id) and the number dropped as too small.

    Args:
        instance: (H, W) int32 ids (objects >= 0).
        depth: (H, W) float32, NaN invalid.
        min_pixels: smallest instance kept (valid-depth pixels).
    """
    ids = instance.reshape(-1)
    ok = (ids >= 0) & np.isfinite(depth.reshape(-1))
    flat = np.flatnonzero(ok)
    if not flat.size:
        return [], 0
    sel = ids[flat]
    order = np.argsort(sel, kind="stable")
    sel, flat = sel[order], flat[order]
    uniq, start, counts = np.unique(sel, return_index=True, return_counts=True)
    out, dropped = [], 0
    for oid, s, n in zip(uniq.tolist(), start.tolist(), counts.tolist()):
        if n < min_pixels:
            dropped += 1
            continue
        out.append(Instance(int(oid), flat[s:s + n]))
    return out, dropped


class Visibility:
    """Surface samples of every object and which of them have been seen.

    Args:
        object_meshes: object id -> (vertices (n, 3), faces (m, 3)) world metres.
        n_samples: samples per object.
        tol: depth agreement for a sample to count as seen, metres.
    """

    def __init__(self, object_meshes: dict, n_samples: int, tol: float):
        self.ids = sorted(object_meshes)
        self.n = int(n_samples)
        self.tol = float(tol)
        from inc3d.metrics import sample_surface  # here, not at import: PerceptionConfig stays light

        pts = [sample_surface(*object_meshes[i], n=self.n, seed=int(i)) for i in self.ids]
        self.points = np.concatenate(pts) if pts else np.zeros((0, 3))
        self.owner = np.repeat(np.asarray(self.ids, dtype=np.int64), self.n)
        self.seen = np.zeros(len(self.points), dtype=bool)
        self._index = {oid: k for k, oid in enumerate(self.ids)}

    def observe(self, rotation: np.ndarray, position: np.ndarray, intr: Intrinsics, depth_true: np.ndarray,
                depth: np.ndarray, instance: np.ndarray) -> dict[int, float]:
        """Mark the samples seen in one frame; return object id -> fraction seen in this frame
        (objects with none seen are left out)."""
        if not len(self.points):
            return {}
        cam = (self.points - position) @ rotation
        u, v, z = intr.project(cam)
        inside = (z > 1e-6) & (u >= 0) & (u < intr.width) & (v >= 0) & (v < intr.height)
        k = np.flatnonzero(inside)
        pix = v[k] * intr.width + u[k]
        dt = depth_true.reshape(-1)[pix]
        ok = (instance.reshape(-1)[pix] == self.owner[k]) & np.isfinite(depth.reshape(-1)[pix]) \
            & (np.abs(dt - z[k]) <= self.tol)
        hit = k[ok]
        self.seen[hit] = True
        counts = np.bincount(hit // self.n, minlength=len(self.ids))
        return {self.ids[j]: counts[j] / self.n for j in np.flatnonzero(counts).tolist()}

    def fraction(self, object_id: int) -> float:
        """Share of an object's samples seen so far (0..1)."""
        j = self._index[int(object_id)]
        return float(self.seen[j * self.n:(j + 1) * self.n].mean())
