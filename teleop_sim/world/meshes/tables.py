"""Tables: desk, coffee_table, corner_side_table, dining_table, console_table, round_end_table,
dressing_table (front = the user's side, +x)."""

from __future__ import annotations

import numpy as np

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, disc, join, legs4, rod, vcyl


def _top(shape: str, d: float, w: float, z0: float, z1: float):
    if shape == "rect":
        return block(-d / 2, d / 2, -w / 2, w / 2, z0, z1)
    if shape == "round":
        return disc(0, 0, z0, z1, w / 2, sections=32)
    if shape == "oval":
        return disc(0, 0, z0, z1, w / 2, sections=32, sx=d / w)
    raise ValueError(f"unknown table top {shape!r}")


def _support(kind: str, shape: str, d: float, w: float, z1: float, rng) -> list:
    """Support under a top of footprint d x w whose underside is at z1."""
    hd, hw = d / 2, w / 2
    t = rng.uniform(0.04, 0.07)
    # legs of round tops sit inside the circle
    k = 0.62 if shape in ("round", "oval") else 1.0
    if kind in ("square", "round", "tapered", "splayed"):
        return legs4(-hd * k, hd * k, -hw * k, hw * k, 0.0, z1, t, kind=kind, inset=0.03)
    if kind == "three":
        r = min(hd, hw) * 0.7
        return [rod([r * 1.2 * np.cos(a), r * 1.2 * np.sin(a), 0.0], [r * 0.8 * np.cos(a), r * 0.8 * np.sin(a), z1], t / 2)
                for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    if kind == "pedestal":
        rb = min(hd, hw) * rng.uniform(0.45, 0.7)
        return [disc(0, 0, 0.0, 0.04, rb, sections=24, sx=d / w if shape == "oval" else 1.0),
                vcyl(0, 0, 0.04, z1, rng.uniform(0.05, 0.1), sections=16)]
    if kind == "double_pedestal":
        out = []
        for y in (-hw * 0.5, hw * 0.5):
            out += [disc(0, y, 0.0, 0.04, min(hd, hw) * 0.45, sections=20), vcyl(0, y, 0.04, z1, 0.06, sections=12)]
        return out
    if kind == "trestle":
        out = []
        for y in (-hw + 0.15, hw - 0.15):
            out += [block(-hd * 0.8, hd * 0.8, y - 0.04, y + 0.04, 0.0, 0.06),
                    block(-0.04, 0.04, y - 0.04, y + 0.04, 0.06, z1)]
        out.append(block(-0.03, 0.03, -hw + 0.15, hw - 0.15, z1 * 0.35, z1 * 0.35 + 0.06))
        return out
    if kind == "panel_ends":
        pt = rng.uniform(0.03, 0.06)
        return [block(-hd, hd, -hw, -hw + pt, 0.0, z1), block(-hd, hd, hw - pt, hw, 0.0, z1)]
    if kind == "sled":
        out = []
        for y in (-hw + 0.04, hw - 0.04):
            out += [block(-hd + 0.02, hd - 0.02, y - 0.02, y + 0.02, 0.0, 0.03),
                    block(-hd + 0.02, -hd + 0.06, y - 0.02, y + 0.02, 0.0, z1),
                    block(hd - 0.06, hd - 0.02, y - 0.02, y + 0.02, 0.0, z1)]
        return out
    if kind == "x":
        out = []
        for y in (-hw + 0.1, hw - 0.1):
            out += [rod([-hd + 0.05, y, 0.0], [hd - 0.05, y, z1], 0.025, 8), rod([hd - 0.05, y, 0.0], [-hd + 0.05, y, z1], 0.025, 8)]
        out.append(rod([0, -hw + 0.1, z1 / 2], [0, hw - 0.1, z1 / 2], 0.02, 8))
        return out
    if kind == "block":
        return [block(-hd + 0.03, hd - 0.03, -hw + 0.03, hw - 0.03, 0.0, z1)] if shape == "rect" else \
            [disc(0, 0, 0.0, z1, min(hd, hw) * 0.9, sections=28)]
    raise ValueError(f"unknown table support {kind!r}")


def _table(rng, spec, dims):
    shape, support, extra = spec
    d, w, h = (rng.uniform(*r) for r in dims)
    if shape == "round":
        d = w
    tt = rng.uniform(0.025, 0.05)
    parts = [_top(shape, d, w, h - tt, h)]
    z1 = h - tt
    hd, hw = d / 2, w / 2
    if "apron" in extra and shape == "rect":
        parts.append(block(-hd + 0.04, hd - 0.04, -hw + 0.04, hw - 0.04, z1 - 0.08, z1))
    if "drawers" in extra:
        parts.append(block(-hd + 0.03, hd - 0.03, -hw + 0.05, hw - 0.05, z1 - 0.14, z1))
        n = int(rng.integers(1, 4))
        for k in range(n):
            y0 = -hw + 0.07 + k * (w - 0.14) / n
            parts.append(block(hd - 0.03, hd - 0.015, y0 + 0.01, y0 + (w - 0.14) / n - 0.01, z1 - 0.12, z1 - 0.02))
        z1 -= 0.14
    parts += _support(support, shape, d, w, z1, rng)
    if "shelf" in extra:
        zs = rng.uniform(0.08, 0.2) * h
        if shape == "rect":
            parts.append(block(-hd + 0.04, hd - 0.04, -hw + 0.04, hw - 0.04, zs, zs + 0.025))
        else:
            parts.append(disc(0, 0, zs, zs + 0.025, min(hd, hw) * 0.7, sections=24))
    if "stretchers" in extra:
        zs = h * 0.2
        for y in (-hw + 0.06, hw - 0.06):
            parts.append(block(-hd + 0.06, hd - 0.06, y - 0.015, y + 0.015, zs, zs + 0.04))
        parts.append(block(-0.015, 0.015, -hw + 0.06, hw - 0.06, zs, zs + 0.04))
    if "open_box" in extra:  # a cube side table: bottom plate, side panels and back
        parts += [block(-hd, hd, -hw, hw, 0.0, 0.03), block(-hd, -hd + 0.02, -hw, hw, 0.0, z1)]
    return join(parts)


def _pedestal_box(x0, x1, y0, y1, z1, n_drawers):
    parts = [block(x0, x1, y0, y1, 0.0, z1)]
    for k in range(n_drawers):
        z = 0.04 + k * (z1 - 0.06) / n_drawers
        parts.append(block(x1, x1 + 0.015, y0 + 0.02, y1 - 0.02, z + 0.01, z + (z1 - 0.06) / n_drawers - 0.01))
    return parts


def desk(rng, variant):
    d, w, h = rng.uniform(0.55, 0.8), rng.uniform(1.0, 1.8), rng.uniform(0.72, 0.78)
    tt = rng.uniform(0.025, 0.04)
    hd, hw, z1 = d / 2, w / 2, h - tt
    pw = rng.uniform(0.38, 0.45)
    parts = [block(-hd, hd, -hw, hw, z1, h)]
    if variant == 0:
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.05, "square", 0.02)
    elif variant == 1:
        parts += _support("panel_ends", "rect", d, w, z1, rng)
    elif variant == 2:
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, -hw + 0.02, -hw + pw, z1, 3)
        parts += legs4(-hd, hd, hw - 0.08, hw, 0.0, z1, 0.05, "square", 0.02)
    elif variant == 3:
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, -hw + 0.02, -hw + pw, z1, 3)
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, hw - pw, hw - 0.02, z1, 2)
    elif variant == 4:  # L-shape: a return along +x on the left (+y) side
        ret = rng.uniform(0.7, 1.0)
        parts.append(block(hd, hd + ret, hw - 0.5, hw, z1, h))
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.05, "square", 0.02)
        parts += _pedestal_box(hd, hd + ret - 0.02, hw - 0.48, hw - 0.02, z1, 2)
    elif variant == 5:  # hutch: an open shelf unit on the back half of the top
        hh = rng.uniform(0.5, 0.9)
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.05, "round", 0.02)
        parts += [block(-hd, -hd + 0.3, -hw, -hw + 0.02, h, h + hh), block(-hd, -hd + 0.3, hw - 0.02, hw, h, h + hh),
                  block(-hd, -hd + 0.3, -hw, hw, h + hh - 0.02, h + hh), block(-hd, -hd + 0.3, -hw, hw, h + hh / 2 - 0.01, h + hh / 2 + 0.01),
                  block(-hd, -hd + 0.015, -hw, hw, h, h + hh)]
    elif variant == 6:
        parts += _support("trestle", "rect", d, w, z1, rng)
    elif variant == 7:  # legs plus a modesty panel at the back
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.04, "square", 0.02)
        parts.append(block(-hd + 0.02, -hd + 0.04, -hw + 0.06, hw - 0.06, z1 * 0.45, z1))
    elif variant == 8:
        parts += _support("sled", "rect", d, w, z1, rng)
    elif variant == 9:  # writing desk: a drawer row under the top, tapered legs
        parts.append(block(-hd + 0.02, hd - 0.02, -hw + 0.03, hw - 0.03, z1 - 0.15, z1))
        for k in range(3):
            y0 = -hw + 0.05 + k * (w - 0.1) / 3
            parts.append(block(hd - 0.02, hd - 0.005, y0 + 0.01, y0 + (w - 0.1) / 3 - 0.01, z1 - 0.13, z1 - 0.02))
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1 - 0.15, 0.05, "tapered", 0.01)
    else:
        raise ValueError(f"desk variant {variant} out of range")
    return join(parts)


DESK_VARIANTS = (
    "four square legs", "panel ends", "drawer pedestal on the right, legs on the left",
    "two drawer pedestals", "L-shape with a return and pedestal", "hutch shelves on top, round legs",
    "trestle", "legs and modesty panel", "sled frames", "writing desk: drawer row, tapered legs",
)

COFFEE_SPECS = (
    ("rect", "square", ("shelf",)), ("round", "pedestal", ()), ("round", "three", ()), ("rect", "panel_ends", ()),
    ("oval", "pedestal", ()), ("rect", "block", ()), ("rect", "sled", ()), ("round", "tapered", ("shelf",)),
    ("rect", "x", ()), ("rect", "tapered", ("drawers",)),
)
SIDE_SPECS = (
    ("rect", "square", ()), ("round", "pedestal", ()), ("round", "three", ()), ("rect", "panel_ends", ("open_box",)),
    ("rect", "round", ("shelf",)), ("rect", "none", ("c_frame",)), ("round", "block", ()), ("rect", "panel_ends", ()),
    ("rect", "x", ()), ("rect", "tapered", ("drawers",)),
)
DINING_SPECS = (
    ("rect", "square", ("apron",)), ("rect", "trestle", ()), ("round", "pedestal", ()), ("round", "square", ()),
    ("oval", "double_pedestal", ()), ("rect", "sled", ()), ("rect", "x", ()), ("rect", "panel_ends", ()),
    ("rect", "splayed", ()), ("rect", "round", ("stretchers",)),
)


def _describe(spec) -> str:
    shape, support, extra = spec
    return ", ".join([f"{shape} top", f"{support} support" if support != "none" else "no legs"] + list(extra))


def coffee_table(rng, variant):
    shape = COFFEE_SPECS[variant][0]
    dims = ((0.7, 1.0), (0.7, 1.0), (0.35, 0.45)) if shape == "round" else ((0.5, 0.8), (0.9, 1.4), (0.35, 0.48))
    return _table(rng, COFFEE_SPECS[variant], dims)


def corner_side_table(rng, variant):
    spec = SIDE_SPECS[variant]
    if spec[1] == "none":  # C-shaped: top, one side panel and a base plate, open on the other side
        d, w, h = rng.uniform(0.35, 0.5), rng.uniform(0.4, 0.55), rng.uniform(0.5, 0.65)
        tt = 0.03
        parts = [block(-d / 2, d / 2, -w / 2, w * 0.3, h - tt, h), block(-d / 2, d / 2, -w / 2, -w / 2 + 0.03, 0.0, h - tt),
                 block(-d / 2, d / 2, -w / 2, w / 2, 0.0, 0.03)]
        return join(parts)
    return _table(rng, spec, ((0.4, 0.6), (0.4, 0.6), (0.45, 0.65)))


def dining_table(rng, variant):
    shape = DINING_SPECS[variant][0]
    if shape == "round":
        dims = ((0.9, 1.3), (0.9, 1.3), (0.73, 0.77))
    elif variant == 8:
        dims = ((0.85, 1.05), (0.85, 1.05), (0.73, 0.77))
    else:
        dims = ((0.8, 1.0), (1.3, 2.0), (0.73, 0.77))
    return _table(rng, DINING_SPECS[variant], dims)


CONSOLE_SPECS = (
    ("rect", "square", ()), ("rect", "panel_ends", ()), ("rect", "trestle", ()), ("rect", "x", ()),
    ("rect", "sled", ()), ("rect", "tapered", ("shelf",)), ("rect", "tapered", ("drawers",)),
    ("rect", "round", ("stretchers",)), ("oval", "three", ()), ("rect", "block", ()),
)
ROUND_END_SPECS = (
    ("round", "pedestal", ()), ("round", "three", ()), ("round", "tapered", ()), ("round", "block", ()),
    ("round", "square", ("shelf",)), ("round", "x", ()), ("round", "double_pedestal", ()), ("round", "splayed", ("shelf",)),
    ("round", "pedestal", ("shelf",)), ("round", "panel_ends", ("shelf",)),
)


def console_table(rng, variant):
    return _table(rng, CONSOLE_SPECS[variant], ((0.3, 0.45), (1.0, 1.45), (0.75, 0.85)))


def round_end_table(rng, variant):
    return _table(rng, ROUND_END_SPECS[variant], ((0.4, 0.6), (0.4, 0.6), (0.45, 0.62)))


DRESSING_VARIANTS = (
    "legs, rectangular mirror", "legs, round mirror", "drawer pedestal, tri-fold mirror", "drawer row, no mirror",
    "panel ends, tall mirror", "two pedestals, arched (stepped) mirror", "open shelf below, round mirror",
    "console legs, mirror with side shelves", "round top on a pedestal, round mirror",
    "legs and low shelf, tall mirror with side lights",
)


def _mirror(kind: str, x0: float, w: float, z0: float, rng) -> list:
    if kind == "rect":
        mh = rng.uniform(0.5, 0.8)
        return [block(x0, x0 + 0.03, -w * 0.3, w * 0.3, z0, z0 + mh)]
    if kind == "round":
        r = min(w * 0.3, rng.uniform(0.25, 0.4))
        return [rod([x0, 0, z0 + r], [x0 + 0.03, 0, z0 + r], r, 24), block(x0, x0 + 0.03, -0.04, 0.04, z0, z0 + 0.05)]
    if kind == "trifold":
        mh = rng.uniform(0.5, 0.7)
        return [block(x0, x0 + 0.03, -w * 0.2, w * 0.2, z0, z0 + mh),
                block(x0, x0 + 0.15, -w * 0.36, -w * 0.2, z0, z0 + mh * 0.85),
                block(x0, x0 + 0.15, w * 0.2, w * 0.36, z0, z0 + mh * 0.85)]
    if kind == "tall":
        return [block(x0, x0 + 0.03, -w * 0.35, w * 0.35, z0, z0 + rng.uniform(0.9, 1.1))]
    if kind == "arched":
        out, hh = [], rng.uniform(0.5, 0.7)
        for k in range(4):
            f = 1 - 0.2 * k
            out.append(block(x0, x0 + 0.03, -w * 0.3 * f, w * 0.3 * f, z0 + k * hh / 4, z0 + (k + 1) * hh / 4 + 0.01))
        return out
    if kind == "shelves":
        mh = rng.uniform(0.5, 0.7)
        out = [block(x0, x0 + 0.03, -w * 0.25, w * 0.25, z0, z0 + mh)]
        for s_ in (-1, 1):
            y0, y1 = sorted((s_ * w * 0.27, s_ * w * 0.45))
            out += [block(x0, x0 + 0.18, y0, y1, z0 + k * mh / 3, z0 + k * mh / 3 + 0.02) for k in range(3)]
            out.append(block(x0, x0 + 0.18, y1 - 0.02 if s_ > 0 else y0, y1 if s_ > 0 else y0 + 0.02, z0, z0 + mh * 0.7))
        return out
    if kind == "lights":
        mh = rng.uniform(0.7, 0.9)
        out = [block(x0, x0 + 0.03, -w * 0.3, w * 0.3, z0, z0 + mh)]
        for y in (-w * 0.36, w * 0.36):
            out += [vcyl(x0 + 0.05, y, z0 + 0.1, z0 + mh * 0.9, 0.025, 10), block(x0, x0 + 0.05, y - 0.015, y + 0.015, z0, z0 + 0.1)]
        return out
    raise ValueError(f"unknown mirror {kind!r}")


def dressing_table(rng, variant):
    d, w, h = rng.uniform(0.38, 0.5), rng.uniform(0.8, 1.2), rng.uniform(0.74, 0.78)
    tt = 0.03
    hd, hw, z1 = d / 2, w / 2, h - tt
    parts = [block(-hd, hd, -hw, hw, z1, h)]
    mirror = ("rect", "round", "trifold", None, "tall", "arched", "round", "shelves", "round", "lights")[variant]
    if variant in (0, 1, 7):
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.04, "tapered" if variant == 1 else "square", 0.02)
        parts.append(block(-hd + 0.02, hd - 0.02, -hw + 0.05, hw - 0.05, z1 - 0.12, z1))
    elif variant == 2:
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, -hw + 0.02, -hw + 0.4, z1, 3)
        parts += legs4(-hd, hd, hw - 0.06, hw, 0.0, z1, 0.04, "square", 0.01)
    elif variant == 3:
        parts.append(block(-hd + 0.02, hd - 0.02, -hw + 0.03, hw - 0.03, z1 - 0.15, z1))
        for k in range(3):
            y0 = -hw + 0.05 + k * (w - 0.1) / 3
            parts.append(block(hd - 0.02, hd - 0.005, y0 + 0.01, y0 + (w - 0.1) / 3 - 0.01, z1 - 0.13, z1 - 0.02))
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1 - 0.15, 0.045, "tapered", 0.01)
    elif variant == 4:
        parts += _support("panel_ends", "rect", d, w, z1, rng)
    elif variant == 5:
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, -hw + 0.02, -hw + 0.32, z1, 3)
        parts += _pedestal_box(-hd + 0.02, hd - 0.02, hw - 0.32, hw - 0.02, z1, 3)
    elif variant in (6, 9):
        parts += legs4(-hd, hd, -hw, hw, 0.0, z1, 0.04, "round" if variant == 6 else "square", 0.02)
        parts.append(block(-hd + 0.03, hd - 0.03, -hw + 0.03, hw - 0.03, 0.12, 0.145))
    elif variant == 8:
        w = min(w, 0.9)
        hw = w / 2
        parts = [disc(0, 0, z1, h, hw, sections=32), disc(0, 0, 0.0, 0.04, hw * 0.6), vcyl(0, 0, 0.04, z1, 0.06, 16)]
        parts += _mirror("round", -hd, w, h, rng)
        return join(parts)
    else:
        raise ValueError(f"dressing_table variant {variant} out of range")
    if mirror:
        parts += _mirror(mirror, -hd, w, h, rng)
    return join(parts)


FAMILIES = {
    "desk": Family("desk", DESK_VARIANTS, desk),
    "coffee_table": Family("coffee_table", tuple(_describe(s) for s in COFFEE_SPECS), coffee_table),
    "corner_side_table": Family("corner_side_table", tuple(
        "C-shaped frame" if s[1] == "none" else _describe(s) for s in SIDE_SPECS), corner_side_table),
    "dining_table": Family("dining_table", tuple(_describe(s) for s in DINING_SPECS), dining_table),
    "console_table": Family("console_table", tuple(_describe(s) for s in CONSOLE_SPECS), console_table),
    "round_end_table": Family("round_end_table", tuple(_describe(s) for s in ROUND_END_SPECS), round_end_table),
    "dressing_table": Family("dressing_table", DRESSING_VARIANTS, dressing_table),
}
