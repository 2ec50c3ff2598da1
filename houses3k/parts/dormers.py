"""Dormers: a small walled volume standing out of a pitched roof, with a gable or shed roof and
a window in its front. Metres, degrees."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, hull
from houses3k.model.design import Dormer
from houses3k.parts.windows import add_window


def add_dormer(asm: Assembly, d: Dormer) -> None:
    x0, x1 = d.cx - d.width / 2, d.cx + d.width / 2
    asm.add(box(x0, x1, d.back_y, d.front_y, d.z0, d.wall_top), "wall")
    o = 0.15
    zb = d.wall_top - 0.04
    if d.roof == "gable":
        rise = (d.width / 2 + o) * math.tan(math.radians(d.pitch_deg))
        pts = [(x, y, z) for x in (x0 - o, x1 + o) for y in (d.back_y, d.front_y + o) for z in (zb, zb + 0.12)]
        pts += [(d.cx, y, zb + 0.12 + rise) for y in (d.back_y, d.front_y + o)]
    else:
        back_z = zb + (d.front_y - d.back_y) * math.tan(math.radians(d.pitch_deg))
        pts = [(x, y, z) for x in (x0 - o, x1 + o) for (y, z) in
               ((d.front_y + o, zb), (d.front_y + o, zb + 0.14), (d.back_y, back_z), (d.back_y, back_z + 0.14))]
    asm.add(hull(pts), "roof")
    if d.window is not None:
        add_window(asm, d.window)
