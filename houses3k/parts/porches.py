"""Porches: a raised deck, columns (posts, tapered or round), a shed, flat or gabled roof, a
railing with a gap and steps at the door; front, wraparound or portico layouts. Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, frustum, hull, polygon
from houses3k.model.design import Porch

SHED_PITCH_DEG = 14.0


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
    p = porch
    yf = p.y0 + p.depth
    deck = max(p.deck_z, 0.12)
    asm.add(box(p.x0, p.x1, p.y0 - 0.2, yf, 0.0, deck), "floor")
    inset = 0.25
    z_high = p.roof_z + 0.2
    slope = math.tan(math.radians(SHED_PITCH_DEG))
    cw = p.column["width"]

    def roof_under(dist_from_wall: float) -> float:
        if p.roof == "shed":
            return z_high - 0.18 - dist_from_wall * slope
        return p.roof_z

    # front columns
    span = p.x1 - p.x0 - 2 * inset
    n = max(2, math.ceil(span / 2.8) + 1)
    xs = [p.x0 + inset + span * i / (n - 1) for i in range(n)]
    yc = yf - inset
    z_col = roof_under(p.depth - inset) + 0.02
    for x in xs:
        _column(asm, p, x, yc, deck, z_col)
    door_gap = (p.door_u - 0.75, p.door_u + 0.75)
    if p.railing:
        for a, b in zip(xs[:-1], xs[1:], strict=False):
            gap = door_gap if a < p.door_u < b else None
            _railing(asm, [(a + cw / 2, yc), (b - cw / 2, yc)], deck, gap)
    # steps at the door
    nsteps = max(1, math.ceil(deck / 0.18))
    for i in range(nsteps):
        asm.add(box(p.door_u - 0.7, p.door_u + 0.7, yf - 0.05, yf + 0.32 * (nsteps - i), 0.0,
                    deck * (i + 1) / (nsteps + 1) + 0.01), "plinth")

    x_lo, x_hi = p.x0 - 0.3, p.x1 + 0.3
    y_out = yf + 0.3
    if p.wrap_side == "right":
        x_hi = p.wrap_x + p.depth + 0.3
    elif p.wrap_side == "left":
        x_lo = p.wrap_x - p.depth - 0.3
    if p.roof == "shed":
        z_low = z_high - (y_out - p.y0 + 0.2) * slope
        asm.add(hull([(x, y, z) for x in (x_lo, x_hi) for (y, z) in
                      ((p.y0 - 0.2, z_high - 0.18), (p.y0 - 0.2, z_high), (y_out, z_low - 0.18), (y_out, z_low))]),
                "roof")
    elif p.roof == "flat":
        asm.add(box(x_lo, x_hi, p.y0 - 0.2, y_out, p.roof_z, p.roof_z + 0.2), "roof")
    else:   # gable (portico): ridge runs out from the wall, pediment to the street
        half = (p.x1 - p.x0) / 2 + 0.2
        xm = (p.x0 + p.x1) / 2
        rise = half * math.tan(math.radians(35))
        pts = [(xm + sx * half, y, z) for sx in (-1, 1) for y in (p.y0 - 0.3, y_out)
               for z in (p.roof_z, p.roof_z + 0.15)]
        pts += [(xm, y, p.roof_z + 0.15 + rise) for y in (p.y0 - 0.3, y_out)]
        asm.add(hull(pts), "roof")

    if p.wrap_side:
        # the side run: x measured out from the wrapped wall (s = +1 right, -1 left)
        s = 1.0 if p.wrap_side == "right" else -1.0
        xw = p.wrap_x
        xa, xb = sorted((xw - s * 0.2, xw + s * p.depth))
        asm.add(box(xa, xb, p.wrap_y0, yf, 0.0, deck), "floor")
        xc = xw + s * (p.depth - inset)
        ys_span = (yf - inset) - (p.wrap_y0 + inset)
        m = max(2, math.ceil(ys_span / 2.8) + 1)
        ys = [p.wrap_y0 + inset + ys_span * i / (m - 1) for i in range(m)]
        for y in ys[:-1]:
            _column(asm, p, xc, y, deck, z_col)
        if p.railing:
            for a, b in zip(ys[:-1], ys[1:], strict=False):
                _railing(asm, [(xc, a + cw / 2), (xc, b - cw / 2)], deck, None)
        x_in, x_out = xw - s * 0.2, xw + s * (p.depth + 0.3)
        z_low = z_high - (p.depth + 0.5) * slope
        asm.add(hull([(x, y, z) for y in (p.wrap_y0 - 0.3, y_out) for (x, z) in
                      ((x_in, z_high - 0.18), (x_in, z_high), (x_out, z_low - 0.18), (x_out, z_low))]),
                "roof")
