"""The room as one triangle scene: floor, four walls with a door opening, ceiling, and every
object's asset mesh placed on its box.

Surfaces carry an instance id per face: the object's scene id (>= 0) for object faces, and
:data:`STRUCTURE` (-1) for the floor, walls and ceiling; each face also has a *surface kind*
(:data:`KIND_FLOOR`, :data:`KIND_WALL`, :data:`KIND_CEILING`, :data:`KIND_OBJECT`) and, for object
faces, the asset's ``material_id`` and ``style_id`` (colour of the rendered image).

Walls (documented choice, :class:`~teleop_sim.perception.config.PerceptionConfig` ``walls``):

- ``"floor"``: on the edges of the scene's floor rectangle (the generated rooms' own walls);
- ``"footprints"``: around the bounding rectangle of the objects' footprints grown by
  ``wall_margin_m`` on every side (SG-FRONT rooms have no walls; this puts them there);
- ``"auto"`` (default): ``"floor"`` when the floor rectangle has positive area and contains every
  object's footprint (1 cm tolerance), else ``"footprints"`` with a warning.

The ceiling is at ``ceiling_height_m``, raised to 5 cm above the tallest object when that pokes
through (with a warning). The door is ``door_width_m`` x ``door_height_m``, cut into the wall
nearest to the robot's first viewpoint, centred on that viewpoint's projection onto the wall
(clipped to fit): the robot enters the room through it.

Bad input: an object without an asset id, with an asset id the database lacks, with a mesh
that has no faces, zero area or non-finite vertices, or with a box that is not finite and
positive raises :class:`GeometryError` naming the object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from inc3d.graph import Scene

#: Instance id of floor, wall and ceiling faces (and of pixels that see them).
STRUCTURE = -1
#: Instance id of pixels that hit nothing.
NOTHING = -2

KIND_FLOOR, KIND_WALL, KIND_CEILING, KIND_OBJECT = 0, 1, 2, 3

WALL_MODES = ("auto", "floor", "footprints")


class GeometryError(ValueError):
    """A room whose geometry cannot be built (names the object)."""


@dataclass
class RoomGeometry:
    """One room's triangles.

    Attributes:
        vertices: (V, 3) float64, world metres.
        faces: (F, 3) int32 vertex indices.
        face_instance: (F,) int32, object id or :data:`STRUCTURE`.
        face_kind: (F,) int8 surface kind.
        face_material: (F,) int16 material id (objects), -1 for structure.
        face_style: (F,) int16 style id (objects), -1 for structure.
        face_normals: (F, 3) float64 unit normals.
        walls_rect: (4,) float ``(xmin, ymin, xmax, ymax)`` of the walls, metres.
        ceiling_m: ceiling height, metres.
        wall_mode: ``"floor"`` or ``"footprints"``, what ``"auto"`` resolved to.
        object_meshes: object id -> (vertices (n, 3), faces (m, 3)) of the placed asset.
        warnings: notes about the construction (walls synthesised, ceiling raised).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_instance: np.ndarray
    face_kind: np.ndarray
    face_material: np.ndarray
    face_style: np.ndarray
    face_normals: np.ndarray
    walls_rect: np.ndarray
    ceiling_m: float
    wall_mode: str
    object_meshes: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)


def _quad(a, b, c, d) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles of the planar quad a-b-c-d (corners in order)."""
    return np.array([a, b, c, d], dtype=np.float64), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def _wall_quads(p0, p1, height: float, door: tuple[float, float] | None, door_height: float):
    """Quads of a vertical wall from floor point p0 to p1 (2,), with an optional door opening
    ``(s0, s1)`` in metres along the wall."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))
    u = (p1 - p0) / max(length, 1e-12)

    def at(s, z):
        q = p0 + u * s
        return (q[0], q[1], z)

    out = []
    spans = [(0.0, length)] if door is None else [(0.0, door[0]), (door[1], length)]
    for s0, s1 in spans:
        if s1 - s0 > 1e-6:
            out.append(_quad(at(s0, 0), at(s1, 0), at(s1, height), at(s0, height)))
    if door is not None and height - door_height > 1e-6:
        out.append(_quad(at(door[0], door_height), at(door[1], door_height), at(door[1], height),
                         at(door[0], height)))
    return out


def resolve_walls(scene: Scene, mode: str, margin: float) -> tuple[np.ndarray, str, list[str]]:
    """The walls rectangle ``(xmin, ymin, xmax, ymax)``, the mode it came from and warnings."""
    if mode not in WALL_MODES:
        raise ValueError(f"walls must be one of {', '.join(WALL_MODES)}, got {mode!r}")
    fps = np.concatenate([o.box.footprint() for o in scene.objects]) if scene.objects else np.zeros((0, 2))
    floor = np.asarray(scene.floor, dtype=np.float64)
    floor_ok = bool(floor[2] - floor[0] > 0 and floor[3] - floor[1] > 0)
    if floor_ok and len(fps):
        floor_ok = bool(np.all(fps >= floor[:2] - 0.01) and np.all(fps <= floor[2:] + 0.01))
    if mode == "floor" and not floor_ok:
        raise GeometryError(f"scene {scene.scene_id}: walls='floor' needs a floor rectangle of positive area "
                            f"that contains every object footprint, got floor {floor.tolist()}")
    if mode == "floor" or (mode == "auto" and floor_ok):
        return floor.copy(), "floor", []
    if not len(fps):
        raise GeometryError(f"scene {scene.scene_id}: no floor rectangle and no objects to put walls around")
    rect = np.concatenate([fps.min(axis=0) - margin, fps.max(axis=0) + margin])
    warn = [] if mode == "footprints" else [
        f"scene {scene.scene_id}: floor rectangle {floor.tolist()} does not hold the objects; walls put "
        f"around their footprints with a {margin} m margin"]
    return rect, "footprints", warn


def door_span(rect: np.ndarray, entry_xy: np.ndarray, width: float) -> tuple[int, float, float]:
    """(wall index 0..3, start, end along that wall) of the door nearest to ``entry_xy``.

    Walls in order: 0 y = ymin (x rising), 1 x = xmax (y rising), 2 y = ymax (x falling),
    3 x = xmin (y falling).
    """
    x0, y0, x1, y1 = rect
    ex, ey = float(entry_xy[0]), float(entry_xy[1])
    dist = [ey - y0, x1 - ex, y1 - ey, ex - x0]
    w = int(np.argmin(dist))
    length = (x1 - x0) if w in (0, 2) else (y1 - y0)
    along = [ex - x0, ey - y0, x1 - ex, y1 - ey][w]
    width = min(width, 0.8 * length)
    s0 = float(np.clip(along - width / 2, 0.05 * length, length - 0.05 * length - width))
    return w, s0, s0 + width


def _check_mesh(oid: int, cls: str, v: np.ndarray, f: np.ndarray) -> None:
    if f.ndim != 2 or f.shape[0] == 0 or f.shape[1] != 3:
        raise GeometryError(f"object {oid} ({cls}): its mesh has no triangles (faces shape {f.shape})")
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"object {oid} ({cls}): its mesh has non-finite vertices")
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    if not area > 1e-8:
        raise GeometryError(f"object {oid} ({cls}): its mesh has zero surface area ({f.shape[0]} faces)")


def build_room_geometry(scene: Scene, assets, entry_xy=None, walls: str = "auto", wall_margin_m: float = 0.6,
                        ceiling_height_m: float = 2.8, door_width_m: float = 0.9,
                        door_height_m: float = 2.1) -> RoomGeometry:
    """The room's triangle scene (see the module docstring).

    Args:
        scene: the room (ground truth); every object needs an ``asset_id`` in ``assets``.
        assets: an :class:`inc3d.assets.AssetDatabase` with the meshes.
        entry_xy: (2,) the robot's first viewpoint (door placement); None = the walls' centre.
        walls, wall_margin_m, ceiling_height_m, door_width_m, door_height_m: see the module docstring.
    """
    if assets is None:
        raise GeometryError(f"scene {scene.scene_id}: the rendered robot needs an asset database for the meshes")
    rect, mode, warnings = resolve_walls(scene, walls, wall_margin_m)
    verts, faces, inst, kind, mat, sty = [], [], [], [], [], []
    count = 0
    object_meshes = {}

    def add(v, f, instance, k, m=-1, s=-1):
        nonlocal count
        verts.append(v)
        faces.append(f + count)
        count += len(v)
        n = len(f)
        inst.append(np.full(n, instance, np.int32))
        kind.append(np.full(n, k, np.int8))
        mat.append(np.full(n, m, np.int16))
        sty.append(np.full(n, s, np.int16))

    top = 0.0
    for o in sorted(scene.objects, key=lambda o: o.id):
        b = o.box
        if not (np.all(np.isfinite(b.centre)) and np.all(np.isfinite(b.size)) and np.all(b.size > 0)
                and np.isfinite(b.yaw)):
            raise GeometryError(f"object {o.id} ({o.cls}): its box must be finite with sizes > 0, got "
                                f"centre {b.centre.tolist()}, size {b.size.tolist()}, yaw {b.yaw}")
        if o.asset_id is None:
            raise GeometryError(f"object {o.id} ({o.cls}) has no asset_id: the rendered robot needs its mesh")
        if o.asset_id not in assets:
            raise GeometryError(f"object {o.id} ({o.cls}): asset {o.asset_id!r} is not in the asset database")
        try:
            mesh = assets.placed_mesh(o.asset_id, b)
        except Exception as exc:  # a missing or unreadable mesh file
            raise GeometryError(f"object {o.id} ({o.cls}): mesh of asset {o.asset_id!r} cannot be read: {exc}") from exc
        v = np.asarray(mesh.vertices, dtype=np.float64)
        f = np.asarray(mesh.faces, dtype=np.int64)
        _check_mesh(o.id, o.cls, v, f)
        rec = assets[o.asset_id]
        add(v, f, o.id, KIND_OBJECT, rec.material_id, rec.style_id)
        object_meshes[o.id] = (v, f)
        top = max(top, b.top)

    ceiling = float(ceiling_height_m)
    if top > ceiling - 1e-6:
        warnings.append(f"scene {scene.scene_id}: ceiling raised from {ceiling} m to {top + 0.05:.2f} m "
                        f"(tallest object top {top:.2f} m)")
        ceiling = top + 0.05
    x0, y0, x1, y1 = (float(c) for c in rect)
    v, f = _quad((x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0))
    add(v, f, STRUCTURE, KIND_FLOOR)
    v, f = _quad((x0, y0, ceiling), (x0, y1, ceiling), (x1, y1, ceiling), (x1, y0, ceiling))
    add(v, f, STRUCTURE, KIND_CEILING)
    entry = np.array([(x0 + x1) / 2, (y0 + y1) / 2]) if entry_xy is None else np.asarray(entry_xy, float)
    door_wall, s0, s1 = door_span(rect, entry, door_width_m)
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for w in range(4):
        door = (s0, s1) if w == door_wall else None
        for v, f in _wall_quads(corners[w], corners[(w + 1) % 4], ceiling, door, min(door_height_m, ceiling)):
            add(v, f, STRUCTURE, KIND_WALL)

    V = np.concatenate(verts)
    F = np.concatenate(faces).astype(np.int32)
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    normals = np.where(norm > 0, n / np.maximum(norm, 1e-300), 0.0)
    return RoomGeometry(V, F, np.concatenate(inst), np.concatenate(kind), np.concatenate(mat),
                        np.concatenate(sty), normals, np.asarray(rect, float), ceiling, mode, object_meshes,
                        warnings)
