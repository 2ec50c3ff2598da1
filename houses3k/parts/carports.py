"""Carports: a flat roof on posts against a side wall, over a concrete pad, open at the street
end (and, without a back wall, at the far end too). Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box
from houses3k.model.design import Carport

#: Most span (m) between two posts along the carport's outer edge.
POST_SPAN_M = 3.2


def add_carport(asm: Assembly, c: Carport) -> None:
    s = c.side
    x_wall, x_out = c.x - s * 0.1, c.x + s * c.width   # the roof reaches into the wall: one body
    xa, xb = sorted((x_wall, x_out + s * 0.15))
    asm.add(box(xa, xb, c.y0 - 0.15, c.y1 + 0.15, c.height, c.height + c.roof_m), "roof")
    pa, pb = sorted((c.x, x_out))
    asm.add(box(pa, pb, c.y0, c.y1, 0.0, 0.05), "plinth")
    n = max(2, math.ceil((c.y1 - c.y0) / POST_SPAN_M) + 1)
    h = c.post_m / 2
    xp = x_out - s * (h + 0.05)
    for i in range(n):
        y = c.y0 + h + 0.05 + (c.y1 - c.y0 - c.post_m - 0.1) * i / (n - 1)
        asm.add(box(xp - h, xp + h, y - h, y + h, 0.0, c.height + 0.01), "column")
    if c.back_wall:
        wa, wb = sorted((c.x - s * 0.05, x_out))
        asm.add(box(wa, wb, c.y0, c.y0 + 0.2, 0.0, c.height + 0.01), "wall")
