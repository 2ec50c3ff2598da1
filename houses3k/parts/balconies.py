"""Balconies on an upper storey: a slab on the wall with balusters and rails, or a solid
parapet. Face coordinates (u, d, z), metres."""
from __future__ import annotations

from houses3k.mesh.assembly import Assembly
from houses3k.model.design import Balcony


def add_balcony(asm: Assembly, b: Balcony) -> None:
    f = b.face
    u0, u1 = b.u - b.width / 2, b.u + b.width / 2
    z = b.floor_z
    asm.add(f.box(u0, u1, -0.2, b.depth, z - b.slab_m, z), "floor")
    top = z + b.railing_height_m
    if not b.balusters:
        t = 0.1
        asm.add(f.box(u0, u1, b.depth - t, b.depth, z - 0.01, top), "wall")
        asm.add(f.box(u0, u0 + t, -0.05, b.depth, z - 0.01, top), "wall")
        asm.add(f.box(u1 - t, u1, -0.05, b.depth, z - 0.01, top), "wall")
        return
    r = 0.03
    asm.add(f.box(u0, u1, b.depth - 2 * r, b.depth, top - 0.06, top), "railing")
    asm.add(f.box(u0, u0 + 2 * r, -0.05, b.depth, top - 0.06, top), "railing")
    asm.add(f.box(u1 - 2 * r, u1, -0.05, b.depth, top - 0.06, top), "railing")
    n = max(2, int(b.width / 0.3))
    for i in range(n + 1):
        u = u0 + r + (b.width - 2 * r) * i / n
        asm.add(f.box(u - 0.02, u + 0.02, b.depth - r - 0.02, b.depth - r + 0.02, z - 0.01, top - 0.05), "railing")
    m = max(1, int(b.depth / 0.3))
    for j in range(1, m):
        d = b.depth * j / m
        for u in (u0 + r, u1 - r):
            asm.add(f.box(u - 0.02, u + 0.02, d - 0.02, d + 0.02, z - 0.01, top - 0.05), "railing")
