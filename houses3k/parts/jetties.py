"""Jettied upper storeys: the wall above the first floor stood out past the wall below, its top
following the roof's underside into the shell, on a beam with joist ends beneath. Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, hull
from houses3k.model.design import Jetty

#: Spacing (m) of the joist ends under a jetty.
JOIST_SPACING_M = 0.9


def add_jetty(asm: Assembly, j: Jetty) -> None:
    yf = j.y + j.projection
    back = j.y - 0.1   # reaches into the wall below, so the union is one body
    asm.add(hull([(x, y, z) for x in (j.x0, j.x1) for (y, z) in
                  ((back, j.z), (yf, j.z), (back, j.top_wall), (yf, j.top_front))]), j.material)
    asm.add(box(j.x0 - 0.04, j.x1 + 0.04, yf - 0.16, yf + 0.04, j.z - j.beam_m, j.z + 0.02), "trim")
    n = max(2, math.ceil((j.x1 - j.x0) / JOIST_SPACING_M) + 1)
    for i in range(n):
        x = j.x0 + 0.1 + (j.x1 - j.x0 - 0.2) * i / (n - 1)
        asm.add(box(x - 0.06, x + 0.06, j.y - 0.05, yf - 0.1, j.z - 0.14, j.z + 0.01), "trim")
