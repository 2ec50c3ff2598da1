"""Porches: a raised deck, columns (posts, tapered or round), a shed, flat or gabled roof, a
railing with a gap and steps at the door; front, wraparound or portico layouts. Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, frustum, hull, polygon
from houses3k.model.design import Porch

SHED_PITCH_DEG = 14.0
#: Lowest deck top (m): a porch on a slab still has a step up.
MIN_DECK_M = 0.12
#: How far the deck and the roof reach back into the wall they stand against (m).
WALL_TUCK_M = 0.2
#: Columns stand this far in from the deck's edges (m), at most this far apart.
COLUMN_INSET_M = 0.25
COLUMN_SPACING_M = 2.8
#: A column's top reaches this far into the roof above it (m), so the two fuse.
COLUMN_OVERLAP_M = 0.02
#: A shed roof's top at the wall stands this far above the porch's roof line; its slab is this thick (m).
ROOF_LIFT_M = 0.2
ROOF_SLAB_M = 0.18
#: A flat porch roof's slab (m).
FLAT_ROOF_M = 0.2
#: The roof's overhang past the deck (m).
EAVE_M = 0.3
#: A portico's gable: its pitch, its overhang at the sides, the height of its base (m).
PORTICO_PITCH_DEG = 35.0
PORTICO_SIDE_EAVE_M = 0.2
PORTICO_BASE_M = 0.15
#: The railing's opening at the door, half of it (m); the steps' half width, rise and tread (m).
DOOR_GAP_HALF_M = 0.75
STEP_HALF_WIDTH_M = 0.7
STEP_RISE_M = 0.18
STEP_TREAD_M = 0.32


def _column(asm: Assembly, porch: Porch, x: float, y: float, z0: float, z1: float) -> None:
    c = porch.column
    w = c["width"]
    if c["base"]:
        asm.add(box(x - 0.65 * w, x + 0.65 * w, y - 0.65 * w, y + 0.65 * w, z0 - 0.01, z0 + 0.2), "column")
        asm.add(box(x - 0.6 * w, x + 0.6 * w, y - 0.6 * w, y + 0.6 * w, z1 - 0.18, z1 + 0.01), "column")
    sides = c["sides"]
    r0 = w / 2 / math.cos(math.pi / sides)
    phase = math.pi / sides
    asm.add(frustum(polygon(x, y, r0, sides, phase), z0, polygon(x, y, r0 * c["taper"], sides, phase), z1),
            "column")


def _railing(asm: Assembly, pts: list[tuple[float, float]], z: float, gap: tuple[float, float] | None) -> None:
    """Rails and balusters along the straight run pts[0] -> pts[1] (axis-aligned)."""
    (xa, ya), (xb, yb) = pts
    along_x = abs(xb - xa) > abs(yb - ya)
    lo, hi = sorted((xa, xb) if along_x else (ya, yb))
    runs = [(lo, hi)]
    if gap:
        runs = [(a, b) for a, b in ((lo, gap[0]), (gap[1], hi)) if b - a > 0.3]
    fixed = ya if along_x else xa

    def bar(a: float, b: float, half: float, z0: float, z1: float) -> None:
        if along_x:
            asm.add(box(a, b, fixed - half, fixed + half, z0, z1), "railing")
        else:
            asm.add(box(fixed - half, fixed + half, a, b, z0, z1), "railing")

    for a, b in runs:
        # rails reach 5 cm into the columns; newel posts at both ends hold a run cut by the gap
        for zr0, zr1 in ((z + 0.1, z + 0.17), (z + 0.85, z + 0.93)):
            bar(a - 0.05, b + 0.05, 0.035, zr0, zr1)
        bar(a - 0.05, a + 0.05, 0.05, z - 0.01, z + 0.98)
        bar(b - 0.05, b + 0.05, 0.05, z - 0.01, z + 0.98)
        n = max(1, int((b - a) / 0.35))
        for i in range(1, n):
            t = a + (b - a) * i / n
            bar(t - 0.022, t + 0.022, 0.022, z + 0.12, z + 0.9)


def add_porch(asm: Assembly, porch: Porch) -> None:
    """The porch's deck, front columns, railing and steps, its roof, and the side run of a
    wraparound porch."""
    p = porch
    deck = max(p.deck_z, MIN_DECK_M)
    z_col = _front(asm, p, deck)
    _roof(asm, p)
    if p.wrap_side:
        _side_run(asm, p, deck, z_col)


def _shed_top(p: Porch) -> float:
    """Height of a shed roof's top surface where it meets the wall."""
    return p.roof_z + ROOF_LIFT_M


def _front(asm: Assembly, p: Porch, deck: float) -> float:
    """Deck, front columns, railing (with a gap at the door) and the steps; returns the
    columns' top (m)."""
    yf = p.y0 + p.depth
    asm.add(box(p.x0, p.x1, p.y0 - WALL_TUCK_M, yf, 0.0, deck), "floor")
    cw = p.column["width"]
    # the front columns stand under the roof's underside, which a shed roof slopes down to
    if p.roof == "shed":
        under = _shed_top(p) - ROOF_SLAB_M - (p.depth - COLUMN_INSET_M) * math.tan(math.radians(SHED_PITCH_DEG))
    else:
        under = p.roof_z
    z_col = under + COLUMN_OVERLAP_M
    span = p.x1 - p.x0 - 2 * COLUMN_INSET_M
    n = max(2, math.ceil(span / COLUMN_SPACING_M) + 1)
    xs = [p.x0 + COLUMN_INSET_M + span * i / (n - 1) for i in range(n)]
    yc = yf - COLUMN_INSET_M
    for x in xs:
        _column(asm, p, x, yc, deck, z_col)
    door_gap = (p.door_u - DOOR_GAP_HALF_M, p.door_u + DOOR_GAP_HALF_M)
    if p.railing:
        for a, b in zip(xs[:-1], xs[1:], strict=False):
            gap = door_gap if a < p.door_u < b else None
            _railing(asm, [(a + cw / 2, yc), (b - cw / 2, yc)], deck, gap)
    nsteps = max(1, math.ceil(deck / STEP_RISE_M))
    for i in range(nsteps):
        asm.add(box(p.door_u - STEP_HALF_WIDTH_M, p.door_u + STEP_HALF_WIDTH_M, yf - 0.05,
                    yf + STEP_TREAD_M * (nsteps - i), 0.0, deck * (i + 1) / (nsteps + 1) + 0.01), "plinth")
    return z_col


def _roof(asm: Assembly, p: Porch) -> None:
    """The porch roof over the front (and, wrapped, the corner): shed, flat, or a portico's
    gable whose ridge runs out from the wall, pediment to the street."""
    yf = p.y0 + p.depth
    x_lo, x_hi = p.x0 - EAVE_M, p.x1 + EAVE_M
    y_out = yf + EAVE_M
    if p.wrap_side == "right":
        x_hi = p.wrap_x + p.depth + EAVE_M
    elif p.wrap_side == "left":
        x_lo = p.wrap_x - p.depth - EAVE_M
    if p.roof == "shed":
        z_high = _shed_top(p)
        z_low = z_high - (y_out - p.y0 + WALL_TUCK_M) * math.tan(math.radians(SHED_PITCH_DEG))
        asm.add(hull([(x, y, z) for x in (x_lo, x_hi) for (y, z) in
                      ((p.y0 - WALL_TUCK_M, z_high - ROOF_SLAB_M), (p.y0 - WALL_TUCK_M, z_high),
                       (y_out, z_low - ROOF_SLAB_M), (y_out, z_low))]),
                "roof")
    elif p.roof == "flat":
        asm.add(box(x_lo, x_hi, p.y0 - WALL_TUCK_M, y_out, p.roof_z, p.roof_z + FLAT_ROOF_M), "roof")
    else:
        half = (p.x1 - p.x0) / 2 + PORTICO_SIDE_EAVE_M
        xm = (p.x0 + p.x1) / 2
        rise = half * math.tan(math.radians(PORTICO_PITCH_DEG))
        pts = [(xm + sx * half, y, z) for sx in (-1, 1) for y in (p.y0 - EAVE_M, y_out)
               for z in (p.roof_z, p.roof_z + PORTICO_BASE_M)]
        pts += [(xm, y, p.roof_z + PORTICO_BASE_M + rise) for y in (p.y0 - EAVE_M, y_out)]
        asm.add(hull(pts), "roof")


def _side_run(asm: Assembly, p: Porch, deck: float, z_col: float) -> None:
    """A wraparound porch's run along the side wall: its deck, columns, railing and shed roof
    (x measured out from the wrapped wall, s = +1 right, -1 left)."""
    yf = p.y0 + p.depth
    cw = p.column["width"]
    s = 1.0 if p.wrap_side == "right" else -1.0
    xw = p.wrap_x
    xa, xb = sorted((xw - s * WALL_TUCK_M, xw + s * p.depth))
    asm.add(box(xa, xb, p.wrap_y0, yf, 0.0, deck), "floor")
    xc = xw + s * (p.depth - COLUMN_INSET_M)
    ys_span = (yf - COLUMN_INSET_M) - (p.wrap_y0 + COLUMN_INSET_M)
    m = max(2, math.ceil(ys_span / COLUMN_SPACING_M) + 1)
    ys = [p.wrap_y0 + COLUMN_INSET_M + ys_span * i / (m - 1) for i in range(m)]
    for y in ys[:-1]:   # the last stands at the corner: the front's end column
        _column(asm, p, xc, y, deck, z_col)
    if p.railing:
        for a, b in zip(ys[:-1], ys[1:], strict=False):
            _railing(asm, [(xc, a + cw / 2), (xc, b - cw / 2)], deck, None)
    x_in, x_out = xw - s * WALL_TUCK_M, xw + s * (p.depth + EAVE_M)
    y_out = yf + EAVE_M
    z_high = _shed_top(p)
    z_low = z_high - (p.depth + (WALL_TUCK_M + EAVE_M)) * math.tan(math.radians(SHED_PITCH_DEG))
    asm.add(hull([(x, y, z) for y in (p.wrap_y0 - EAVE_M, y_out) for (x, z) in
                  ((x_in, z_high - ROOF_SLAB_M), (x_in, z_high), (x_out, z_low - ROOF_SLAB_M), (x_out, z_low))]),
            "roof")
