"""The families of non-house solids, each a builder from a seeded generator to one manifold body
(metres, z up, resting on the ground plane z = 0), kept in :data:`FAMILIES` by name.

Every builder draws its own sizes, so one family spans a range (a statue's plinth to a tower); the
families together span a statue (about 1 m) to a city block (about 60 m). Parts of a body overlap
where they meet, so their union is one closed shell.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from manifold3d import CrossSection, Manifold, OpType

#: Segments of a round part's circle: fine enough to read as round in a 160-pixel image.
ROUND_SEGMENTS = 48
#: What the parts of a body overlap by where they meet (m): their union is then one shell.
OVERLAP_M = 0.05

Builder = Callable[[np.random.Generator], Manifold]


def _box(sx: float, sy: float, sz: float, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Manifold:
    """An axis-aligned box of size (sx, sy, sz) m centred on (x, y) with its base at height z."""
    return Manifold.cube((sx, sy, sz), center=True).translate((x, y, z + sz / 2))


def _prism(radius: float, height: float, sides: int = ROUND_SEGMENTS, top_radius: float | None = None,
           z: float = 0.0) -> Manifold:
    """A vertical cylinder (or frustum, or n-sided prism) of ``radius`` m on height ``z``."""
    top = radius if top_radius is None else top_radius
    return Manifold.cylinder(height, radius, top, sides).translate((0, 0, z))


def _polygon_extrusion(points_xy: np.ndarray, height: float, z: float = 0.0) -> Manifold:
    """The polygon ``points_xy`` ((N, 2) m, counter-clockwise) extruded ``height`` m up from ``z``."""
    return Manifold.extrude(CrossSection([points_xy.tolist()]), height).translate((0, 0, z))


def footprint(rng: np.random.Generator) -> Manifold:
    """An extruded footprint: an L, U or T, a courtyard block, or a block stepped back as it rises."""
    kind = rng.choice(["L", "U", "T", "courtyard", "setback"])
    w, d = rng.uniform(12, 40), rng.uniform(10, 30)
    arm = rng.uniform(0.3, 0.45)
    h = rng.uniform(6, 30)
    if kind == "setback":
        body, z, sx, sy = None, 0.0, w, d
        for _ in range(int(rng.integers(2, 5))):
            level = rng.uniform(0.25, 0.45) * h
            part = _box(sx, sy, level + OVERLAP_M, z=z)
            body = part if body is None else body + part
            z += level
            sx, sy = sx * rng.uniform(0.55, 0.85), sy * rng.uniform(0.55, 0.85)
        return body
    if kind == "courtyard":
        ring = CrossSection.square((w, d), center=True) - CrossSection.square((w * (1 - 2 * arm) + 2,
                                                                               d * (1 - 2 * arm) + 2), center=True)
        return Manifold.extrude(ring, h)
    a, b = w * arm, d * arm
    shapes = {"L": [_box(a, d, h, -(w - a) / 2), _box(w, b, h, 0, -(d - b) / 2)],
              "U": [_box(a, d, h, -(w - a) / 2), _box(a, d, h, (w - a) / 2), _box(w, b, h, 0, -(d - b) / 2)],
              "T": [_box(w, b, h, 0, (d - b) / 2), _box(a, d, h)]}
    return Manifold.batch_boolean(shapes[kind], OpType.Add)


def tower(rng: np.random.Generator) -> Manifold:
    """A tall prism (square, polygonal or round), often tapering, with a spire, a pyramid or nothing on top."""
    r = rng.uniform(3, 9)
    h = rng.uniform(4, 8) * r
    sides = int(rng.choice([4, 6, 8, ROUND_SEGMENTS]))
    top_r = r * rng.uniform(0.6, 1.0)
    body = _prism(r, h, sides, top_r)
    cap = rng.choice(["spire", "pyramid", "flat"])
    if cap != "flat":
        tall = top_r * (rng.uniform(2.0, 4.0) if cap == "spire" else rng.uniform(0.6, 1.2))
        body = body + _prism(top_r * 1.05, tall, sides, 0.0, z=h - OVERLAP_M)
    return body


def dome(rng: np.random.Generator) -> Manifold:
    """A round drum under a dome (a hemisphere, or a raised one), on a square base sometimes."""
    r = rng.uniform(4, 14)
    drum = rng.uniform(0.3, 1.2) * r
    rise = rng.uniform(0.7, 1.3)
    half = Manifold.sphere(r, ROUND_SEGMENTS).scale((1, 1, rise)).trim_by_plane((0, 0, 1), 0.0)
    body = _prism(r, drum + OVERLAP_M) + half.translate((0, 0, drum))
    if rng.random() < 0.5:
        base = rng.uniform(0.2, 0.5) * r
        body = body.translate((0, 0, base - OVERLAP_M)) + _box(2.3 * r, 2.3 * r, base)
    return body


def arch(rng: np.random.Generator) -> Manifold:
    """A gate: a thick wall pierced by one or three round-headed openings."""
    w, t = rng.uniform(8, 30), rng.uniform(2, 6)
    h = rng.uniform(0.5, 1.0) * w
    body = _box(w, t, h)
    n = int(rng.choice([1, 3]))
    for i in range(n):
        ow = (0.45 if n == 1 else 0.2) * w
        x = 0.0 if n == 1 else (i - 1) * 0.32 * w
        oh = min(h * 0.55, h - ow / 2 - 1.0)
        hole = _box(ow, t + 2, oh, x, 0, -1) + Manifold.cylinder(t + 2, ow / 2, ow / 2, ROUND_SEGMENTS) \
            .rotate((90, 0, 0)).translate((x, (t + 2) / 2, oh - 1))
        body = body - hole
    return body


def bridge(rng: np.random.Generator) -> Manifold:
    """A deck on two to four piers, parapets along it sometimes."""
    length, width = rng.uniform(20, 55), rng.uniform(4, 10)
    clear, deck = rng.uniform(4, 12), rng.uniform(1, 2.5)
    piers = int(rng.integers(2, 5))
    parts = [_box(length, width, deck, z=clear)]
    pw = rng.uniform(1.5, 4)
    for i in range(piers):
        x = -length / 2 + pw / 2 + i * (length - pw) / (piers - 1)
        parts.append(_box(pw, width * 0.9, clear + OVERLAP_M, x))
    if rng.random() < 0.6:
        for y in (-(width - 0.5) / 2, (width - 0.5) / 2):
            parts.append(_box(length, 0.5, 1.2, 0, y, clear + deck - OVERLAP_M))
    return Manifold.batch_boolean(parts, OpType.Add)


def terraced(rng: np.random.Generator) -> Manifold:
    """A stepped block (a ziggurat), its steps centred or pushed to one side."""
    w, d = rng.uniform(14, 50), rng.uniform(14, 40)
    steps = int(rng.integers(3, 7))
    rise = rng.uniform(2, 6)
    shift = rng.uniform(-0.5, 0.5, size=2)
    parts = []
    for i in range(steps):
        k = 1 - i / steps * rng.uniform(0.7, 0.9)
        parts.append(_box(w * k, d * k, rise + OVERLAP_M, shift[0] * w * (1 - k) / 2, shift[1] * d * (1 - k) / 2,
                          i * rise))
    return Manifold.batch_boolean(parts, OpType.Add)


def silo(rng: np.random.Generator) -> Manifold:
    """One to three round silos side by side (each touching the next), domed or coned."""
    n = int(rng.integers(1, 4))
    r = rng.uniform(2, 6)
    parts = []
    for i in range(n):
        h = rng.uniform(2.5, 5) * r
        x = (i - (n - 1) / 2) * 1.9 * r
        top = (Manifold.sphere(r, ROUND_SEGMENTS).trim_by_plane((0, 0, 1), 0.0).scale((1, 1, rng.uniform(0.3, 0.8)))
               if rng.random() < 0.5 else _prism(r, rng.uniform(0.4, 1.0) * r, ROUND_SEGMENTS, 0.0))
        parts.append((_prism(r, h + OVERLAP_M) + top.translate((0, 0, h))).translate((x, 0, 0)))
    if n > 1:   # a walkway on top binds them into one body
        parts.append(_box(1.9 * r * (n - 1), 1.2, 1.0, 0, 0, min(p.bounding_box()[5] for p in parts) * 0.6))
    return Manifold.batch_boolean(parts, OpType.Add)


def blob(rng: np.random.Generator) -> Manifold:
    """An organic, statue-like solid on a plinth: a sphere whose radius in each direction a few
    smooth waves displace, stretched."""
    size = rng.uniform(0.4, 2.0)
    waves = [(rng.normal(size=3), rng.uniform(2.0, 6.0), rng.uniform(0, 2 * np.pi), rng.uniform(0.08, 0.25))
             for _ in range(int(rng.integers(4, 9)))]
    stretch = np.array([rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.0), rng.uniform(1.0, 2.2)])

    def displace(batch: np.ndarray) -> np.ndarray:
        d = batch / np.maximum(np.linalg.norm(batch, axis=1, keepdims=True), 1e-12)
        r = np.ones(len(batch))
        for axis, freq, phase, amp in waves:
            r += amp * np.sin(freq * d @ (axis / np.linalg.norm(axis)) + phase)
        # a radius along every direction from the centre: the surface stays star-shaped, so it
        # cannot cross itself, and positive
        return d * np.maximum(r, 0.35)[:, None] * stretch * size

    body = Manifold.sphere(1.0, 96).warp_batch(displace)
    lo = body.bounding_box()[2]
    plinth = rng.uniform(0.15, 0.4) * size
    base = _box(size * 1.4, size * 1.4, plinth + 0.2 * size)
    return base + body.translate((0, 0, plinth - lo))


def cantilever(rng: np.random.Generator) -> Manifold:
    """A block with a wider or offset block above it that overhangs one or two sides."""
    w, d, h = rng.uniform(8, 25), rng.uniform(8, 20), rng.uniform(4, 12)
    over = rng.uniform(0.3, 0.8)
    top_w, top_d, top_h = w * (1 + over), d * rng.uniform(0.8, 1.2), rng.uniform(3, 9)
    dx = rng.choice([-1, 1]) * (top_w - w) / 2
    return _box(w, d, h + OVERLAP_M) + _box(top_w, top_d, top_h, dx, 0, h)


def needle(rng: np.random.Generator) -> Manifold:
    """Thin and tall: a mast or obelisk six to twelve times as tall as it is wide."""
    r = rng.uniform(0.5, 3)
    h = rng.uniform(6, 12) * 2 * r
    sides = int(rng.choice([4, 8, ROUND_SEGMENTS]))
    return _prism(r * 1.6, r + OVERLAP_M, 4) + _prism(r, h, sides, r * rng.uniform(0.3, 0.9), z=r) \
        + _prism(r * 0.3, r, sides, 0.0, z=r + h - OVERLAP_M)


def slab(rng: np.random.Generator) -> Manifold:
    """Wide and flat: a long low block (a hall, a stand) with a few boxes on its roof."""
    w, d, h = rng.uniform(30, 60), rng.uniform(15, 40), rng.uniform(3, 7)
    parts = [_box(w, d, h)]
    for _ in range(int(rng.integers(1, 5))):
        sx, sy = rng.uniform(2, 8), rng.uniform(2, 8)
        x, y = rng.uniform(-(w - sx) / 2, (w - sx) / 2), rng.uniform(-(d - sy) / 2, (d - sy) / 2)
        parts.append(_box(sx, sy, rng.uniform(1, 3), x, y, h - OVERLAP_M))
    return Manifold.batch_boolean(parts, OpType.Add)


#: The families by name, in the order shapes take them in turn.
FAMILIES: dict[str, Builder] = {
    "footprint": footprint, "tower": tower, "dome": dome, "arch": arch, "bridge": bridge, "terraced": terraced,
    "silo": silo, "blob": blob, "cantilever": cantilever, "needle": needle, "slab": slab,
}
