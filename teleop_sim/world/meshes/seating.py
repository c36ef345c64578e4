"""Seating: chair, dining_chair, stool, dressing_chair, armchair, sofa (front = the sitter's side, +x)."""

from __future__ import annotations

import numpy as np

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, disc, frustum, join, legs4, rod, sphere, vcyl

# -- chairs and stools ------------------------------------------------------------------------


def _base(kind: str, d: float, w: float, z1: float, t: float, rng, round_seat: bool) -> list:
    """Support under a seat spanning [-d/2, d/2] x [-w/2, w/2] whose underside is at z1."""
    hd, hw = d / 2, w / 2
    if kind in ("square", "round", "tapered", "splayed"):
        return legs4(-hd, hd, -hw, hw, 0.0, z1, t, kind=kind, inset=0.02 if kind != "splayed" else 0.04)
    if kind == "three":
        r = min(hd, hw) - t
        return [rod([r * np.cos(a) * 1.15, r * np.sin(a) * 1.15, 0.0], [r * np.cos(a) * 0.8, r * np.sin(a) * 0.8, z1], t / 2)
                for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    if kind == "pedestal":
        rb = min(hd, hw) * rng.uniform(0.6, 0.9)
        return [disc(0, 0, 0.0, 0.03, rb), vcyl(0, 0, 0.03, z1, rng.uniform(0.025, 0.045), sections=12)]
    if kind == "footring":
        rb = min(hd, hw) * 0.8
        ring_z = z1 * rng.uniform(0.3, 0.45)
        out = [disc(0, 0, 0.0, 0.025, rb), vcyl(0, 0, 0.025, z1, 0.03, sections=12)]
        n = 10
        for k in range(n):
            a0, a1 = 2 * np.pi * k / n, 2 * np.pi * (k + 1) / n
            out.append(rod([rb * np.cos(a0), rb * np.sin(a0), ring_z], [rb * np.cos(a1), rb * np.sin(a1), ring_z], 0.01, 6))
        return out
    if kind == "star":
        rs = min(hd, hw) * 0.95
        out = [vcyl(0, 0, 0.08, z1, 0.03, sections=12), vcyl(0, 0, 0.04, 0.1, 0.05, sections=12)]
        for k in range(5):
            a = 2 * np.pi * k / 5
            tip = [rs * np.cos(a), rs * np.sin(a), 0.06]
            out.append(rod([0, 0, 0.07], tip, 0.02, 6))
            out.append(sphere([tip[0], tip[1], 0.03], 0.03, subdivisions=1))
        return out
    if kind == "sled":
        out = []
        for y in (-hw + 0.02, hw - 0.02):
            out.append(rod([-hd, y, 0.015], [hd, y, 0.015], 0.015, 6))
            out.append(rod([hd - 0.02, y, 0.015], [hd - 0.06, y, z1], 0.015, 6))
            out.append(rod([-hd + 0.02, y, 0.015], [-hd + 0.06, y, z1], 0.015, 6))
        return out
    if kind == "cross":
        out = []
        for y in (-hw + 0.03, hw - 0.03):
            out.append(rod([-hd, y, 0.0], [hd, y, z1], 0.018, 6))
            out.append(rod([hd, y, 0.0], [-hd, y, z1], 0.018, 6))
        out.append(rod([0, -hw + 0.03, z1 / 2], [0, hw - 0.03, z1 / 2], 0.012, 6))
        return out
    if kind == "drum":
        return [disc(0, 0, 0.0, z1, min(hd, hw) * 0.9 if round_seat else min(hd, hw))]
    raise ValueError(f"unknown chair base {kind!r}")


def _back(kind: str, d: float, w: float, z0: float, h: float, bt: float, rng) -> list:
    """Backrest behind the seat: x in [-d/2, -d/2 + bt], from the seat top z0 to height h."""
    x0, x1 = -d / 2, -d / 2 + bt
    hw = w / 2
    post = 0.035
    if kind == "none":
        return []
    if kind in ("solid", "tall"):
        return [block(x0, x1, -hw, hw, z0, h)]
    if kind == "low":
        return [block(x0, x1, -hw, hw, z0, z0 + (h - z0) * 0.35)]
    posts = [block(x0, x1, -hw, -hw + post, z0, h), block(x0, x1, hw - post, hw, z0, h)]
    if kind == "frame":
        return posts + [block(x0, x1, -hw, hw, h - 0.08, h), block(x0, x1, -hw, hw, z0 + 0.1, z0 + 0.14)]
    if kind == "slat_v":
        n = int(rng.integers(3, 7))
        out = posts + [block(x0, x1, -hw, hw, h - 0.07, h)]
        for k in range(n):
            y = -hw + post + (k + 0.5) * (w - 2 * post) / n
            out.append(block(x0 + 0.005, x1 - 0.005, y - 0.012, y + 0.012, z0, h - 0.07))
        return out
    if kind == "slat_h":
        n = int(rng.integers(2, 5))
        out = list(posts)
        for k in range(n):
            z = h - k * (h - z0) * 0.8 / n
            out.append(block(x0, x1, -hw, hw, z - 0.05, z))
        return out
    if kind == "spindle":
        n = int(rng.integers(5, 9))
        out = [rod([x0 + bt / 2, -hw, h - 0.02], [x0 + bt / 2, hw, h - 0.02], 0.025, 8)]
        for k in range(n):
            y = -hw + (k + 0.5) * w / n
            out.append(vcyl(x0 + bt / 2, y, z0, h - 0.02, 0.01, sections=6))
        return out
    if kind == "curved":  # a shell wrapping around the seat, in three panels
        wing = rng.uniform(0.12, 0.2) * d
        return [block(x0, x1, -hw + 0.05, hw - 0.05, z0, h),
                block(x0, x0 + wing, -hw, -hw + 0.05, z0, h - 0.1),
                block(x0, x0 + wing, hw - 0.05, hw, z0, h - 0.1)]
    raise ValueError(f"unknown chair back {kind!r}")


def _chair(rng, spec, dims):
    back, base, arms, round_seat = spec
    d, w, h, seat_h = (rng.uniform(*r) for r in dims)
    if back in ("none", "low"):
        h = seat_h + (0.0 if back == "none" else rng.uniform(0.15, 0.25))
    seat_t = rng.uniform(0.03, 0.08)
    bt = rng.uniform(0.03, 0.07)
    parts = []
    if round_seat:
        parts.append(disc(0, 0, seat_h - seat_t, seat_h, min(d, w) / 2, sections=20))
    else:
        parts.append(block(-d / 2, d / 2, -w / 2, w / 2, seat_h - seat_t, seat_h))
    t = rng.uniform(0.03, 0.05)
    parts += _base(base, d, w, seat_h - seat_t, t, rng, round_seat)
    if back != "none":
        parts += _back(back, d, w, seat_h, max(h, seat_h + 0.12), bt, rng)
    if arms:
        za = seat_h + rng.uniform(0.18, 0.25)
        for y in (-w / 2, w / 2 - 0.05):
            parts.append(block(-d / 2, d / 2 - 0.04, y, y + 0.05, za - 0.04, za))
            parts.append(block(d / 2 - 0.1, d / 2 - 0.05, y + 0.01, y + 0.04, seat_h, za - 0.04))
    return join(parts)


CHAIR_SPECS = (
    ("tall", "star", True, False), ("solid", "star", False, False), ("frame", "round", False, False),
    ("slat_v", "square", True, False), ("spindle", "splayed", False, False), ("curved", "pedestal", False, True),
    ("slat_h", "sled", False, False), ("solid", "cross", True, False), ("low", "square", False, False),
    ("solid", "sled", True, False),
)
DINING_SPECS = (
    ("solid", "square", False, False), ("slat_v", "square", False, False), ("slat_h", "tapered", False, False),
    ("spindle", "round", False, False), ("frame", "splayed", False, False), ("tall", "square", False, False),
    ("curved", "pedestal", False, True), ("solid", "sled", False, False), ("slat_v", "round", True, False),
    ("low", "cross", False, False),
)
STOOL_SPECS = (
    ("none", "square", False, False), ("none", "three", False, True), ("none", "footring", False, True),
    ("low", "round", False, False), ("none", "splayed", False, True), ("none", "drum", False, True),
    ("none", "cross", False, False), ("none", "sled", False, False), ("none", "star", False, True),
    ("low", "tapered", False, False),
)


DRESSING_CHAIR_SPECS = (
    ("low", "round", False, True), ("curved", "tapered", False, False), ("none", "drum", False, True),
    ("solid", "splayed", False, False), ("low", "cross", False, False), ("frame", "square", False, False),
    ("none", "three", False, True), ("curved", "pedestal", False, True), ("slat_v", "round", False, False),
    ("spindle", "splayed", False, True),
)


def _describe(spec) -> str:
    back, base, arms, round_seat = spec
    words = [f"{'round' if round_seat else 'square'} seat", f"{back} back" if back != "none" else "no back",
             f"{base} base", "arms" if arms else "no arms"]
    return ", ".join(words)


def chair(rng, variant):
    return _chair(rng, CHAIR_SPECS[variant], ((0.5, 0.68), (0.46, 0.66), (0.82, 1.1), (0.43, 0.5)))


def dining_chair(rng, variant):
    return _chair(rng, DINING_SPECS[variant], ((0.44, 0.56), (0.42, 0.52), (0.8, 1.02), (0.44, 0.48)))


def stool(rng, variant):
    tall = variant in (2, 9)
    seat = (0.65, 0.8) if tall else (0.42, 0.52)
    return _chair(rng, STOOL_SPECS[variant], ((0.34, 0.44), (0.34, 0.44), seat, seat))


def dressing_chair(rng, variant):
    return _chair(rng, DRESSING_CHAIR_SPECS[variant], ((0.4, 0.5), (0.4, 0.5), (0.7, 0.85), (0.44, 0.48)))


# -- sofas and armchairs ----------------------------------------------------------------------


def _sofa(rng, seats: int, arms: str, base: str, chaise: int = 0, back: str = "cushions",
          seat_w=(0.55, 0.7), depth=(0.82, 1.0), height=(0.75, 0.95)):
    """Upholstered sofa. ``chaise``: 0 none, +1 on the left (+y), -1 on the right, 2 both (U)."""
    sw = rng.uniform(*seat_w)
    d = rng.uniform(*depth)
    h = rng.uniform(*height)
    aw = {"none": 0.0, "block": rng.uniform(0.14, 0.25), "rolled": rng.uniform(0.15, 0.22), "thin": 0.06}[arms]
    w = seats * sw + 2 * aw
    hw = w / 2
    leg_h = rng.uniform(0.06, 0.16) if base == "legs" else 0.0
    base_top = leg_h + rng.uniform(0.18, 0.26)
    cush = rng.uniform(0.1, 0.16)
    bt = rng.uniform(0.16, 0.25)
    arm_h = base_top + cush + rng.uniform(0.12, 0.22)
    x0, x1 = -d / 2, d / 2
    parts = [block(x0, x1, -hw, hw, leg_h if base == "legs" else 0.0, base_top)]
    if base == "legs":
        parts += legs4(x0, x1, -hw, hw, 0.0, leg_h, 0.05, kind="tapered", inset=0.03)
    # back
    if back == "cushions":
        parts.append(block(x0, x0 + bt * 0.6, -hw, hw, base_top, h - 0.05))
        for k in range(seats):
            y = -hw + aw + k * sw
            parts.append(block(x0 + bt * 0.6, x0 + bt, y + 0.01, y + sw - 0.01, base_top + cush, h))
    else:  # plain back panel
        parts.append(block(x0, x0 + bt, -hw, hw, base_top, h if back == "high" else base_top + (h - base_top) * 0.6))
    for k in range(seats):
        y = -hw + aw + k * sw
        parts.append(block(x0 + bt, x1 - 0.02, y + 0.01, y + sw - 0.01, base_top, base_top + cush))
    # arms
    for s in (-1, 1):
        if arms == "none":
            break
        ya, yb = (-hw, -hw + aw) if s < 0 else (hw - aw, hw)
        if arms == "rolled":
            parts.append(block(x0, x1, ya, yb, leg_h, arm_h - aw / 2))
            parts.append(rod([x0, (ya + yb) / 2, arm_h - aw / 2], [x1, (ya + yb) / 2, arm_h - aw / 2], aw / 2, 12))
        else:
            parts.append(block(x0, x1, ya, yb, leg_h if arms == "block" else base_top, arm_h))
    # chaise: a seat extension towards +x on one or both ends
    ext = rng.uniform(0.6, 0.85)
    for s in ((1, -1) if chaise == 2 else ((chaise,) if chaise else ())):
        ya, yb = (hw - aw - sw, hw - aw) if s > 0 else (-hw + aw, -hw + aw + sw)
        parts.append(block(x1, x1 + ext, ya, yb, leg_h if base == "legs" else 0.0, base_top))
        parts.append(block(x1 - 0.02, x1 + ext, ya + 0.01, yb - 0.01, base_top, base_top + cush))
        if base == "legs":
            parts += legs4(x1, x1 + ext, ya, yb, 0.0, leg_h, 0.05, kind="tapered", inset=0.03)[1::2]
        if arms != "none":
            yo = (yb, yb + aw) if s > 0 else (ya - aw, ya)
            parts.append(block(x1, x1 + ext, yo[0], yo[1], leg_h, arm_h))
    return join(parts)


SOFA_SPECS = (
    (1, "block", "legs", 0, "cushions"), (2, "block", "legs", 0, "cushions"), (3, "rolled", "plinth", 0, "cushions"),
    (4, "thin", "legs", 0, "cushions"), (3, "none", "legs", 0, "plain"), (3, "block", "plinth", 1, "cushions"),
    (4, "thin", "legs", -1, "cushions"), (2, "none", "plinth", 0, "low"), (3, "block", "legs", 0, "high"),
    (4, "block", "plinth", 2, "cushions"),
)


def sofa(rng, variant):
    seats, arms, base, chaise, back = SOFA_SPECS[variant]
    return _sofa(rng, seats, arms, base, chaise, back)


ARMCHAIR_VARIANTS = (
    "block arms, short legs", "rolled arms, plinth", "wing chair: tall back with wings, legs",
    "armless slipper chair, legs", "open wooden frame with thin arms", "round tub chair",
    "block arms, sled runners", "club chair: low back, wide arms, plinth", "reclined stepped back, thin arms",
    "egg chair on a pedestal",
)


def armchair(rng, variant):
    kw = dict(seat_w=(0.55, 0.68), depth=(0.72, 0.9), height=(0.72, 1.0))
    if variant == 0:
        return _sofa(rng, 1, "block", "legs", **kw)
    if variant == 1:
        return _sofa(rng, 1, "rolled", "plinth", **kw)
    if variant == 2:
        m = _sofa(rng, 1, "thin", "legs", back="high", seat_w=(0.55, 0.65), depth=(0.75, 0.88), height=(1.0, 1.15))
        lo, hi = m.bounds
        wings = [block(lo[0], lo[0] + 0.3, lo[1], lo[1] + 0.06, 0.5, hi[2] - 0.08),
                 block(lo[0], lo[0] + 0.3, hi[1] - 0.06, hi[1], 0.5, hi[2] - 0.08)]
        return join([m] + wings)
    if variant == 3:
        return _sofa(rng, 1, "none", "legs", back="high", **kw)
    if variant == 4:
        d, w, h = rng.uniform(0.72, 0.85), rng.uniform(0.65, 0.78), rng.uniform(0.75, 0.9)
        sh = rng.uniform(0.38, 0.45)
        parts = [block(-d / 2 + 0.05, d / 2, -w / 2 + 0.05, w / 2 - 0.05, sh - 0.12, sh),
                 block(-d / 2, -d / 2 + 0.12, -w / 2 + 0.05, w / 2 - 0.05, sh, h)]
        for y in (-w / 2 + 0.025, w / 2 - 0.025):
            parts.append(rod([d / 2 - 0.03, y, 0.0], [d / 2 - 0.03, y, sh + 0.22], 0.02))
            parts.append(rod([-d / 2 + 0.03, y, 0.0], [-d / 2 + 0.03, y, sh + 0.22], 0.02))
            parts.append(rod([-d / 2, y, sh + 0.22], [d / 2, y, sh + 0.22], 0.025))
        return join(parts)
    if variant == 5:
        r = rng.uniform(0.36, 0.44)
        h = rng.uniform(0.7, 0.82)
        sh = rng.uniform(0.4, 0.46)
        parts = [disc(0, 0, 0.0, sh, r * 0.95, sections=24), frustum(0, 0, sh - 0.05, h, r * 0.95, r, 24, cap_bottom=False),
                 disc(0.08, 0, sh, sh + 0.08, r * 0.7, sections=20)]
        # open the front: a block cushion filling the front gap suggests the seat opening
        parts.append(block(0.1, r * 1.0, -r * 0.6, r * 0.6, sh, sh + 0.1))
        return join(parts)
    if variant == 6:
        m = _sofa(rng, 1, "block", "plinth", **kw)
        lo, hi = m.bounds
        m.apply_translation([0, 0, 0.05])
        runners = [rod([lo[0], y, 0.02], [hi[0], y, 0.02], 0.02) for y in (lo[1] + 0.05, hi[1] - 0.05)]
        return join([m] + runners)
    if variant == 7:
        return _sofa(rng, 1, "block", "plinth", back="low", seat_w=(0.55, 0.62), depth=(0.85, 0.95), height=(0.9, 1.0))
    if variant == 8:
        d, w, h = rng.uniform(0.8, 0.95), rng.uniform(0.62, 0.75), rng.uniform(0.85, 1.0)
        sh = rng.uniform(0.35, 0.42)
        parts = [block(-d / 2 + 0.2, d / 2, -w / 2, w / 2, sh - 0.12, sh)]
        steps = 4
        for k in range(steps):  # the back leans: each higher step sits further back
            xo = -d / 2 + (steps - 1 - k) * 0.05
            parts.append(block(xo, xo + 0.2, -w / 2 + 0.04, w / 2 - 0.04,
                               sh + k * (h - sh) / steps - 0.04, sh + (k + 1) * (h - sh) / steps))
        for y in (-w / 2 + 0.02, w / 2 - 0.02):
            parts.append(rod([d / 2 - 0.03, y, 0.0], [-d / 2 + 0.1, y, sh + 0.2], 0.02))
            parts.append(rod([-d / 2 + 0.05, y, 0.0], [d / 2 - 0.1, y, sh + 0.2], 0.02))
        return join(parts)
    if variant == 9:
        r = rng.uniform(0.36, 0.45)
        h = rng.uniform(1.0, 1.25)
        shell = sphere([0, 0, 0.0], 1.0, subdivisions=2)
        shell.apply_scale([r, r, (h - 0.3) / 2])
        shell.apply_translation([-0.05, 0, 0.3 + (h - 0.3) / 2])
        parts = [shell, disc(0.05, 0, 0.42, 0.52, r * 0.8, sections=20), vcyl(0, 0, 0.0, 0.35, 0.04, 12), disc(0, 0, 0, 0.03, r * 0.8)]
        return join(parts)
    raise ValueError(f"armchair variant {variant} out of range")


FAMILIES = {
    "chair": Family("chair", tuple(_describe(s) for s in CHAIR_SPECS), chair),
    "dining_chair": Family("dining_chair", tuple(_describe(s) for s in DINING_SPECS), dining_chair),
    "stool": Family("stool", tuple(_describe(s) for s in STOOL_SPECS), stool),
    "dressing_chair": Family("dressing_chair", tuple(_describe(s) for s in DRESSING_CHAIR_SPECS), dressing_chair),
    "armchair": Family("armchair", ARMCHAIR_VARIANTS, armchair),
    "sofa": Family("sofa", tuple(
        f"{s[0]} seat{'s' if s[0] > 1 else ''}, {s[1]} arms, {s[2]}, "
        + {0: "straight", 1: "L-shape (chaise left)", -1: "L-shape (chaise right)", 2: "U-shape (two chaises)"}[s[3]]
        + f", {s[4]} back" for s in SOFA_SPECS), sofa),
}
