"""Jettied upper storeys: the wall above the first floor stood out past the wall below (front or
back), its top following the roof's underside into the shell, on a beam with joist ends beneath.
Metres."""
from __future__ import annotations

import math
from dataclasses import replace

from houses3k.design.roofline import overhang_rect
from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, hull
from houses3k.model.design import Jetty
from houses3k.parts.roofs import pitched_shell

#: Spacing (m) of the joist ends under a jetty.
JOIST_SPACING_M = 0.9
#: The eave's extension reaches this far (m) past the jetty's ends, and this far back into the
#: roof it extends, so the two are one body.
EAVE_SIDE_M = 0.15
EAVE_LAP_M = 0.1


def add_jetty(asm: Assembly, j: Jetty) -> None:
    yf = j.face_y
    back = j.y - j.side * 0.1   # reaches into the wall below, so the union is one body
    asm.add(hull([(x, y, z) for x in (j.x0, j.x1) for (y, z) in
                  ((back, j.z), (yf, j.z), (back, j.top_wall), (yf, j.top_front))]), j.material)
    asm.add(box(j.x0 - 0.04, j.x1 + 0.04, *sorted((yf - j.side * 0.16, yf + j.side * 0.04)),
                j.z - j.beam_m, j.z + 0.02), "trim")
    n = max(2, math.ceil((j.x1 - j.x0) / JOIST_SPACING_M) + 1)
    for i in range(n):
        x = j.x0 + 0.1 + (j.x1 - j.x0 - 0.2) * i / (n - 1)
        asm.add(box(x - 0.06, x + 0.06, *sorted((j.y - j.side * 0.05, yf - j.side * 0.1)),
                    j.z - 0.14, j.z + 0.01), "trim")
    vol = j.volume
    if vol is not None and j.eave_m > vol.roof.overhang_m:
        _extend_eave(asm, j)


def _extend_eave(asm: Assembly, j: Jetty) -> None:
    """The roof's eave carried out over the jetty's run to ``j.eave_m`` from the wall line: a strip
    of the shell the same roof would have with that overhang. Its planes are the roof's own (an
    eave drawn farther out keeps the ridge and the pitch), so the strip continues the shell."""
    vol = j.volume
    grown = replace(vol, roof=replace(vol.roof, overhang_m=j.eave_m))
    a0, a1, _, _ = overhang_rect(vol)
    x0, x1 = max(j.x0 - EAVE_SIDE_M, a0), min(j.x1 + EAVE_SIDE_M, a1)
    old_edge = j.y + j.side * vol.roof.overhang_m
    new_edge = j.y + j.side * (j.eave_m + 0.05)
    strip = box(x0, x1, *sorted((old_edge - j.side * EAVE_LAP_M, new_edge)), j.z, vol.top_z + 50.0)
    asm.add(pitched_shell(grown) ^ strip, "roof")
