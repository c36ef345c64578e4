"""Shelving: bookshelf, shelf, wine_cabinet (front = the open side, +x).

Built from the carcass helpers of :mod:`teleop_sim.world.meshes.storage`.
"""

from __future__ import annotations

import numpy as np

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, disc, join, legs4, rod, vcyl
from teleop_sim.world.meshes.storage import PANEL, carcass_base, closed_unit, front_panels, open_unit

# -- bookshelf and shelf ----------------------------------------------------------------------

BOOKSHELF_VARIANTS = (
    "open, four shelves, back, plinth, books", "open, five shelves, no back", "two columns of five shelves, back",
    "doors below, three open shelves above", "leaning ladder bookshelf", "cubby grid 4 x 4",
    "etagere: four posts and five shelves", "open, six shelves, back, books, legs",
    "two tall doors with a cornice", "three columns with different shelf counts",
)


def _ladder(d, w, h, n, rng) -> list:
    out = []
    for y in (-w / 2 + 0.02, w / 2 - 0.02):
        out.append(rod([d / 2 - 0.02, y, 0.0], [-d / 2 + 0.02, y, h], 0.02, 8))
    for k in range(n):
        z = 0.05 + k * (h - 0.15) / max(n - 1, 1)
        x_front = d / 2 - 0.02 - (d - 0.04) * z / h
        depth = max(0.08, x_front + d / 2 - 0.02)
        out.append(block(x_front - depth, x_front, -w / 2 + 0.04, w / 2 - 0.04, z, z + 0.02))
    return out


def _etagere(d, w, h, n, r=0.012) -> list:
    out = [vcyl(x, y, 0.0, h, r, sections=8) for x in (-d / 2 + r, d / 2 - r) for y in (-w / 2 + r, w / 2 - r)]
    for k in range(n):
        z = 0.03 + k * (h - 0.05) / (n - 1)
        out.append(block(-d / 2, d / 2, -w / 2, w / 2, z, z + 0.02))
    return out


def bookshelf(rng, v):
    d, w, h = rng.uniform(0.28, 0.42), rng.uniform(0.8, 2.0), rng.uniform(1.7, 2.2)
    if v == 0:
        parts, zb = carcass_base("plinth", d, w, rng)
        parts += open_unit(d, -w / 2, w / 2, zb, h, 4, True, rng, books=True)
    elif v == 1:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 5, False, rng)
    elif v == 2:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 5, True, rng, cols=2)
    elif v == 3:
        zm = h * rng.uniform(0.3, 0.4)
        parts = [block(-d / 2, d / 2, -w / 2, w / 2, 0.0, zm)] + front_panels(d, -w / 2, w / 2, 0.05, zm, 2, 1, "door")
        parts += open_unit(d - 0.05, -w / 2, w / 2, zm, h, 3, True, rng, books=True)
    elif v == 4:
        parts = _ladder(d + 0.1, w, h, int(rng.integers(4, 6)), rng)
    elif v == 5:
        h = min(h, w * rng.uniform(0.9, 1.2) + 0.4)
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 4, True, rng, cols=4)
    elif v == 6:
        parts = _etagere(d, w, h, 5)
    elif v == 7:
        parts, zb = carcass_base("legs", d, w, rng)
        parts += open_unit(d, -w / 2, w / 2, zb, h, 6, True, rng, books=True)
    elif v == 8:
        parts = closed_unit(d, w, h, "plinth", 2, 1, "door", rng, extra=("cornice",))
    elif v == 9:
        parts = []
        edges = np.cumsum([0.0] + list(rng.dirichlet([4, 4, 4]) * 0.5 + 1 / 6))
        for c in range(3):
            ya, yb = -w / 2 + edges[c] * w, -w / 2 + edges[c + 1] * w
            parts += open_unit(d, ya, yb, 0.0, h, int(rng.integers(2, 7)), True, rng)
    else:
        raise ValueError(f"bookshelf variant {v} out of range")
    return join(parts)


SHELF_VARIANTS = (
    "wall shelf: two planks on brackets", "open, three shelves, no back", "open, four shelves, back",
    "ladder shelf", "cube grid 2 x 2", "etagere: three tiers on rod posts", "door below two open shelves",
    "three staggered floating boxes", "narrow, five shelves, cross-braced back", "round tiers on a central post",
)


def shelf(rng, v):
    d, w = rng.uniform(0.25, 0.38), rng.uniform(0.4, 0.9)
    h = rng.uniform(0.35, 0.6) if v in (0, 7) else rng.uniform(0.8, 1.9)
    if v == 0:
        parts = [block(-d / 2, d / 2, -w / 2, w / 2, 0.0, 0.025), block(-d / 2, d / 2, -w / 2, w / 2, h - 0.025, h)]
        for y in (-w / 2 + 0.08, w / 2 - 0.08):
            parts += [block(-d / 2, -d / 2 + 0.02, y - 0.01, y + 0.01, 0.0, h), rod([-d / 2, y, h * 0.6], [d / 2 - 0.03, y, h - 0.02], 0.008, 6)]
    elif v == 1:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 3, False, rng)
    elif v == 2:
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 4, True, rng)
    elif v == 3:
        parts = _ladder(d + 0.05, w, h, int(rng.integers(3, 5)), rng)
    elif v == 4:
        h = min(h, w * rng.uniform(0.9, 1.1))
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 2, True, rng, cols=2)
    elif v == 5:
        parts = _etagere(d, w, h, 3, r=0.01)
    elif v == 6:
        zm = h * 0.4
        parts = [block(-d / 2, d / 2, -w / 2, w / 2, 0.0, zm)] + front_panels(d, -w / 2, w / 2, 0.0, zm, 1, 1, "door")
        parts += open_unit(d, -w / 2, w / 2, zm, h, 2, False, rng)
    elif v == 7:
        bw = w * 0.45
        parts = []
        for y, z in (((-w / 2, 0.0), (w / 2 - bw, h / 3), (-w / 2 + w * 0.2, 2 * h / 3))):
            parts += open_unit(d, y, y + bw, z, z + h / 3 - 0.02, 1, True, rng)
    elif v == 8:
        w = min(w, 0.55)
        parts = open_unit(d, -w / 2, w / 2, 0.0, h, 5, False, rng)
        parts += [rod([-d / 2 + 0.01, -w / 2, 0.0], [-d / 2 + 0.01, w / 2, h], 0.006, 6),
                  rod([-d / 2 + 0.01, w / 2, 0.0], [-d / 2 + 0.01, -w / 2, h], 0.006, 6)]
    elif v == 9:
        r = min(d, w) / 2 * rng.uniform(1.2, 1.6)
        parts = [vcyl(0, 0, 0.0, h, 0.02, sections=10), disc(0, 0, 0.0, 0.03, r * 0.8)]
        n = int(rng.integers(3, 5))
        for k in range(n):
            z = h * (k + 1) / n - 0.02
            parts.append(disc(0, 0, z, z + 0.02, r * (1 - 0.12 * k), sections=24))
    else:
        raise ValueError(f"shelf variant {v} out of range")
    return join(parts)


# -- wine cabinet -----------------------------------------------------------------------------

WINE_CABINET_VARIANTS = (
    "bottle grid of small cubbies", "two doors above a bottle grid", "bottle grid beside open shelves",
    "rack of horizontal bottle rails on a frame", "glass-door cabinet (framed panels), plinth",
    "low wine sideboard: bottle grid between two doors", "diamond rack: crossed boards in a carcass",
    "stemware: open top shelf over drawers and a bottle grid", "wine bar: bottle grid on tall legs",
    "round tower rack: rods around discs",
)


def _bottle_grid(d, y0, y1, z0, z1, cell, rng) -> list:
    cols = max(2, int(round((y1 - y0) / cell)))
    rows = max(2, int(round((z1 - z0) / cell)))
    return open_unit(d, y0, y1, z0, z1, rows, True, rng, cols=cols)


def _diamond(d, y0, y1, z0, z1) -> list:
    out = [block(-d / 2, d / 2, y0, y0 + PANEL, z0, z1), block(-d / 2, d / 2, y1 - PANEL, y1, z0, z1),
           block(-d / 2, d / 2, y0, y1, z0, z0 + PANEL), block(-d / 2, d / 2, y0, y1, z1 - PANEL, z1),
           block(-d / 2, -d / 2 + 0.008, y0, y1, z0, z1)]
    w, h = y1 - y0, z1 - z0
    n = max(1, int(round(h / w)))
    for k in range(n):  # an X in each square bay, as thin boards (rods of rectangular look)
        za, zb = z0 + k * h / n, z0 + (k + 1) * h / n
        out += [rod([0.0, y0, za], [0.0, y1, zb], 0.012, 4), rod([0.0, y1, za], [0.0, y0, zb], 0.012, 4)]
    return out


def wine_cabinet(rng, v):
    d, w, h = rng.uniform(0.35, 0.5), rng.uniform(0.6, 1.4), rng.uniform(1.5, 2.0)
    cell = rng.uniform(0.1, 0.14)
    if v == 0:
        parts = _bottle_grid(d, -w / 2, w / 2, 0.0, h, cell, rng)
    elif v == 1:
        zm = h * rng.uniform(0.45, 0.6)
        parts = _bottle_grid(d, -w / 2, w / 2, 0.0, zm, cell, rng)
        parts += [block(-d / 2, d / 2, -w / 2, w / 2, zm, h)] + front_panels(d, -w / 2, w / 2, zm, h, 2, 1, "door")
    elif v == 2:
        ym = -w / 2 + w * rng.uniform(0.4, 0.6)
        parts = _bottle_grid(d, -w / 2, ym, 0.0, h, cell, rng) + open_unit(d, ym, w / 2, 0.0, h, 4, True, rng)
    elif v == 3:
        r = 0.012
        parts = [vcyl(x, y, 0.0, h, r, sections=6) for x in (-d / 2 + r, d / 2 - r) for y in (-w / 2 + r, w / 2 - r)]
        n = int(rng.integers(6, 11))
        for k in range(n):
            z = 0.1 + k * (h - 0.2) / (n - 1)
            parts += [rod([d / 2 - r, -w / 2, z], [d / 2 - r, w / 2, z], 0.008, 6),
                      rod([-d / 2 + r, -w / 2, z + 0.03], [-d / 2 + r, w / 2, z + 0.03], 0.008, 6)]
    elif v == 4:
        parts = closed_unit(d, w, h, "plinth", 2, 1, "slab", rng)
        zb = parts[0].bounds[1][2]
        for y0, y1 in ((-w / 2 + 0.04, -0.04), (0.04, w / 2 - 0.04)):  # frames proud of the glass
            parts += [block(d / 2 + 0.015, d / 2 + 0.03, y0, y1, zb + 0.04, zb + 0.08),
                      block(d / 2 + 0.015, d / 2 + 0.03, y0, y1, h - 0.08, h - 0.04)]
    elif v == 5:
        h = rng.uniform(0.8, 1.0)
        w = rng.uniform(1.2, 1.8)
        a, b = -w / 2 + w / 3, w / 2 - w / 3
        parts, zb = carcass_base("legs", d, w, rng)
        parts += [block(-d / 2, d / 2, -w / 2, a, zb, h), block(-d / 2, d / 2, b, w / 2, zb, h)]
        parts += front_panels(d, -w / 2, a, zb, h, 1, 1, "door") + front_panels(d, b, w / 2, zb, h, 1, 1, "door")
        parts += _bottle_grid(d, a, b, zb, h, cell, rng)
    elif v == 6:
        parts = _diamond(d, -w / 2, w / 2, 0.0, h)
    elif v == 7:
        z1, z2 = h * 0.35, h * 0.6
        parts = [block(-d / 2, d / 2, -w / 2, w / 2, 0.0, z1)] + front_panels(d, -w / 2, w / 2, 0.0, z1, 2, 2, "drawer")
        parts += _bottle_grid(d, -w / 2, w / 2, z1, z2, cell, rng)
        parts += open_unit(d, -w / 2, w / 2, z2, h, 1, True, rng)
        for k in range(int(rng.integers(3, 6))):  # glass racks hanging under the top
            y = -w / 2 + (k + 1) * w / 6
            parts.append(block(-d / 2 + 0.02, d / 2 - 0.02, y - 0.01, y + 0.01, h - 0.06, h - 0.02))
    elif v == 8:
        leg_h = h * rng.uniform(0.4, 0.55)
        parts = legs4(-d / 2, d / 2, -w / 2, w / 2, 0.0, leg_h, 0.04, "square", 0.02)
        parts += _bottle_grid(d, -w / 2, w / 2, leg_h, h, cell, rng)
    elif v == 9:
        r = min(d, w) / 2 + 0.1
        n = int(rng.integers(8, 13))
        parts = [vcyl(r * np.cos(a), r * np.sin(a), 0.0, h, 0.012, 6) for a in np.linspace(0, 2 * np.pi, n, endpoint=False)]
        n_discs = int(rng.integers(5, 9))
        for k in range(n_discs):
            z = k * (h - 0.02) / (n_discs - 1)
            parts.append(disc(0, 0, z, z + 0.02, r, sections=24))
    else:
        raise ValueError(f"wine_cabinet variant {v} out of range")
    return join(parts)


FAMILIES = {
    "bookshelf": Family("bookshelf", BOOKSHELF_VARIANTS, bookshelf),
    "shelf": Family("shelf", SHELF_VARIANTS, shelf),
    "wine_cabinet": Family("wine_cabinet", WINE_CABINET_VARIANTS, wine_cabinet),
}
