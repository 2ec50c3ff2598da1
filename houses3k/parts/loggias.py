"""Loggias: a recess cut into an upper storey, floored, with a railing or a solid parapet across
its mouth (the glazed door in its back wall is an ordinary opening). Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box
from houses3k.model.design import Loggia

#: Inserts reach this far (m) into the recess's walls: laid on them they would be face-to-face
#: contacts, which boolean engines may resolve either way.
BITE_M = 0.01


def add_loggia(asm: Assembly, lg: Loggia) -> None:
    x0, x1, y, z = lg.x0, lg.x1, lg.y, lg.floor_z
    asm.cut(box(x0, x1, y - lg.depth, y + 0.1, z, lg.ceiling_z), "wall")
    b = BITE_M
    asm.insert(box(x0 - b, x1 + b, y - lg.depth - b, y + 0.03, z - 0.05, z + 0.03), "floor")
    top = z + lg.railing_height_m
    if not lg.balusters:
        asm.insert(box(x0 - b, x1 + b, y - 0.12, y + 0.03, z, top), "wall")
        return
    asm.insert(box(x0 - b, x1 + b, y - 0.05, y + 0.03, top - 0.06, top), "railing")
    n = max(2, math.ceil((x1 - x0) / 0.3))
    for i in range(1, n):
        x = x0 + (x1 - x0) * i / n
        asm.insert(box(x - 0.02, x + 0.02, y - 0.03, y + 0.01, z, top - 0.04), "railing")
