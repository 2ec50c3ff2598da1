"""Chimneys: a brick stack or a round flue rising from inside the walls through the roof, with
a cap. Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, polygon, prism
from houses3k.model.design import Chimney


def add_chimney(asm: Assembly, c: Chimney) -> None:
    if c.round:
        r = c.width / 2
        asm.add(prism(polygon(c.cx, c.cy, r, 12), c.z0, c.z1), "chimney")
        if c.cap_m:
            asm.add(prism(polygon(c.cx, c.cy, r + 0.05, 12), c.z1 - 0.01, c.z1 + c.cap_m), "trim")
        return
    hw, hd = c.width / 2, c.depth / 2
    asm.add(box(c.cx - hw, c.cx + hw, c.cy - hd, c.cy + hd, c.z0, c.z1), "chimney")
    if c.cap_m:
        asm.add(box(c.cx - hw - 0.06, c.cx + hw + 0.06, c.cy - hd - 0.06, c.cy + hd + 0.06,
                    c.z1 - 0.01, c.z1 + c.cap_m), "chimney")
        # two flue pots
        for sx in (-1, 1):
            px = c.cx + sx * hw * 0.45
            asm.add(prism(polygon(px, c.cy, 0.09, 8, math.pi / 8), c.z1 + c.cap_m - 0.01, c.z1 + c.cap_m + 0.3),
                    "chimney")
