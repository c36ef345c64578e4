"""Mesh primitives shared by the furniture families (all lengths in metres).

Object frame: front faces +x, y to the object's left, z up, floor at z = 0. Parts are joined by
concatenation (no booleans); overlapping parts are fine for rendering, Chamfer distance and the
shape feature. Every function is deterministic: no randomness here, the families draw the
parameters and pass them in.
"""

from __future__ import annotations

import numpy as np
import trimesh


class MeshPartError(ValueError):
    """A primitive asked for with a non-positive or non-finite dimension."""


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise MeshPartError(f"{name} must be > 0, got {value}")
    return value


def block(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> trimesh.Trimesh:
    """Axis-aligned box spanning [x0, x1] x [y0, y1] x [z0, z1] (12 faces)."""
    for name, lo, hi in (("x", x0, x1), ("y", y0, y1), ("z", z0, z1)):
        _positive(f"block {name} extent ({name}1 - {name}0)", hi - lo)
    return trimesh.creation.box(bounds=[[x0, y0, z0], [x1, y1, z1]])


def vcyl(x: float, y: float, z0: float, z1: float, r: float, sections: int = 16) -> trimesh.Trimesh:
    """Vertical closed cylinder of radius ``r`` standing from z0 to z1 at (x, y)."""
    h = _positive("cylinder height (z1 - z0)", z1 - z0)
    m = trimesh.creation.cylinder(radius=_positive("cylinder radius", r), height=h, sections=sections)
    m.apply_translation([x, y, (z0 + z1) / 2])
    return m


def rod(p0, p1, r: float, sections: int = 8) -> trimesh.Trimesh:
    """Closed cylinder of radius ``r`` from point p0 to point p1 (any direction)."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    _positive("rod length", np.linalg.norm(p1 - p0))
    return trimesh.creation.cylinder(radius=_positive("rod radius", r), segment=[p0, p1], sections=sections)


def frustum(x: float, y: float, z0: float, z1: float, r0: float, r1: float, sections: int = 24,
            cap_bottom: bool = True, cap_top: bool = True, sx: float = 1.0) -> trimesh.Trimesh:
    """Truncated cone about a vertical axis: radius r0 at z0, r1 at z1 (either may be 0).

    ``sx`` stretches the x radius (an elliptic section, e.g. oval table tops). Open ends (no cap)
    make lamp shades.
    """
    _positive("frustum height (z1 - z0)", z1 - z0)
    if r0 < 0 or r1 < 0 or r0 + r1 <= 0:
        raise MeshPartError(f"frustum radii must be >= 0 and not both 0, got {r0}, {r1}")
    t = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = np.stack([np.cos(t) * sx, np.sin(t)], axis=1)
    verts = [np.column_stack([x + ring[:, 0] * r0, y + ring[:, 1] * r0, np.full(sections, z0)]),
             np.column_stack([x + ring[:, 0] * r1, y + ring[:, 1] * r1, np.full(sections, z1)])]
    faces = []
    n = sections
    for i in range(n):
        j = (i + 1) % n
        faces.append([i, j, n + j])
        faces.append([i, n + j, n + i])
    v = np.concatenate(verts)
    centre_ids = []
    if cap_bottom and r0 > 0:
        centre_ids.append(("b", len(v)))
        v = np.vstack([v, [x, y, z0]])
    if cap_top and r1 > 0:
        centre_ids.append(("t", len(v)))
        v = np.vstack([v, [x, y, z1]])
    for which, c in centre_ids:
        for i in range(n):
            j = (i + 1) % n
            faces.append([c, j, i] if which == "b" else [c, n + i, n + j])
    return trimesh.Trimesh(vertices=v, faces=np.asarray(faces, dtype=np.int64), process=False)


def disc(x: float, y: float, z0: float, z1: float, r: float, sections: int = 24, sx: float = 1.0) -> trimesh.Trimesh:
    """Closed vertical cylinder, optionally elliptic (``sx`` stretches x): round and oval tops."""
    return frustum(x, y, z0, z1, r, r, sections=sections, sx=sx)


def sphere(centre, r: float, subdivisions: int = 2) -> trimesh.Trimesh:
    """Icosphere of radius ``r`` at ``centre``."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=_positive("sphere radius", r))
    m.apply_translation(np.asarray(centre, dtype=np.float64))
    return m


def dome(x: float, y: float, z_rim: float, r: float, height: float, sections: int = 16, rings: int = 5,
         downward: bool = True) -> trimesh.Trimesh:
    """Open spherical-cap shell (a pendant shade): rim of radius ``r`` at z_rim, apex ``height``
    above it (``downward=True``: the dome opens downwards, apex on top)."""
    _positive("dome radius", r)
    _positive("dome height", height)
    t = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    verts, faces = [], []
    for k in range(rings + 1):
        phi = (k / rings) * (np.pi / 2)
        rad = r * np.cos(phi)
        z = z_rim + (height * np.sin(phi) if downward else -height * np.sin(phi))
        if k == rings:
            verts.append([[x, y, z]])
        else:
            verts.append(np.column_stack([x + rad * np.cos(t), y + rad * np.sin(t), np.full(sections, z)]))
    v = np.concatenate(verts)
    n = sections
    for k in range(rings - 1):
        for i in range(n):
            j = (i + 1) % n
            a, b, c, d = k * n + i, k * n + j, (k + 1) * n + j, (k + 1) * n + i
            faces += [[a, b, c], [a, c, d]]
    apex = len(v) - 1
    for i in range(n):
        faces.append([(rings - 1) * n + i, (rings - 1) * n + (i + 1) % n, apex])
    return trimesh.Trimesh(vertices=v, faces=np.asarray(faces, dtype=np.int64), process=False)


def legs4(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, t: float,
          kind: str = "square", inset: float = 0.0) -> list[trimesh.Trimesh]:
    """Four legs under the rectangle [x0, x1] x [y0, y1], from z0 to z1, thickness ``t``.

    ``kind``: "square" (blocks), "round" (cylinders), "tapered" (thinner at the floor),
    "splayed" (feet pushed outwards by t, mid-century style).
    """
    xs = (x0 + inset + t / 2, x1 - inset - t / 2)
    ys = (y0 + inset + t / 2, y1 - inset - t / 2)
    out = []
    for x in xs:
        for y in ys:
            if kind == "square":
                out.append(block(x - t / 2, x + t / 2, y - t / 2, y + t / 2, z0, z1))
            elif kind == "round":
                out.append(vcyl(x, y, z0, z1, t / 2, sections=10))
            elif kind == "tapered":
                out.append(frustum(x, y, z0, z1, t * 0.3, t / 2, sections=10))
            elif kind == "splayed":
                dx = t if x > (x0 + x1) / 2 else -t
                dy = t if y > (y0 + y1) / 2 else -t
                out.append(rod([x + dx, y + dy, z0], [x, y, z1], t / 2, sections=8))
            else:
                raise MeshPartError(f"unknown leg kind {kind!r}; expected one of: square, round, tapered, splayed")
    return out


def join(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Concatenate parts into one mesh (no merging, no booleans)."""
    if not parts:
        raise MeshPartError("join needs at least one part")
    return trimesh.util.concatenate(list(parts))
