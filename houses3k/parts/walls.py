"""Wall bodies of volumes and the trims they carry: plinth, band courses, cornice, corner boards,
and a second cladding on upper storeys. Metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import box, polygon, prism
from houses3k.model.design import HouseDesign, Volume


def add_walls(asm: Assembly, vol: Volume, design: HouseDesign) -> None:
    walls, trims = design.walls, design.trims
    plinth_h = min(design.plinth_h, vol.floor_z) if vol.kind != "garage" else 0.15
    top = vol.top_z
    if vol.tower_sides:
        poly = vol.tower_polygon()
        asm.add(prism(poly, 0.0, top), "wall")
        cx, cy = vol.centre
        r = (vol.x1 - vol.x0) / 2
        grown = polygon(cx, cy, r + trims["plinth"]["projection_m"] / math.cos(math.pi / vol.tower_sides),
                        vol.tower_sides, phase=math.pi / vol.tower_sides)
        if plinth_h > 0.05:
            asm.add(prism(grown, 0.0, plinth_h), "plinth")
        if walls["band"] and vol.storeys > 1:
            for k in range(1, vol.storeys):
                z = vol.floor_z + k * vol.storey_h
                asm.add(prism(grown, z - 0.09, z + 0.09), "trim")
        return

    x0, x1, y0, y1 = vol.x0, vol.x1, vol.y0, vol.y1
    asm.add(box(x0, x1, y0, y1, 0.0, top), "wall")
    if walls["upper_alt"] and vol.storeys > 1:
        asm.add(box(x0 - 0.02, x1 + 0.02, y0 - 0.02, y1 + 0.02, vol.floor_z + vol.storey_h, top), "wall_alt")
    p = trims["plinth"]["projection_m"]
    if plinth_h > 0.05:
        asm.add(box(x0 - p, x1 + p, y0 - p, y1 + p, 0.0, plinth_h), "plinth")
    if walls["band"] and vol.storeys > 1:
        bh, bp = trims["band"]["height_m"], trims["band"]["projection_m"]
        for k in range(1, vol.storeys):
            z = vol.floor_z + k * vol.storey_h
            asm.add(box(x0 - bp, x1 + bp, y0 - bp, y1 + bp, z - bh / 2, z + bh / 2), "trim")
    if walls["cornice"] and vol.roof.shape != "flat":
        ch, cp = trims["cornice"]["height_m"], trims["cornice"]["projection_m"]
        asm.add(box(x0 - cp, x1 + cp, y0 - cp, y1 + cp, top - ch, top), "trim")
    if walls["corner_boards"]:
        w, cp = trims["corner_board"]["width_m"], trims["corner_board"]["projection_m"]
        for cx, sx in ((x0, 1), (x1, -1)):
            for cy, sy in ((y0, 1), (y1, -1)):
                bx = sorted((cx - sx * cp, cx + sx * (w - cp)))
                by = sorted((cy - sy * cp, cy + sy * (w - cp)))
                asm.add(box(bx[0], bx[1], by[0], by[1], plinth_h * 0.5, top - 0.02), "trim")
