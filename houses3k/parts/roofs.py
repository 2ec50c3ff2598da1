"""Roof solids: gable, hip, pyramid, shed, flat (with parapet), mansard and gambrel, and towers.

Every pitched roof starts from one convex outer hull ``S`` over the footprint expanded by the
overhang. The roof shell is ``S`` minus ``S`` moved down by the shell's vertical thickness, so the
overhang has a real soffit underneath (the space under the eaves that a camera can look into);
the part of the moved-down solid inside the wall footprint fills the space between the wall top
and the shell (the gable triangles, the attic). The eave height is chosen so that the shell's
underside passes :data:`SEAT_M` below the wall top on the wall line: the wall and the trims at
its top reach into the shell instead of touching it, a contact that boolean engines are free to
resolve either way (manifold3d 4 left sealed slivers there that 3.5 had split off). Metres,
degrees.
"""
from __future__ import annotations

import math

import numpy as np

from houses3k.design.roofline import (
    INNER_GROW_M,
    eave_z,
    overhang_rect,
    ridge_z,
    shell_drop,
    slope_break,
)
from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import Manifold, box, hull, polygon, prism
from houses3k.model.design import Volume

#: The gable fill reaches this far (m) up into the shell: merely touching, the two would stay
#: separate bodies after the union.
FILL_OVERLAP_M = 0.03


def _outer_points(vol: Volume) -> np.ndarray:
    """Points whose convex hull is the roof's outer solid ``S``, in world (x, y, z)."""
    r = vol.roof
    a0, a1, c0, c1 = overhang_rect(vol)
    ha, hc = (a1 - a0) / 2, (c1 - c0) / 2
    am, cm = (a0 + a1) / 2, (c0 + c1) / 2
    ze = eave_z(vol)
    zf = ze + r.fascia_m
    zr = ridge_z(vol)
    pts = [(a, c, z) for a in (a0, a1) for c in (c0, c1) for z in (ze, zf)]
    if r.shape == "gable":
        pts += [(a0, cm, zr), (a1, cm, zr)]
    elif r.shape == "hip":
        if ha > hc + 1e-6:
            pts += [(a0 + hc, cm, zr), (a1 - hc, cm, zr)]
        else:
            pts += [(am, cm, zr)]
    elif r.shape == "pyramid":
        pts += [(am, cm, zr)]
    elif r.shape == "shed":
        hi = c1 if r.high_side > 0 else c0
        pts = [(a, c, ze) for a in (a0, a1) for c in (c0, c1)]
        lo = c0 if r.high_side > 0 else c1
        pts += [(a, lo, zf) for a in (a0, a1)] + [(a, hi, zr) for a in (a0, a1)]
    elif r.shape in ("mansard", "gambrel"):
        inset, lh = slope_break(vol)
        zb = zf + lh
        if r.shape == "mansard":
            pts += [(a, c, zb) for a in (a0 + inset, a1 - inset) for c in (c0 + inset, c1 - inset)]
            ua0, ua1, uc0, uc1 = a0 + inset, a1 - inset, c0 + inset, c1 - inset
            uha, uhc = (ua1 - ua0) / 2, (uc1 - uc0) / 2
            if uha > uhc + 1e-6:
                pts += [(ua0 + uhc, cm, zr), (ua1 - uhc, cm, zr)]
            else:
                pts += [(am, cm, zr)]
        else:
            pts += [(a, c, zb) for a in (a0, a1) for c in (c0 + inset, c1 - inset)]
            pts += [(a0, cm, zr), (a1, cm, zr)]
    else:
        raise ValueError(f"unknown roof shape {r.shape!r}")
    arr = np.asarray(pts, dtype=np.float64)
    if r.ridge_axis == "y":
        arr = arr[:, [1, 0, 2]]
    return arr


def _inner(points: np.ndarray, drop: float) -> Manifold:
    """The outer hull moved down by ``drop`` and grown :data:`INNER_GROW_M` sideways: shared vertical planes
    between the two would leave zero-thickness sheets in their difference."""
    pts = points.copy()
    centre = (pts[:, :2].min(0) + pts[:, :2].max(0)) / 2
    off = pts[:, :2] - centre
    pts[:, :2] += INNER_GROW_M * np.sign(np.where(np.abs(off) > 1e-9, off, 0.0))
    pts[:, 2] -= drop
    return hull(pts)


def add_roof(asm: Assembly, vol: Volume) -> None:
    """Add the roof of ``vol`` (shell as ``roof``, gable fill as ``wall``) to ``asm``."""
    r = vol.roof
    if vol.tower_sides:
        _add_tower_roof(asm, vol)
        return
    if r.shape == "flat":
        o = r.overhang_m
        asm.add(box(vol.x0 - o, vol.x1 + o, vol.y0 - o, vol.y1 + o, vol.top_z - 0.02,
                    vol.top_z + r.thickness_m), "roof")
        if r.parapet_m > 0:
            z0 = vol.top_z + r.thickness_m - 0.02
            ring = (box(vol.x0, vol.x1, vol.y0, vol.y1, z0, z0 + r.parapet_m)
                    - box(vol.x0 + 0.25, vol.x1 - 0.25, vol.y0 + 0.25, vol.y1 - 0.25, z0 + 0.02, z0 + r.parapet_m + 1))
            asm.add(ring, "wall")
            asm.add(box(vol.x0 - 0.04, vol.x1 + 0.04, vol.y0 - 0.04, vol.y1 + 0.04, z0 + r.parapet_m - 0.01,
                        z0 + r.parapet_m + 0.06)
                    - box(vol.x0 + 0.21, vol.x1 - 0.21, vol.y0 + 0.21, vol.y1 - 0.21, z0, z0 + r.parapet_m + 1),
                    "trim")
        return
    shell, inner = _shell_and_inner(vol)
    asm.add(shell, "roof")
    footprint = box(vol.x0, vol.x1, vol.y0, vol.y1, vol.top_z - 0.05, ridge_z(vol) + 1.0)
    asm.add(inner.translate([0.0, 0.0, FILL_OVERLAP_M]) ^ footprint, "wall")


def _shell_and_inner(vol: Volume) -> tuple[Manifold, Manifold]:
    """A pitched roof's shell (its outer hull minus that hull moved down by the shell's
    thickness) and the moved-down hull, whose part inside the footprint fills the gables."""
    pts = _outer_points(vol)
    outer = hull(pts)
    inner = _inner(pts, shell_drop(vol))
    return outer - inner, inner


def pitched_shell(vol: Volume) -> Manifold:
    """The shell of a pitched roof of ``vol``, without the gable fill."""
    return _shell_and_inner(vol)[0]


def _add_tower_roof(asm: Assembly, vol: Volume) -> None:
    r = vol.roof
    cx, cy = vol.centre
    rad = (vol.x1 - vol.x0) / 2
    ze = eave_z(vol)
    zf = ze + r.fascia_m
    ring = polygon(cx, cy, rad + r.overhang_m, vol.tower_sides, phase=math.pi / vol.tower_sides)
    pts = [(x, y, z) for x, y in ring for z in (ze, zf)] + [(cx, cy, ridge_z(vol))]
    outer = hull(pts)
    inner = _inner(np.asarray(pts, dtype=np.float64), shell_drop(vol))
    asm.add(outer - inner, "roof")
    fill_box = prism(vol.tower_polygon(), vol.top_z - 0.05, ridge_z(vol) + 1.0)
    asm.add(inner.translate([0.0, 0.0, FILL_OVERLAP_M]) ^ fill_box, "wall")
    # a finial so the cone does not end in a needle
    asm.add(prism(polygon(cx, cy, 0.08, 8), ridge_z(vol) - 0.4, ridge_z(vol) + 0.5), "trim")
