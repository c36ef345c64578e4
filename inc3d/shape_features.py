"""The shape feature: a fixed-length descriptor of a mesh's geometry in its unit-box frame.

Every asset in an :class:`inc3d.assets.AssetDatabase` carries one; Shape-GCN regresses it and the
database retrieves the nearest asset of the predicted class by L2 distance on it. It is computed
from the triangles alone, so the same code indexes procedural meshes and real ones (3D-FUTURE).

Frame. The mesh is first mapped onto its own unit box: its axis-aligned bounds become
[-0.5, 0.5]^3 (an axis whose extent is below 1e-9 collapses to 0). A mesh that is already in
the unit-box frame (what :func:`inc3d.assets.normalise_to_unit_box` returns) is unchanged by this
step, and a mesh at native size, or translated, gives the same feature. Rotation is *not*
factored out: the object's front must face +x and its up +z, as everywhere in the project.

Layout of the default feature (``SHAPE_FEATURE_DIM = 74``, float32)::

    [0:64]   sqrt of the fraction of surface area in each cell of a 4x4x4 grid over the unit
             box, cell index = ix * 16 + iy * 4 + iz (ix along x from -0.5). Each surface sample
             is shared trilinearly between the centres of the cells around it (a soft histogram),
             so the feature varies continuously with the geometry: a face lying exactly on a cell
             boundary, common in box-built furniture, splits evenly instead of flipping cells with
             rounding noise. The fractions sum to 1; their square roots form a unit vector, so the
             L2 distance between two grids is (sqrt 2 times) the Hellinger distance between the
             area distributions (0 .. 1.41).
    [64:67]  area-weighted mean position (x, y, z), unit-box coordinates (-0.5 .. 0.5).
    [67:70]  area-weighted standard deviation along x, y, z (0 .. 0.5).
    [70:73]  fraction of the area whose face normal is closest to the x, y, z axis (sum 1).
    [73]     log(total area / 6): surface area relative to the unit box's own (0 for a box;
             thin parts, slats and shelves push it up).

The grid comes from ``n_samples`` points drawn on the surface, area-weighted, with a fixed
internal seed, so one mesh always gives the same bytes. Moments, normal fractions and area are
exact (closed-form per triangle). The four groups have comparable ranges, so plain L2 retrieval
weighs occupancy (most of the dimensions) and global proportions together.

Cost: median 2.6 ms, at most about 5 ms, for the library meshes (up to ~1300 faces; 8192
samples) on one CPU core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

#: Number of extra global values after the occupancy grid: mean (3), std (3), normals (3), area (1).
N_GLOBAL = 10


@dataclass(frozen=True)
class ShapeFeatureConfig:
    """How the shape feature is computed. Changing ``grid`` changes the feature length.

    Attributes:
        grid: cells per axis of the surface-area grid (grid**3 values).
        n_samples: surface points drawn for the grid (more: less sampling noise, slower).
        seed: seed of the internal sampler; fixed so that a mesh always gives the same feature.
    """

    grid: int = 4
    n_samples: int = 8192
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.grid, (int, np.integer)) or not 1 <= self.grid <= 16:
            raise ValueError(f"grid must be an integer in 1..16, got {self.grid!r}")
        if not isinstance(self.n_samples, (int, np.integer)) or self.n_samples < 64:
            raise ValueError(f"n_samples must be an integer >= 64, got {self.n_samples!r}")

    @property
    def dim(self) -> int:
        """Length of the feature this configuration produces."""
        return int(self.grid) ** 3 + N_GLOBAL


DEFAULT_CONFIG = ShapeFeatureConfig()

#: Length of the default shape feature.
SHAPE_FEATURE_DIM: int = DEFAULT_CONFIG.dim


def feature_names(config: ShapeFeatureConfig | None = None) -> list[str]:
    """Names of the feature's dimensions, in order (for reports and debugging)."""
    cfg = config or DEFAULT_CONFIG
    g = int(cfg.grid)
    names = [f"occ_{ix}{iy}{iz}" for ix in range(g) for iy in range(g) for iz in range(g)]
    names += ["mean_x", "mean_y", "mean_z", "std_x", "std_y", "std_z",
              "normal_x", "normal_y", "normal_z", "log_area"]
    return names


def _triangles(mesh) -> np.ndarray:
    if not isinstance(mesh, trimesh.Trimesh):
        raise TypeError(f"compute_shape_feature expects a trimesh.Trimesh, got {type(mesh).__name__}")
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    if tris.ndim != 3 or tris.shape[0] == 0:
        raise ValueError(f"mesh has no triangles (faces shape {np.asarray(mesh.faces).shape})")
    if not np.all(np.isfinite(tris)):
        raise ValueError("mesh has non-finite vertex coordinates")
    return tris


def _to_unit_box(tris: np.ndarray) -> np.ndarray:
    """(F, 3, 3) triangles mapped so that their bounds are [-0.5, 0.5]^3 (flat axes -> 0)."""
    flat = tris.reshape(-1, 3)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    ext = hi - lo
    scale = np.where(ext > 1e-9, 1.0 / np.maximum(ext, 1e-12), 0.0)
    return (tris - (lo + hi) / 2) * scale


def _soft_grid(pts: np.ndarray, g: int, weights: np.ndarray | None = None) -> np.ndarray:
    """(g**3,) fractions of points per cell, each point shared trilinearly among the centres of
    the cells around it (so a face lying on a cell boundary splits evenly instead of flipping
    with rounding noise; points beyond the outermost centres go to the edge cell). With
    ``weights`` ((N,) summing to 1) each point counts by its weight instead of 1 / N."""
    u = np.clip((pts + 0.5) * g - 0.5, 0.0, g - 1.0)  # position in cell-centre units
    i0 = np.minimum(np.floor(u).astype(np.int64), max(g - 2, 0))
    t = u - i0
    occ = np.zeros(g ** 3, dtype=np.float64)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                idx = np.minimum(i0 + np.array([dx, dy, dz]), g - 1)
                w = (np.where(dx, t[:, 0], 1 - t[:, 0]) * np.where(dy, t[:, 1], 1 - t[:, 1])
                     * np.where(dz, t[:, 2], 1 - t[:, 2]))
                if weights is not None:
                    w = w * weights
                occ += np.bincount((idx[:, 0] * g + idx[:, 1]) * g + idx[:, 2], weights=w, minlength=g ** 3)
    return occ if weights is not None else occ / len(pts)


def compute_shape_feature(mesh: trimesh.Trimesh, config: ShapeFeatureConfig | None = None) -> np.ndarray:
    """Shape feature of a mesh (see the module docstring for the layout).

    Args:
        mesh: any triangle mesh, front +x, up +z; it is mapped onto its unit box first.
        config: grid size and sampling; default gives ``SHAPE_FEATURE_DIM`` values.

    Returns:
        (config.dim,) float32, deterministic for a given mesh and config.

    Raises:
        TypeError: ``mesh`` is not a ``trimesh.Trimesh``.
        ValueError: the mesh has no triangles, zero area or non-finite vertices.
    """
    cfg = config or DEFAULT_CONFIG
    tris = _to_unit_box(_triangles(mesh))
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    cross = np.cross(b - a, c - a)
    double_area = np.linalg.norm(cross, axis=1)
    area = 0.5 * double_area
    total = float(area.sum())
    if not total > 1e-12:
        raise ValueError(f"mesh has zero surface area in its unit-box frame ({len(tris)} faces)")
    w = area / total

    # Exact area-weighted moments: E[x] = mean of vertices; E[x^2] = (a^2+b^2+c^2+ab+bc+ca)/6.
    mean = w @ ((a + b + c) / 3.0)
    second = w @ ((a * a + b * b + c * c + a * b + b * c + c * a) / 6.0)
    std = np.sqrt(np.maximum(second - mean * mean, 0.0))

    # Exact normal-direction fractions (degenerate faces carry no area, hence no weight).
    normals = np.abs(cross) / np.maximum(double_area, 1e-300)[:, None]
    dominant = np.argmax(normals, axis=1)
    normal_frac = np.bincount(dominant, weights=w, minlength=3)[:3]

    # Area-weighted surface samples for the occupancy grid (fixed seed).
    rng = np.random.default_rng(cfg.seed)
    cdf = np.cumsum(w)
    face = np.minimum(np.searchsorted(cdf, rng.random(cfg.n_samples) * cdf[-1], side="right"), len(w) - 1)
    u, v = rng.random(cfg.n_samples), rng.random(cfg.n_samples)
    su = np.sqrt(u)
    pts = ((1 - su)[:, None] * a[face] + (su * (1 - v))[:, None] * b[face] + (su * v)[:, None] * c[face])
    occ = _soft_grid(pts, int(cfg.grid))

    feature = np.concatenate([np.sqrt(occ), mean, std, normal_frac, [np.log(total / 6.0)]])
    return feature.astype(np.float32)


def compute_point_shape_feature(points: np.ndarray, normals: np.ndarray, areas: np.ndarray,
                                config: ShapeFeatureConfig | None = None) -> np.ndarray:
    """The shape feature of a surface seen as points (a partial scan), same layout as
    :func:`compute_shape_feature`.

    Each point stands for a small surface patch: its unit ``normal`` and its ``area`` (m^2). The
    points are mapped onto the unit box of *their own* bounds (a partial view gives the feature of
    the part that was seen), the patches' areas and normals are transformed by that anisotropic
    scaling (area ``A |det S| |S^-T n|``, normal ``S^-T n`` normalised, ``S = diag(1 / extent)``),
    and every group of the feature is the area-weighted version of the mesh one: the soft grid
    weights each point by its area share instead of drawing surface samples, the moments and
    normal fractions are weighted sums, and the last value is ``log(total area / 6)``. On points
    sampled densely and uniformly from a mesh with their face normals and equal areas it
    approaches the mesh feature (tests/test_shape_features.py).

    Args:
        points: (N, 3) float, the object's own frame (front +x, up +z), any scale; N >= 4.
        normals: (N, 3) float unit normals (sign ignored).
        areas: (N,) float > 0, patch areas in the points' units squared.
        config: grid size (``n_samples`` and ``seed`` are not used: nothing is sampled).

    Returns:
        (config.dim,) float32.

    Raises:
        ValueError: shapes disagree, fewer than 4 points, non-finite values, or no positive area.
    """
    cfg = config or DEFAULT_CONFIG
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    a = np.asarray(areas, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 4:
        raise ValueError(f"points must have shape (N, 3) with N >= 4, got {p.shape}")
    if n.shape != p.shape:
        raise ValueError(f"normals must have the points' shape {p.shape}, got {n.shape}")
    if a.shape != (p.shape[0],):
        raise ValueError(f"areas must have shape ({p.shape[0]},), got {a.shape}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n)) and np.all(np.isfinite(a))):
        raise ValueError("points, normals and areas must be finite")
    lo, hi = p.min(axis=0), p.max(axis=0)
    ext = np.maximum(hi - lo, 1e-6)
    u = (p - (lo + hi) / 2) / ext
    nu = n * ext
    nn = np.linalg.norm(nu, axis=1)
    area_u = np.maximum(a, 0.0) * nn / float(np.prod(ext))
    total = float(area_u.sum())
    if not total > 1e-12:
        raise ValueError(f"points carry no surface area ({len(p)} points)")
    w = area_u / total
    nu = np.abs(nu) / np.maximum(nn, 1e-300)[:, None]
    mean = w @ u
    std = np.sqrt(np.maximum(w @ (u * u) - mean * mean, 0.0))
    normal_frac = np.bincount(np.argmax(nu, axis=1), weights=w, minlength=3)[:3]
    occ = _soft_grid(u, int(cfg.grid), w)
    feature = np.concatenate([np.sqrt(np.maximum(occ, 0.0)), mean, std, normal_frac, [np.log(total / 6.0)]])
    return feature.astype(np.float32)
