"""Lighting: lamp (table and floor lamps), pendant_lamp (hung from the ceiling by a cord) and
ceiling_lamp (flush or semi-flush on the ceiling).

A pendant lamp's box spans from its lowest point up to the ceiling mount: the top of its
extents is the ceiling canopy, so the world places it with its box top at the ceiling height.
Lamp shades are open surfaces (no caps), as in real lamp meshes.
"""

from __future__ import annotations

import numpy as np

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, disc, dome, frustum, join, rod, sphere, vcyl

LAMP_VARIANTS = (
    "table: disc base, stem, cone shade", "table: round jar base, drum shade", "table: square base, stem, cylinder shade",
    "table: mushroom dome on a column", "table: globe on a short stem", "floor: tripod legs, drum shade",
    "floor: disc base, tall stem, cone shade", "floor: arc lamp with a hanging dome",
    "floor: light column", "table: desk lamp with a jointed arm and small cone",
)


def lamp(rng, v):
    table = v in (0, 1, 2, 3, 4, 9)
    h = rng.uniform(0.4, 0.7) if table else rng.uniform(1.4, 1.8)
    rs = rng.uniform(0.12, 0.22) if table else rng.uniform(0.18, 0.28)
    sh = rs * rng.uniform(0.8, 1.3)  # shade height
    parts = []
    if v == 0:
        parts += [disc(0, 0, 0.0, 0.03, rs * 0.55), vcyl(0, 0, 0.03, h - sh * 0.6, 0.012, 8),
                  frustum(0, 0, h - sh, h, rs, rs * 0.55, 24, cap_bottom=False, cap_top=False)]
    elif v == 1:
        rb = rs * rng.uniform(0.55, 0.75)
        jar = sphere([0, 0, 0], 1.0, 2)
        jar.apply_scale([rb, rb, (h - sh) * 0.4])
        jar.apply_translation([0, 0, (h - sh) * 0.4])
        parts += [jar, vcyl(0, 0, (h - sh) * 0.75, h - sh * 0.5, 0.012, 8),
                  frustum(0, 0, h - sh, h, rs, rs, 24, cap_bottom=False, cap_top=False)]
    elif v == 2:
        b = rs * 0.8
        parts += [block(-b / 2, b / 2, -b / 2, b / 2, 0.0, 0.05), block(-0.012, 0.012, -0.012, 0.012, 0.05, h - sh * 0.5),
                  frustum(0, 0, h - sh * 1.2, h, rs * 0.8, rs * 0.8, 24, cap_bottom=False, cap_top=False)]
    elif v == 3:
        rc = rng.uniform(0.04, 0.07)
        parts += [disc(0, 0, 0.0, 0.03, rs * 0.6), vcyl(0, 0, 0.03, h - sh * 0.4, rc, 16),
                  dome(0, 0, h - sh * 0.6, rs, sh * 0.6, downward=True)]
    elif v == 4:
        rg = rs * 0.9
        parts += [disc(0, 0, 0.0, 0.025, rg * 0.6), vcyl(0, 0, 0.025, h - 2 * rg + 0.02, 0.02, 8),
                  sphere([0, 0, h - rg], rg, 2)]
    elif v == 5:
        leg_top = h - sh
        for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3):
            parts.append(rod([rs * 1.1 * np.cos(a), rs * 1.1 * np.sin(a), 0.0], [0, 0, leg_top], 0.012, 6))
        parts += [vcyl(0, 0, leg_top - 0.1, h - sh * 0.5, 0.012, 8),
                  frustum(0, 0, h - sh, h, rs, rs, 24, cap_bottom=False, cap_top=False)]
    elif v == 6:
        parts += [disc(0, 0, 0.0, 0.03, rs * 0.7), vcyl(0, 0, 0.03, h - sh * 0.6, 0.012, 8),
                  frustum(0, 0, h - sh, h, rs * 1.1, rs * 0.5, 24, cap_bottom=False, cap_top=False)]
    elif v == 7:
        h = rng.uniform(1.8, 2.1)
        reach = rng.uniform(0.9, 1.4)
        b = 0.3
        parts.append(block(-reach / 2 - b / 2, -reach / 2 + b / 2, -b / 2, b / 2, 0.0, 0.06))
        n = 10
        pts = [(-reach / 2 + reach * (1 - np.cos(t * np.pi / 2)), 0.0, 0.06 + (h - 0.06) * np.sin(t * np.pi * 0.55) / np.sin(np.pi * 0.55))
               for t in np.linspace(0, 1, n)]
        for p0, p1 in zip(pts[:-1], pts[1:]):
            parts.append(rod(p0, p1, 0.012, 6))
        tip = pts[-1]
        parts.append(dome(tip[0], tip[1], tip[2] - sh * 0.6, rs, sh * 0.5, downward=True))
    elif v == 8:
        b = rng.uniform(0.15, 0.25)
        parts += [block(-b / 2, b / 2, -b / 2, b / 2, 0.0, 0.04), block(-b / 3, b / 3, -b / 3, b / 3, 0.04, h)]
    elif v == 9:
        base_r = rs * 0.6
        z1 = h * 0.55
        reach = rng.uniform(0.25, 0.4)
        elbow = [reach * 0.5, 0.0, h * 0.95]
        head = [reach, 0.0, h * 0.75]
        parts += [disc(0, 0, 0.0, 0.03, base_r), rod([0, 0, 0.03], [0.0, 0, z1], 0.01, 6),
                  rod([0, 0, z1], elbow, 0.01, 6), rod(elbow, head, 0.01, 6),
                  frustum(head[0], 0, head[2] - 0.12, head[2], 0.08, 0.03, 16, cap_bottom=False, cap_top=True)]
    else:
        raise ValueError(f"lamp variant {v} out of range")
    return join(parts)


PENDANT_VARIANTS = (
    "dome shade", "cone shade", "drum shade", "globe", "chandelier with candle arms",
    "cluster of three globes at different drops", "linear bar on two cords", "ring on three cords",
    "bell: dome over a cylinder", "two stacked cones",
)


def _cord(x, y, z0, z1):
    return vcyl(x, y, z0, z1, 0.005, sections=6)


#: Length of the cord between the highest point of the shade and the ceiling mount (m).
CORD_RANGE = (0.25, 0.8)
CANOPY_T = 0.03  # canopy (ceiling mount) thickness


def pendant_lamp(rng, v):
    """Shade parts are built from z = 0 up; each hook (x, y, z) gets a cord up to the canopy."""
    rs = rng.uniform(0.12, 0.3)
    sh = rs * rng.uniform(0.5, 1.0)
    parts, hooks = [], [(0.0, 0.0, sh)]
    if v == 0:
        parts.append(dome(0, 0, 0.0, rs, sh, downward=True))
    elif v == 1:
        parts.append(frustum(0, 0, 0.0, sh, rs, 0.03, 24, cap_bottom=False, cap_top=True))
    elif v == 2:
        parts += [frustum(0, 0, 0.0, sh, rs, rs, 24, cap_bottom=False, cap_top=False), rod([-rs, 0, sh], [rs, 0, sh], 0.004, 4)]
    elif v == 3:
        parts.append(sphere([0, 0, rs], rs, 2))
        hooks = [(0.0, 0.0, 2 * rs)]
    elif v == 4:
        n = int(rng.integers(5, 9))
        arm_z = sh * 0.5
        parts.append(vcyl(0, 0, 0.0, arm_z + 0.1, 0.02, 10))
        for k in range(n):
            a = 2 * np.pi * k / n
            tip = [rs * np.cos(a), rs * np.sin(a), arm_z]
            parts += [rod([0, 0, arm_z - 0.05], tip, 0.008, 6), vcyl(tip[0], tip[1], arm_z, arm_z + 0.1, 0.012, 8)]
        hooks = [(0.0, 0.0, arm_z + 0.1)]
    elif v == 5:
        r = rs * 0.5
        drops = sorted(rng.uniform(0.0, 0.4, size=3))
        hooks = []
        for k, a in enumerate((0.0, 2 * np.pi / 3, 4 * np.pi / 3)):
            x, y = 1.3 * r * np.cos(a), 1.3 * r * np.sin(a)
            parts.append(sphere([x, y, drops[k] + r], r, 2))
            hooks.append((x, y, drops[k] + 2 * r))
    elif v == 6:
        length = rng.uniform(0.8, 1.4)
        parts.append(block(-0.05, 0.05, -length / 2, length / 2, 0.0, 0.06))
        hooks = [(0.0, y, 0.06) for y in (-length / 2 + 0.1, length / 2 - 0.1)]
    elif v == 7:
        n = 16
        ring = [(rs * np.cos(2 * np.pi * k / n), rs * np.sin(2 * np.pi * k / n), 0.02) for k in range(n)]
        for k in range(n):
            parts.append(rod(ring[k], ring[(k + 1) % n], 0.02, 6))
        hooks = [ring[k] for k in range(0, n, n // 3 + 1)]  # three wires meeting at the canopy
    elif v == 8:
        parts += [dome(0, 0, sh * 0.6, rs, sh * 0.8, downward=True),
                  frustum(0, 0, 0.0, sh * 0.6, rs, rs, 24, cap_bottom=False, cap_top=False)]
        hooks = [(0.0, 0.0, sh * 1.4)]
    elif v == 9:
        parts += [frustum(0, 0, 0.0, sh * 0.8, rs, rs * 0.5, 24, cap_bottom=False, cap_top=False),
                  frustum(0, 0, sh * 0.8, sh * 1.6, rs * 0.6, 0.03, 24, cap_bottom=False, cap_top=True)]
        hooks = [(0.0, 0.0, sh * 1.6)]
    else:
        raise ValueError(f"pendant_lamp variant {v} out of range")
    shade_top = max(float(np.asarray(p.bounds)[1, 2]) for p in parts)
    top = shade_top + rng.uniform(*CORD_RANGE) + CANOPY_T
    hx = [h[0] for h in hooks]
    hy = [h[1] for h in hooks]
    if v == 7:  # wires converge on a small canopy
        parts += [rod([x, y, z], [0.0, 0.0, top - CANOPY_T], 0.004, 4) for x, y, z in hooks]
        parts.append(disc(0, 0, top - CANOPY_T, top, 0.07, sections=16))
    else:
        parts += [_cord(x, y, z - 0.01, top - CANOPY_T) for x, y, z in hooks]
        if len(hooks) == 1:
            parts.append(disc(hx[0], hy[0], top - CANOPY_T, top, 0.07, sections=16))
        else:
            parts.append(block(min(hx) - 0.04, max(hx) + 0.04, min(hy) - 0.04, max(hy) + 0.04, top - CANOPY_T, top))
    return join(parts)


CEILING_VARIANTS = (
    "flat disc", "flush dome", "flush drum", "ring on three short stems", "square panel",
    "semi-flush bowl on a short rod", "spot bar: three cylinders on a plate", "sputnik: sphere with radiating rods",
    "flush cone (frustum narrowing downwards)", "three tiered discs",
)


def ceiling_lamp(rng, v):
    """Flush and semi-flush lights; built hanging down from the ceiling plane at z = top."""
    r = rng.uniform(0.15, 0.4)
    h = rng.uniform(0.06, 0.15)
    if v == 0:
        parts = [disc(0, 0, 0.0, 0.03, r * 0.5, sections=16), disc(0, 0, -h * 0.5, 0.0, r, sections=32)]
    elif v == 1:
        parts = [disc(0, 0, 0.0, 0.02, r * 0.9, sections=32), dome(0, 0, 0.0, r, h * 1.5, downward=False)]
    elif v == 2:
        parts = [frustum(0, 0, -h * 1.5, 0.0, r, r, 32, cap_bottom=True, cap_top=True)]
    elif v == 3:
        n = 16
        z = -rng.uniform(0.1, 0.25)
        ring = [(r * np.cos(2 * np.pi * k / n), r * np.sin(2 * np.pi * k / n), z) for k in range(n)]
        parts = [rod(ring[k], ring[(k + 1) % n], 0.025, 6) for k in range(n)]
        parts += [rod(ring[k], [ring[k][0] * 0.3, ring[k][1] * 0.3, 0.0], 0.006, 4) for k in (0, 5, 10)]
        parts.append(disc(0, 0, -0.02, 0.0, 0.08, sections=16))
    elif v == 4:
        a = r * rng.uniform(1.2, 1.8)
        parts = [block(-a / 2, a / 2, -a / 2, a / 2, -0.05, 0.0), block(-a / 2 + 0.02, a / 2 - 0.02, -a / 2 + 0.02, a / 2 - 0.02, -0.06, -0.05)]
    elif v == 5:
        drop = rng.uniform(0.15, 0.3)
        parts = [disc(0, 0, -0.03, 0.0, 0.08, sections=16), vcyl(0, 0, -drop, -0.03, 0.01, 8),
                 dome(0, 0, -drop, r, h * 1.5, downward=False)]
    elif v == 6:
        length = rng.uniform(0.5, 0.9)
        parts = [block(-0.05, 0.05, -length / 2, length / 2, -0.03, 0.0)]
        for y in (-length / 3, 0.0, length / 3):
            parts += [vcyl(0, y, -0.06, -0.03, 0.012, 6), vcyl(0.03, y, -0.18, -0.06, 0.04, 12)]
    elif v == 7:
        drop = rng.uniform(0.2, 0.35)
        parts = [disc(0, 0, -0.03, 0.0, 0.07, sections=16), vcyl(0, 0, -drop, -0.03, 0.012, 8), sphere([0, 0, -drop], 0.06, 1)]
        for k in range(12):
            phi, th = np.arccos(1 - 2 * (k + 0.5) / 12), np.pi * (1 + 5 ** 0.5) * k
            tip = np.array([np.sin(phi) * np.cos(th), np.sin(phi) * np.sin(th), np.cos(phi)]) * r
            tip[2] = min(tip[2], drop - 0.05)
            parts += [rod([0, 0, -drop], [tip[0], tip[1], -drop + tip[2]], 0.006, 4),
                      sphere([tip[0], tip[1], -drop + tip[2]], 0.025, 1)]
    elif v == 8:
        parts = [frustum(0, 0, -h * 2.5, 0.0, r * 0.3, r, 32, cap_bottom=True, cap_top=True)]
    elif v == 9:
        parts = [vcyl(0, 0, -h * 2.2, 0.0, 0.015, 8)]
        for k in range(3):
            parts.append(disc(0, 0, -(k + 1) * h * 0.7, -(k + 1) * h * 0.7 + 0.02, r * (1 - 0.25 * k), sections=32))
    else:
        raise ValueError(f"ceiling_lamp variant {v} out of range")
    return join(parts)


FAMILIES = {
    "lamp": Family("lamp", LAMP_VARIANTS, lamp),
    "pendant_lamp": Family("pendant_lamp", PENDANT_VARIANTS, pendant_lamp),
    "ceiling_lamp": Family("ceiling_lamp", CEILING_VARIANTS, ceiling_lamp),
}
