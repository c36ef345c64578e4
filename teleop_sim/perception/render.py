"""Depth, instance and colour images by ray casting with Embree (``embreex``).

trimesh's ray queries run on Embree through ``embreex`` when it is installed
(:class:`trimesh.ray.ray_pyembree.RayMeshIntersector` wraps exactly an
``embreex.rtcore_scene.EmbreeScene`` holding an ``embreex.mesh_construction.TriangleMesh``).
This module builds that same Embree scene once per room and queries it with
``scene.run(origins, directions, output=1)``, which returns the hit distance and triangle of
every ray in one pass; trimesh's wrapper would recompute the hit points by plane intersection in
float64 and normalise the directions again, 3-5 times the cost for the same first hits
(tests/test_perception_render.py compares the two). Rays are cast in float32 (Embree's type) from
room coordinates (rooms are centred near the origin, so float32 resolves about a micrometre).

Per pixel: the range ``t`` along the unit ray, the triangle, hence the instance id
(:data:`~teleop_sim.perception.geometry.STRUCTURE` for floor/walls/ceiling,
:data:`~teleop_sim.perception.geometry.NOTHING` for no hit), and the incidence angle between the
ray and the face normal. Depth is the distance along the optical axis, ``t / |ray|``.

Sensor model (:class:`DepthModel`):

- noise: depth + N(0, sigma(z)) with ``sigma(z) = a + b (z - z0)^2`` metres, the axial noise of a
  Kinect v1 fitted by Nguyen, Izadi and Lovell (2012), "Modeling Kinect sensor noise for improved
  3D reconstruction and tracking" (3DIMPVT): ``a = 0.0012, b = 0.0019, z0 = 0.4`` (about 1.5 mm at
  0.8 m, 7 mm at 2 m, 2.5 cm at 4 m), scaled by ``scale`` (0 = noise off);
- invalid (NaN) where the true depth is outside ``[min_range, max_range]`` or the incidence angle
  exceeds ``max_incidence_deg`` (structured light and stereo drop out at grazing angles; about
  60-70 deg in PERCEPTION.md), and where nothing is hit.

Colour (stream frames and the sample frame only): a base colour per material id, mixed 25 % with
a tint per style id, shaded by ``0.35 + 0.65 cos(incidence)`` (a head light); fixed colours for the
floor, walls and ceiling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_sim.perception.camera import Intrinsics
from teleop_sim.perception.geometry import (KIND_CEILING, KIND_FLOOR, KIND_OBJECT, KIND_WALL, NOTHING,
                                            RoomGeometry)

#: Base colour per material id (RGB 0..255); ids wrap around.
MATERIAL_COLOURS = np.array([[170, 120, 70], [90, 60, 40], [200, 200, 195], [60, 60, 65], [150, 40, 40],
                             [60, 100, 150], [120, 140, 90], [210, 180, 130]], dtype=np.float64)
#: Tint per style id; ids wrap around.
STYLE_TINTS = np.array([[255, 255, 255], [255, 220, 180], [180, 200, 255], [200, 255, 200], [255, 190, 220],
                        [230, 230, 150]], dtype=np.float64)
STRUCTURE_COLOURS = {KIND_FLOOR: (150, 130, 110), KIND_WALL: (225, 222, 215), KIND_CEILING: (245, 245, 245)}


@dataclass(frozen=True)
class DepthModel:
    """The depth sensor's noise and validity (see the module docstring; metres, degrees)."""

    min_range: float
    max_range: float
    max_incidence_deg: float = 70.0
    a: float = 0.0012
    b: float = 0.0019
    z0: float = 0.4
    scale: float = 1.0

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Axial noise standard deviation (metres) at depth ``z`` (metres)."""
        return self.scale * (self.a + self.b * (np.asarray(z) - self.z0) ** 2)


@dataclass
class RenderedFrame:
    """One rendered view, (H, W) images row-major.

    Attributes:
        depth: float32 metres, noisy, NaN where invalid.
        depth_true: float32 metres, noise-free, NaN where nothing is hit (range and angle not applied).
        instance: int32 object id, STRUCTURE or NOTHING.
        cos_incidence: float32 |cos| of the angle between ray and face normal (0 where no hit).
        colour: (H, W, 3) uint8 or None when not requested.
        invalid_range: pixels dropped for range; invalid_grazing: for the incidence angle.
    """

    depth: np.ndarray
    depth_true: np.ndarray
    instance: np.ndarray
    cos_incidence: np.ndarray
    colour: np.ndarray | None
    invalid_range: int
    invalid_grazing: int


class EmbreeRenderer:
    """Casts camera rays into one room's Embree scene.

    Args:
        geometry: the room's triangles.
    """

    def __init__(self, geometry: RoomGeometry):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.geometry = geometry
        self.scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self.scene, vertices=np.ascontiguousarray(geometry.vertices, dtype=np.float32),
                     indices=np.ascontiguousarray(geometry.faces, dtype=np.int32))
        g = geometry
        colours = np.zeros((len(g.faces), 3))
        obj = g.face_kind == KIND_OBJECT
        base = MATERIAL_COLOURS[np.mod(g.face_material[obj], len(MATERIAL_COLOURS))]
        tint = STYLE_TINTS[np.mod(g.face_style[obj], len(STYLE_TINTS))]
        colours[obj] = 0.75 * base + 0.25 * base * tint / 255.0
        for kind, c in STRUCTURE_COLOURS.items():
            colours[g.face_kind == kind] = c
        self.face_colours = colours
        self._rays: dict[Intrinsics, tuple[np.ndarray, np.ndarray]] = {}

    def _camera_rays(self, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """(unit rays (N, 3), their length before normalising (N,)) in the camera frame (cached)."""
        if intr not in self._rays:
            r = intr.rays()
            n = np.linalg.norm(r, axis=1)
            self._rays[intr] = (r / n[:, None], n)
        return self._rays[intr]

    def cast(self, origin: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits of unit rays from one origin.

        Args:
            origin: (3,) world metres.
            directions: (N, 3) unit directions, world frame.

        Returns:
            (t (N,) float64 range in metres, inf for no hit; prim (N,) int64 triangle, -1 for no hit).
        """
        o = np.broadcast_to(np.asarray(origin, dtype=np.float32), directions.shape)
        res = self.scene.run(np.ascontiguousarray(o), np.ascontiguousarray(directions, dtype=np.float32), output=1)
        prim = res["primID"].astype(np.int64)
        t = np.where(prim >= 0, res["tfar"].astype(np.float64), np.inf)
        return t, prim

    def render(self, rotation: np.ndarray, position: np.ndarray, intr: Intrinsics, model: DepthModel,
               rng: np.random.Generator | None = None, colour: bool = False) -> RenderedFrame:
        """Render one view.

        Args:
            rotation: (3, 3) world-from-camera rotation; position: (3,) camera centre, metres.
            intr: intrinsics (resolution).
            model: noise and validity.
            rng: draws the depth noise (one normal per valid pixel, row-major); None = no noise.
            colour: also shade a colour image.
        """
        rays, length = self._camera_rays(intr)
        dirs = rays @ rotation.T
        t, prim = self.cast(position, dirs)
        g = self.geometry
        n = len(prim)
        idx = np.flatnonzero(prim >= 0)
        p = prim[idx]
        d_hit = t[idx] / length[idx]
        c_hit = np.abs(np.einsum("ij,ij->i", g.face_normals[p], dirs[idx]))
        depth_true = np.full(n, np.nan)
        depth_true[idx] = d_hit
        cosi = np.zeros(n)
        cosi[idx] = c_hit
        instance = np.full(n, NOTHING, dtype=np.int32)
        instance[idx] = g.face_instance[p]
        in_range = (d_hit >= model.min_range) & (d_hit <= model.max_range)
        grazing_ok = c_hit >= math.cos(math.radians(model.max_incidence_deg))
        valid = in_range & grazing_ok
        dv = d_hit[valid]
        if rng is not None and model.scale > 0:
            dv = dv + rng.standard_normal(len(dv)) * model.sigma(dv)
        depth = np.full(n, np.nan)
        depth[idx[valid]] = dv
        img = None
        if colour:
            shaded = np.zeros((n, 3))
            shaded[idx] = self.face_colours[p] * (0.35 + 0.65 * c_hit)[:, None]
            img = np.clip(np.round(shaded), 0, 255).astype(np.uint8).reshape(intr.height, intr.width, 3)
        shape = (intr.height, intr.width)
        return RenderedFrame(depth.astype(np.float32).reshape(shape), depth_true.astype(np.float32).reshape(shape),
                             instance.reshape(shape), cosi.astype(np.float32).reshape(shape), img,
                             int(np.count_nonzero(~in_range)), int(np.count_nonzero(in_range & ~grazing_ok)))
