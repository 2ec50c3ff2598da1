"""Doors as solid geometry: recess, casing, leaves with raised panels or a glass light, garage
doors with section lines, entrance steps and a canopy. Face coordinates (u, d, z), metres."""
from __future__ import annotations

import math

from houses3k.mesh.assembly import Assembly
from houses3k.model.design import Opening


def add_door(asm: Assembly, o: Opening, covered: bool) -> None:
    """Add door ``o``; ``covered`` means a porch already gives it a deck and a roof."""
    f, p = o.face, o.params
    u0, u1 = o.u - o.width / 2, o.u + o.width / 2
    z0, z1 = o.z0, o.z0 + o.height
    recess, frame = p["recess_m"], p["frame_m"]
    garage = o.kind == "garage"
    asm.cut(f.box(u0, u1, -recess, 0.05, z0 - (0.1 if z0 <= 0.0 else 0.0), z1), "wall")
    casing = (f.box(u0 - frame, u1 + frame, -0.02, 0.04, max(z0, 0.0), z1 + frame)
              - f.box(u0, u1, -1.0, 1.0, z0 - 1.0, z1))
    asm.insert(casing, "frame")
    leaf_mat = "garage_door" if garage else "door"
    leaf_front = -recess + 0.05
    asm.insert(f.box(u0 - 0.01, u1 + 0.01, -recess - 0.03, leaf_front, z0, z1 + 0.01), leaf_mat)
    if garage:
        sections = 4
        for k in range(1, sections):
            zk = z0 + (z1 - z0) * k / sections
            asm.insert(f.box(u0 + 0.05, u1 - 0.05, leaf_front - 0.01, leaf_front + 0.025, zk - 0.025, zk + 0.025),
                       leaf_mat)
        return
    _leaves(asm, o, u0, u1, z0, z1, leaf_front)
    if covered:
        return
    _steps_and_canopy(asm, o, u0, u1, z0, z1)


def _leaves(asm: Assembly, o: Opening, u0: float, u1: float, z0: float, z1: float, leaf_front: float) -> None:
    """A hinged door's leaves: the meeting stiles, the glazing and the raised panels."""
    f, p = o.face, o.params
    leaves = p["leaves"]
    lw = (u1 - u0) / leaves
    for li in range(leaves):
        lu0, lu1 = u0 + li * lw, u0 + (li + 1) * lw
        if li < leaves - 1:   # the meeting stile between two leaves
            asm.insert(f.box(lu1 - 0.02, lu1 + 0.02, leaf_front - 0.01, leaf_front + 0.02, z0, z1), "frame")
        top_z = z1
        if p["glazed"]:
            g0 = z0 + (z1 - z0) * 0.55
            asm.insert(f.box(lu0 + 0.1, lu1 - 0.1, leaf_front - 0.01, leaf_front + 0.015, g0, z1 - 0.12), "glass")
            top_z = g0 - 0.05
        n = p["panels"]
        if n:
            cols = 2 if n >= 4 and lw > 0.7 else 1
            rows = max(1, n // cols)
            pw = (lw - 0.16 - (cols - 1) * 0.08) / cols
            ph = (top_z - z0 - 0.2 - (rows - 1) * 0.1) / rows
            if pw > 0.08 and ph > 0.1:
                for c in range(cols):
                    for r in range(rows):
                        pu = lu0 + 0.08 + c * (pw + 0.08)
                        pz = z0 + 0.12 + r * (ph + 0.1)
                        asm.insert(f.box(pu, pu + pw, leaf_front - 0.01, leaf_front + 0.025, pz, pz + ph), "door")


def _steps_and_canopy(asm: Assembly, o: Opening, u0: float, u1: float, z0: float, z1: float) -> None:
    """An uncovered door's steps up to a raised sill, and its canopy."""
    f, p = o.face, o.params
    frame = p["frame_m"]
    if z0 > 0.12:
        n = max(1, math.ceil(z0 / 0.18))
        for i in range(n):
            asm.add(f.box(u0 - 0.3, u1 + 0.3, -0.05, 0.32 * (n - i), 0.0, z0 * (i + 1) / n), "plinth")
    canopy = p["canopy"]
    zc = z1 + frame + 0.15
    if canopy == "flat":
        asm.add(f.box(u0 - 0.45, u1 + 0.45, -0.05, 1.0, zc, zc + 0.14), "roof")
    elif canopy == "gable":
        half = (u1 - u0) / 2 + 0.5
        rise = half * math.tan(math.radians(35))
        um = (u0 + u1) / 2
        pts = [(um - half, d, z) for d in (-0.05, 1.1) for z in (zc, zc + 0.12)]
        pts += [(um + half, d, z) for d in (-0.05, 1.1) for z in (zc, zc + 0.12)]
        pts += [(um, d, zc + 0.12 + rise) for d in (-0.05, 1.1)]
        asm.add(f.hull(pts), "roof")
