"""Beds: double_bed, single_bed and kids_bed (front = foot end at +x, headboard at -x)."""

from __future__ import annotations

import numpy as np

from teleop_sim.world.meshes import Family
from teleop_sim.world.meshes.parts import block, join, legs4, rod, vcyl

BED_VARIANTS = (
    "panel headboard, four legs",
    "low platform, no headboard",
    "slatted headboard, low footboard, four legs",
    "winged upholstered headboard, platform",
    "four-poster with canopy rails",
    "panel head- and footboard, drawer plinth",
    "tall tufted headboard (tile grid), four legs",
    "bookcase headboard with ledge, platform",
    "sled bed: rolled head- and footboard",
    "metal frame: rod head- and footboard with spindles",
)


def _bed(rng: np.random.Generator, variant: int, width: tuple[float, float], n_pillows: int,
         depth: tuple[float, float] = (1.98, 2.2)):
    v = variant % len(BED_VARIANTS)
    w = rng.uniform(*width)
    d = rng.uniform(*depth)
    hw = w / 2
    parts = []
    legs = v in (0, 2, 6, 9)
    leg_h = rng.uniform(0.1, 0.22) if legs else 0.0
    frame_h = rng.uniform(0.12, 0.2) if legs else rng.uniform(0.22, 0.34)
    if v == 1:
        frame_h = rng.uniform(0.12, 0.2)
    hb_t = {1: 0.0, 3: rng.uniform(0.12, 0.2), 7: rng.uniform(0.22, 0.3), 9: 0.03}.get(v, rng.uniform(0.05, 0.1))
    hb_h = rng.uniform(0.85, 1.25)
    fb_t = 0.05 if v in (2, 5, 8) else (0.03 if v == 9 else 0.0)
    x_head = -d / 2 + hb_t
    x_foot = d / 2 - fb_t
    # frame / base
    frame_top = leg_h + frame_h
    parts.append(block(x_head, x_foot, -hw, hw, leg_h if legs else 0.0, frame_top))
    if legs:
        kind = "round" if v == 9 else ("tapered" if v == 6 else "square")
        parts += legs4(x_head, x_foot, -hw, hw, 0.0, leg_h, rng.uniform(0.05, 0.08), kind=kind, inset=0.03)
    if v == 5:  # drawer fronts along the sides
        for y_side in (-hw - 0.01, hw):
            for k in range(2):
                x0 = x_head + 0.2 + k * (x_foot - x_head - 0.3) / 2
                parts.append(block(x0, x0 + (x_foot - x_head - 0.4) / 2, y_side, y_side + 0.01,
                                   0.05, frame_top - 0.04))
    # mattress and pillows
    m_t = rng.uniform(0.18, 0.28)
    m_top = frame_top + m_t
    parts.append(block(x_head + 0.01, x_foot - 0.02, -hw + 0.02, hw - 0.02, frame_top, m_top))
    p_len = rng.uniform(0.3, 0.42)
    gap = (w - 0.1) / n_pillows
    for k in range(n_pillows):
        y0 = -hw + 0.05 + k * gap
        parts.append(block(x_head + 0.04, x_head + 0.04 + p_len, y0 + 0.02, y0 + gap - 0.02, m_top, m_top + rng.uniform(0.08, 0.14)))
    if rng.random() < 0.5 and v != 1:  # folded duvet at the foot
        parts.append(block(x_foot - rng.uniform(0.4, 0.7), x_foot - 0.03, -hw + 0.01, hw - 0.01, m_top, m_top + 0.05))
    # headboard
    top = max(hb_h, m_top + 0.3)
    if v in (0, 5):
        parts.append(block(-d / 2, x_head, -hw, hw, 0.0, top))
    elif v == 2:
        parts.append(block(-d / 2, x_head, -hw, hw, top - 0.1, top))
        for y in (-hw, hw - 0.06):
            parts.append(block(-d / 2, x_head, y, y + 0.06, 0.0, top))
        n = int(rng.integers(5, 10))
        for k in range(n):
            y = -hw + 0.06 + (k + 0.5) * (w - 0.12) / n
            parts.append(block(-d / 2 + 0.01, x_head - 0.01, y - 0.025, y + 0.025, frame_top, top - 0.1))
    elif v == 3:
        parts.append(block(-d / 2, x_head, -hw - 0.08, hw + 0.08, 0.0, top))
        for s in (-1, 1):
            y0 = s * (hw + 0.08)
            parts.append(block(x_head, x_head + rng.uniform(0.25, 0.4), min(y0, y0 - s * 0.1), max(y0, y0 - s * 0.1), 0.0, top - 0.05))
    elif v == 4:
        post_h = rng.uniform(1.8, 2.1)
        for x in (-d / 2 + 0.04, d / 2 - 0.04):
            for y in (-hw + 0.04, hw - 0.04):
                parts.append(block(x - 0.04, x + 0.04, y - 0.04, y + 0.04, 0.0, post_h))
        for y in (-hw + 0.04, hw - 0.04):
            parts.append(block(-d / 2, d / 2, y - 0.03, y + 0.03, post_h - 0.06, post_h))
        for x in (-d / 2 + 0.04, d / 2 - 0.04):
            parts.append(block(x - 0.03, x + 0.03, -hw, hw, post_h - 0.06, post_h))
        parts.append(block(-d / 2, x_head, -hw, hw, frame_top, top))
    elif v == 6:
        parts.append(block(-d / 2, x_head - 0.03, -hw, hw, 0.0, top + 0.2))
        nr, nc = int(rng.integers(2, 4)), int(rng.integers(3, 6))
        for r in range(nr):
            for c in range(nc):
                z0 = m_top + r * (top + 0.2 - m_top) / nr
                y0 = -hw + c * w / nc
                parts.append(block(x_head - 0.03, x_head, y0 + 0.01, y0 + w / nc - 0.01, z0 + 0.01, z0 + (top + 0.2 - m_top) / nr - 0.01))
    elif v == 7:
        parts.append(block(-d / 2, x_head, -hw, hw, 0.0, top - 0.15))
        parts.append(block(-d / 2, x_head, -hw - 0.05, hw + 0.05, top - 0.15, top - 0.1))
        parts.append(block(-d / 2, -d / 2 + 0.04, -hw, hw, top - 0.1, top))
    elif v == 8:
        parts.append(block(-d / 2, x_head, -hw, hw, 0.0, top - 0.08))
        parts.append(rod([-d / 2 + hb_t / 2 - 0.02, -hw, top - 0.08], [-d / 2 + hb_t / 2 - 0.02, hw, top - 0.08], 0.08, sections=12))
        fb_top = m_top + rng.uniform(0.0, 0.15)
        parts.append(block(x_foot, d / 2, -hw, hw, 0.0, fb_top))
        parts.append(rod([d / 2 - 0.02, -hw, fb_top], [d / 2 - 0.02, hw, fb_top], 0.06, sections=12))
    elif v == 9:
        for x, h in ((-d / 2 + 0.015, top), (d / 2 - 0.015, m_top + rng.uniform(0.1, 0.3))):
            for y in (-hw + 0.02, hw - 0.02):
                parts.append(vcyl(x, y, 0.0, h, 0.02, sections=8))
            parts.append(rod([x, -hw + 0.02, h], [x, hw - 0.02, h], 0.018))
            parts.append(rod([x, -hw + 0.02, frame_top], [x, hw - 0.02, frame_top], 0.015))
            n = int(rng.integers(4, 9))
            for k in range(n):
                y = -hw + 0.02 + (k + 1) * (w - 0.04) / (n + 1)
                parts.append(vcyl(x, y, frame_top, h, 0.01, sections=6))
    if v in (2, 5):
        fb_top = m_top + (rng.uniform(-0.05, 0.1) if v == 2 else rng.uniform(0.05, 0.25))
        parts.append(block(x_foot, d / 2, -hw, hw, 0.0, fb_top))
    return join(parts)


def double_bed(rng: np.random.Generator, variant: int):
    return _bed(rng, variant, (1.5, 2.0), 2)


def single_bed(rng: np.random.Generator, variant: int):
    return _bed(rng, variant, (0.9, 1.25), 1)


KIDS_BED_VARIANTS = BED_VARIANTS[:4] + BED_VARIANTS[5:7] + BED_VARIANTS[8:] + (
    "bunk bed with ladder", "low bed with side guard rails",
)
_KIDS_TO_BED = (0, 1, 2, 3, 5, 6, 8, 9)
_KIDS = dict(width=(0.85, 1.05), n_pillows=1, depth=(1.6, 1.95))


def kids_bed(rng: np.random.Generator, variant: int):
    if variant < len(_KIDS_TO_BED):
        return _bed(rng, _KIDS_TO_BED[variant], **_KIDS)
    if variant == 8:  # bunk: two mattress frames on four posts, a ladder at the foot end
        w, d = rng.uniform(*_KIDS["width"]), rng.uniform(*_KIDS["depth"])
        hw, z2 = w / 2, rng.uniform(1.0, 1.2)
        top = z2 + rng.uniform(0.4, 0.55)
        parts = [block(x - 0.035, x + 0.035, y - 0.035, y + 0.035, 0.0, top)
                 for x in (-d / 2 + 0.035, d / 2 - 0.035) for y in (-hw + 0.035, hw - 0.035)]
        for z in (0.2, z2):
            parts += [block(-d / 2 + 0.07, d / 2 - 0.07, -hw, hw, z, z + 0.1),
                      block(-d / 2 + 0.08, d / 2 - 0.08, -hw + 0.02, hw - 0.02, z + 0.1, z + 0.25)]
        parts.append(block(-d / 2 + 0.07, d / 2 - 0.07, -hw, -hw + 0.03, top - 0.2, top - 0.15))  # guard rail
        for z in np.arange(0.35, z2, 0.28):  # ladder rungs on the open (+x) side at the foot
            parts.append(rod([d / 2 - 0.3, hw + 0.02, z], [d / 2 - 0.05, hw + 0.02, z], 0.015, 6))
        parts += [vcyl(d / 2 - 0.3, hw + 0.02, 0.0, z2 + 0.1, 0.02, 8)]
        return join(parts)
    if variant == 9:
        m = _bed(rng, 1, **_KIDS)
        lo, hi = m.bounds
        top = hi[2] + rng.uniform(0.15, 0.25)
        rails = [block(lo[0], hi[0], y0, y0 + 0.03, hi[2] - 0.1, top) for y0 in (lo[1], hi[1] - 0.03)]
        rails += [block(lo[0], lo[0] + 0.03, lo[1], hi[1], 0.0, top + 0.1)]
        return join([m] + rails)
    raise ValueError(f"kids_bed variant {variant} out of range")


FAMILIES = {
    "double_bed": Family("double_bed", BED_VARIANTS, double_bed),
    "single_bed": Family("single_bed", BED_VARIANTS, single_bed),
    "kids_bed": Family("kids_bed", KIDS_BED_VARIANTS, kids_bed),
}
