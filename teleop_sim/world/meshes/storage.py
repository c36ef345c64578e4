"""Storage: nightstand, wardrobe, tv_stand, cabinet (front = doors/openings, +x).

Closed storage is a carcass block with door and drawer panels standing 15 mm proud of its front
face, each with a handle; open storage is a shell of panels (sides, top, bottom, optional back)
with shelf planks, optional dividers and optional rows of books.
"""

from __future__ import annotations

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, disc, join, legs4, rod, vcyl

PANEL = 0.018  # panel thickness of open units (m)
PROUD = 0.015  # how far doors and drawers stand out of a carcass front (m)


def carcass_base(kind: str, d: float, w: float, rng) -> tuple[list, float]:
    """(parts, z where the body starts) for a base under a d x w body."""
    if kind == "none":
        return [], 0.0
    if kind == "plinth":
        hb = rng.uniform(0.05, 0.1)
        return [block(-d / 2 + 0.03, d / 2 - 0.04, -w / 2 + 0.02, w / 2 - 0.02, 0.0, hb)], hb
    if kind in ("legs", "tapered", "round", "splayed"):
        hb = rng.uniform(0.1, 0.22)
        return legs4(-d / 2, d / 2, -w / 2, w / 2, 0.0, hb, 0.04, kind="square" if kind == "legs" else kind, inset=0.02), hb
    if kind == "sled":
        hb = rng.uniform(0.08, 0.15)
        out = []
        for y in (-w / 2 + 0.03, w / 2 - 0.03):
            out += [block(-d / 2, d / 2, y - 0.015, y + 0.015, 0.0, 0.025),
                    block(-d / 2 + 0.02, -d / 2 + 0.05, y - 0.015, y + 0.015, 0.0, hb),
                    block(d / 2 - 0.05, d / 2 - 0.02, y - 0.015, y + 0.015, 0.0, hb)]
        return out, hb
    raise ValueError(f"unknown storage base {kind!r}")


def front_panels(d: float, y0: float, y1: float, z0: float, z1: float, cols: int, rows: int, kind: str,
           proud: float = PROUD) -> list:
    """Door or drawer panels covering the front face x = d/2 over [y0, y1] x [z0, z1]."""
    out = []
    gap = 0.006
    cw, rh = (y1 - y0) / cols, (z1 - z0) / rows
    x0, x1 = d / 2, d / 2 + proud
    for c in range(cols):
        for r in range(rows):
            ya, yb = y0 + c * cw + gap, y0 + (c + 1) * cw - gap
            za, zb = z0 + r * rh + gap, z0 + (r + 1) * rh - gap
            out.append(block(x0, x1, ya, yb, za, zb))
            if kind == "drawer":  # a bar handle centred near the top
                ym = (ya + yb) / 2
                out.append(block(x1, x1 + 0.02, ym - min(0.06, cw / 4), ym + min(0.06, cw / 4), zb - 0.05, zb - 0.035))
            elif kind == "door":  # a vertical handle on the meeting edge
                yh = yb - 0.04 if c % 2 == 0 else ya + 0.04
                zm = (za + zb) / 2
                out.append(block(x1, x1 + 0.02, yh - 0.008, yh + 0.008, zm - min(0.1, rh / 6), zm + min(0.1, rh / 6)))
            elif kind != "slab":
                raise ValueError(f"unknown front kind {kind!r}")
    return out


def open_unit(d: float, y0: float, y1: float, z0: float, z1: float, shelves: int, back: bool, rng,
               cols: int = 1, books: bool = False, top: bool = True) -> list:
    """An open shell over [y0, y1] x [z0, z1] (full depth d) with ``shelves`` compartments per column."""
    x0, x1 = -d / 2, d / 2
    out = [block(x0, x1, y0, y0 + PANEL, z0, z1), block(x0, x1, y1 - PANEL, y1, z0, z1),
           block(x0, x1, y0, y1, z0, z0 + PANEL)]
    if top:
        out.append(block(x0, x1, y0, y1, z1 - PANEL, z1))
    if back:
        out.append(block(x0, x0 + 0.008, y0, y1, z0, z1))
    cw = (y1 - y0) / cols
    for c in range(1, cols):
        out.append(block(x0, x1, y0 + c * cw - PANEL / 2, y0 + c * cw + PANEL / 2, z0, z1))
    rh = (z1 - z0) / shelves
    for r in range(1, shelves):
        out.append(block(x0, x1, y0 + PANEL, y1 - PANEL, z0 + r * rh - PANEL / 2, z0 + r * rh + PANEL / 2))
    if books:
        for r in range(shelves):
            for c in range(cols):
                if rng.random() < 0.25:
                    continue
                ya = y0 + c * cw + PANEL + 0.01
                span = (cw - 2 * PANEL - 0.02) * rng.uniform(0.3, 0.9)
                bh = min(rh - 0.04, rng.uniform(0.18, 0.3))
                zb = z0 + r * rh + PANEL / 2
                out.append(block(x0 + 0.02, x0 + 0.02 + d * rng.uniform(0.6, 0.85), ya, ya + span, zb, zb + bh))
    return out


def closed_unit(d, w, h, base, cols, rows, kind, rng, extra=()):
    parts, zb = carcass_base(base, d, w, rng)
    parts.append(block(-d / 2, d / 2, -w / 2, w / 2, zb, h))
    parts += front_panels(d, -w / 2, w / 2, zb, h - (0.0 if "cornice" not in extra else 0.08), cols, rows, kind)
    if "cornice" in extra:
        parts.append(block(-d / 2, d / 2 + 0.04, -w / 2 - 0.03, w / 2 + 0.03, h - 0.08, h))
    return parts


# -- nightstand -------------------------------------------------------------------------------

NIGHTSTAND_VARIANTS = (
    "two drawers, plinth", "three drawers, tapered legs", "top drawer over an open shelf, square legs",
    "door under a top drawer, plinth", "open two-shelf unit on legs", "round drum",
    "drawer box on tall legs with a low shelf", "two drawers, sled base", "open cube, no base",
    "two drawers over an open niche, plinth",
)


def nightstand(rng, v):
    d, w, h = rng.uniform(0.35, 0.5), rng.uniform(0.4, 0.6), rng.uniform(0.45, 0.65)
    if v == 0:
        parts = closed_unit(d, w, h, "plinth", 1, 2, "drawer", rng)
    elif v == 1:
        parts = closed_unit(d, w, h, "tapered", 1, 3, "drawer", rng)
    elif v == 2:
        parts, zb = carcass_base("legs", d, w, rng)
        zm = zb + (h - zb) * 0.55
        parts += open_unit(d, -w / 2, w / 2, zb, zm, 1, True, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zm, h)] + front_panels(d, -w / 2, w / 2, zm, h, 1, 1, "drawer")
    elif v == 3:
        parts, zb = carcass_base("plinth", d, w, rng)
        zm = zb + (h - zb) * 0.7
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, w / 2, zb, zm, 1, 1, "door") + front_panels(d, -w / 2, w / 2, zm, h, 1, 1, "drawer")
    elif v == 4:
        parts, zb = carcass_base("round", d, w, rng)
        parts += open_unit(d, -w / 2, w / 2, zb, h, 2, True, rng)
    elif v == 5:
        r = min(d, w) / 2
        parts = [disc(0, 0, 0.0, h - 0.03, r * 0.9, sections=28), disc(0, 0, h - 0.03, h, r, sections=28)]
    elif v == 6:
        zl = h * rng.uniform(0.45, 0.55)
        parts = legs4(-d / 2, d / 2, -w / 2, w / 2, 0.0, zl, 0.03, "round", 0.02)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zl, h)] + front_panels(d, -w / 2, w / 2, zl, h, 1, 1, "drawer")
        parts.append(block(-d / 2 + 0.03, d / 2 - 0.03, -w / 2 + 0.03, w / 2 - 0.03, 0.08, 0.1))
    elif v == 7:
        parts = closed_unit(d, w, h, "sled", 1, 2, "drawer", rng)
    elif v == 8:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 1, True, rng)
    elif v == 9:
        parts, zb = carcass_base("plinth", d, w, rng)
        zm = zb + (h - zb) * 0.35
        parts += open_unit(d, -w / 2, w / 2, zb, zm, 1, True, rng, top=False)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zm, h)] + front_panels(d, -w / 2, w / 2, zm, h, 1, 2, "drawer")
    else:
        raise ValueError(f"nightstand variant {v} out of range")
    return join(parts)


# -- wardrobe ---------------------------------------------------------------------------------

WARDROBE_VARIANTS = (
    "one door under an open hat compartment, plinth", "two doors, plinth", "three doors, tall legs",
    "two doors over an open shoe shelf, legs", "L-shaped corner wardrobe, plinth",
    "two sliding doors with open end shelves on the right, plinth",
    "two doors with cornice, legs", "doors either side of an open hanging niche with a rail, plinth",
    "two doors and an open shelf column, plinth", "open clothes rack: frame, hanging rail, shelves",
)


def wardrobe(rng, v):
    doors = {0: 1, 1: 2, 2: 3, 3: 2, 4: 3, 5: 2, 6: 2, 7: 3, 8: 2, 9: 2}[v]
    d, h = rng.uniform(0.52, 0.68), rng.uniform(1.9, 2.45)
    w = doors * rng.uniform(0.45, 0.6) if v != 5 else rng.uniform(1.6, 2.4)
    if v == 8:
        w += rng.uniform(0.35, 0.5)
    base = "legs" if v in (2, 3, 6, 9) else "plinth"
    if v == 0:
        parts, zb = carcass_base(base, d, w, rng)
        zm = h - rng.uniform(0.3, 0.45)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, zm)] + front_panels(d, -w / 2, w / 2, zb, zm, 1, 1, "door")
        parts += open_unit(d, -w / 2, w / 2, zm, h, 1, True, rng)
    elif v in (1, 2):
        parts = closed_unit(d, w, h, base, doors, 1, "door", rng)
    elif v == 3:
        parts, zb = carcass_base(base, d, w, rng)
        zm = zb + rng.uniform(0.3, 0.45)
        parts += open_unit(d, -w / 2, w / 2, zb, zm, 2, True, rng, top=False)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zm, h)] + front_panels(d, -w / 2, w / 2, zm, h, doors, 1, "door")
    elif v == 4:  # main body along y plus a wing coming forward (+x) on the left (+y) end
        parts, zb = carcass_base(base, d, w, rng)
        wing = rng.uniform(0.5, 0.8)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, h)] + front_panels(d, -w / 2, w / 2 - d, zb, h, 2, 1, "door")
        parts += [block(d / 2, d / 2 + wing, w / 2 - d, w / 2, 0.0, h)]
        door = block(d / 2 + 0.05, d / 2 + wing - 0.01, w / 2 - d - PROUD, w / 2 - d, zb + 0.01, h - 0.01)
        parts.append(door)
    elif v == 5:
        parts, zb = carcass_base(base, d, w, rng)
        ye = -w / 2 + rng.uniform(0.25, 0.35)  # open end shelves on the right (-y)
        parts += [block(-d / 2, d / 2, ye, w / 2, zb, h),
                  block(d / 2, d / 2 + 0.02, ye + 0.01, (ye + w / 2) / 2 + 0.05, zb + 0.01, h - 0.01),
                  block(d / 2 + 0.02, d / 2 + 0.04, (ye + w / 2) / 2 - 0.05, w / 2 - 0.01, zb + 0.01, h - 0.01),
                  block(d / 2, d / 2 + 0.05, ye, w / 2, h - 0.06, h)]
        parts += open_unit(d, -w / 2, ye, zb, h, int(rng.integers(4, 7)), True, rng)
    elif v == 6:
        parts = closed_unit(d, w, h, base, doors, 1, "door", rng, extra=("cornice",))
    elif v == 7:
        parts, zb = carcass_base(base, d, w, rng)
        a, b = -w / 2 + w / 3, w / 2 - w / 3
        parts += [block(-d / 2, d / 2, -w / 2, a, zb, h), block(-d / 2, d / 2, b, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, a, zb, h, 1, 1, "door") + front_panels(d, b, w / 2, zb, h, 1, 1, "door")
        parts += open_unit(d, a, b, zb, h, 1, True, rng)
        zr = h - rng.uniform(0.35, 0.5)
        parts += [rod([0.0, a, zr], [0.0, b, zr], 0.012, 8), block(-d / 2, d / 2, a, b, zr + 0.12, zr + 0.14)]
    elif v == 8:
        parts, zb = carcass_base(base, d, w, rng)
        yo = w / 2 - rng.uniform(0.35, 0.5)  # the open column is on the left (+y)
        parts += [block(-d / 2, d / 2, -w / 2, yo, zb, h)] + front_panels(d, -w / 2, yo, zb, h, doors, 1, "door")
        parts += open_unit(d, yo, w / 2, zb, h, int(rng.integers(4, 7)), True, rng, books=False)
    elif v == 9:  # open rack: four posts, top shelf, rail under it, low shoe shelf
        r = 0.015
        parts = [vcyl(x, y, 0.0, h, r, sections=8) for x in (-d / 2 + r, d / 2 - r) for y in (-w / 2 + r, w / 2 - r)]
        zr = h - rng.uniform(0.3, 0.45)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, h - 0.03, h), block(-d / 2, d / 2, -w / 2, w / 2, 0.1, 0.13),
                  rod([0.0, -w / 2, zr], [0.0, w / 2, zr], 0.012, 8)]
        for k in range(int(rng.integers(2, 5))):  # a few hanging garments as thin slabs
            y = -w / 2 + 0.1 + k * 0.12
            parts.append(block(-d / 2 + 0.05, d / 2 - 0.05, y, y + 0.05, zr - rng.uniform(0.6, 1.1), zr - 0.03))
    else:
        raise ValueError(f"wardrobe variant {v} out of range")
    return join(parts)


# -- tv stand ---------------------------------------------------------------------------------

TV_STAND_VARIANTS = (
    "door, open centre, door; plinth", "two columns of drawers, tapered legs", "open two-tier, no back, legs",
    "four doors, plinth", "low open bench with one shelf, sled legs", "two doors and two drawers, legs",
    "open cubbies in four columns", "closed upper box over a low shelf on a leg frame",
    "sliding doors around an open middle, plinth", "low bench with a tall tower at one end",
)


def tv_stand(rng, v):
    d, w, h = rng.uniform(0.36, 0.5), rng.uniform(1.4, 2.4), rng.uniform(0.4, 0.6)
    if v == 0:
        parts, zb = carcass_base("plinth", d, w, rng)
        a, b = -w / 2 + w / 3, w / 2 - w / 3
        parts += [block(-d / 2, d / 2, -w / 2, a, zb, h), block(-d / 2, d / 2, b, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, a, zb, h, 1, 1, "door") + front_panels(d, b, w / 2, zb, h, 1, 1, "door")
        parts += open_unit(d, a, b, zb, h, 2, True, rng)
    elif v == 1:
        parts = closed_unit(d, w, h, "tapered", 2, 2, "drawer", rng)
    elif v == 2:
        parts, zb = carcass_base("legs", d, w, rng)
        parts += open_unit(d, -w / 2, w / 2, zb, h, 2, False, rng)
    elif v == 3:
        parts = closed_unit(d, w, h, "plinth", 4, 1, "door", rng)
    elif v == 4:
        parts, zb = carcass_base("sled", d, w, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, h - 0.04, h), block(-d / 2 + 0.02, d / 2 - 0.02, -w / 2 + 0.05, w / 2 - 0.05, zb, zb + 0.03)]
        for y in (-w / 2 + 0.03, w / 2 - 0.03):
            parts.append(block(-d / 2 + 0.02, d / 2 - 0.02, y - 0.015, y + 0.015, zb, h - 0.04))
    elif v == 5:
        parts, zb = carcass_base("legs", d, w, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, -w / 4, zb, h, 1, 1, "door") + front_panels(d, -w / 4, w / 4, zb, h, 2, 1, "drawer")
        parts += front_panels(d, w / 4, w / 2, zb, h, 1, 1, "door")
    elif v == 6:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 2, True, rng, cols=4)
    elif v == 7:
        zm = h * rng.uniform(0.45, 0.6)
        parts = legs4(-d / 2, d / 2, -w / 2, w / 2, 0.0, zm, 0.035, "square", 0.0)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zm, h)] + front_panels(d, -w / 2, w / 2, zm, h, 3, 1, "drawer")
        parts.append(block(-d / 2 + 0.03, d / 2 - 0.03, -w / 2 + 0.03, w / 2 - 0.03, 0.1, 0.125))
    elif v == 8:
        parts, zb = carcass_base("plinth", d, w, rng)
        a, b = -w / 2 + w * 0.3, w / 2 - w * 0.3
        parts += [block(-d / 2, d / 2, -w / 2, a, zb, h), block(-d / 2, d / 2, b, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, a, zb, h, 1, 1, "slab") + front_panels(d, b, w / 2, zb, h, 1, 1, "slab")
        parts += open_unit(d, a, b, zb, h, 1, True, rng)
    elif v == 9:
        tower_w, tower_h = rng.uniform(0.35, 0.5), rng.uniform(1.1, 1.6)
        parts, zb = carcass_base("plinth", d, w, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2 - tower_w, zb, h)] + front_panels(d, -w / 2, w / 2 - tower_w, zb, h, 2, 1, "drawer")
        parts += open_unit(d, w / 2 - tower_w, w / 2, zb, tower_h, int(rng.integers(3, 6)), True, rng, books=True)
    else:
        raise ValueError(f"tv_stand variant {v} out of range")
    return join(parts)


# -- cabinet ----------------------------------------------------------------------------------

CABINET_VARIANTS = (
    "two doors, plinth", "tall, four doors in two rows, cornice", "drawers 3 x 2, legs", "sideboard: three doors, tapered legs",
    "display: two doors below open shelves", "tall narrow single door, round legs", "chest of five drawers, splayed legs",
    "two doors under a drawer row, legs", "two sliding doors, sled base", "open niche over two doors, legs",
)


def cabinet(rng, v):
    d = rng.uniform(0.35, 0.55)
    w = {5: rng.uniform(0.45, 0.6), 3: rng.uniform(1.3, 1.8)}.get(v, rng.uniform(0.6, 1.3))
    h = rng.uniform(1.5, 1.95) if v in (1, 4, 5) else rng.uniform(0.75, 1.2)
    if v == 0:
        parts = closed_unit(d, w, h, "plinth", 2, 1, "door", rng)
    elif v == 1:
        parts = closed_unit(d, w, h, "plinth", 2, 2, "door", rng, extra=("cornice",))
    elif v == 2:
        parts = closed_unit(d, w, h, "legs", 2, 3, "drawer", rng)
    elif v == 3:
        parts = closed_unit(d, w, h, "tapered", 3, 1, "door", rng)
    elif v == 4:
        parts, zb = carcass_base("plinth", d, w, rng)
        zm = zb + (h - zb) * 0.45
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, zm)] + front_panels(d, -w / 2, w / 2, zb, zm, 2, 1, "door")
        parts += open_unit(d * 0.7, -w / 2, w / 2, zm, h, 3, True, rng)
    elif v == 5:
        parts = closed_unit(d, w, h, "round", 1, 1, "door", rng)
    elif v == 6:
        parts = closed_unit(d, w, h, "splayed", 1, 5, "drawer", rng)
    elif v == 7:
        parts, zb = carcass_base("legs", d, w, rng)
        zm = h - rng.uniform(0.15, 0.22)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, w / 2, zb, zm, 2, 1, "door") + front_panels(d, -w / 2, w / 2, zm, h, 2, 1, "drawer")
    elif v == 8:
        parts, zb = carcass_base("sled", d, w, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, h),
                  block(d / 2, d / 2 + 0.02, -w / 2 + 0.01, 0.04, zb + 0.01, h - 0.01),
                  block(d / 2 + 0.02, d / 2 + 0.04, -0.04, w / 2 - 0.01, zb + 0.01, h - 0.01)]
    elif v == 9:
        parts, zb = carcass_base("round", d, w, rng)
        zm = zb + (h - zb) * 0.6
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zb, zm)] + front_panels(d, -w / 2, w / 2, zb, zm, 2, 1, "door")
        parts += open_unit(d, -w / 2, w / 2, zm, h, 1, True, rng)
    else:
        raise ValueError(f"cabinet variant {v} out of range")
    return join(parts)


FAMILIES = {
    "nightstand": Family("nightstand", NIGHTSTAND_VARIANTS, nightstand),
    "wardrobe": Family("wardrobe", WARDROBE_VARIANTS, wardrobe),
    "tv_stand": Family("tv_stand", TV_STAND_VARIANTS, tv_stand),
    "cabinet": Family("cabinet", CABINET_VARIANTS, cabinet),
}
