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

from houses3k.design import RoofSpec, Volume
from houses3k.solids import Assembly, Manifold, box, hull, polygon, prism


#: The gable fill reaches this far (m) up into the shell: merely touching, the two would stay
#: separate bodies after the union.
FILL_OVERLAP_M = 0.03

#: The inner hull is grown this far (m) sideways along x and y (see :func:`_inner`).
INNER_GROW_M = 0.01

#: The shell's underside passes this far (m) below the wall top on the wall line.
SEAT_M = 0.02


def _t(deg: float) -> float:
    return math.tan(math.radians(deg))


def _local_rect(vol: Volume) -> tuple[float, float, float, float]:
    """(a0, a1, c0, c1): the footprint expanded by the overhang, along and across the ridge."""
    o = vol.roof.overhang_m
    if vol.roof.ridge_axis == "x":
        return vol.x0 - o, vol.x1 + o, vol.y0 - o, vol.y1 + o
    return vol.y0 - o, vol.y1 + o, vol.x0 - o, vol.x1 + o


def _eave_pitch(vol: Volume) -> float:
    r = vol.roof
    if r.shape in ("mansard", "gambrel"):
        return r.lower_pitch_deg
    if r.shape == "pyramid" and not vol.tower_sides:
        a0, a1, c0, c1 = _local_rect(vol)
        ha, hc = (a1 - a0) / 2, (c1 - c0) / 2
        rise = min(ha, hc) * _t(r.pitch_deg)
        return math.degrees(math.atan(rise / max(ha, hc)))
    return r.pitch_deg


def shell_drop(vol: Volume) -> float:
    """Vertical thickness of the roof shell (m)."""
    return vol.roof.thickness_m / math.cos(math.radians(_eave_pitch(vol)))


def eave_z(vol: Volume) -> float:
    """Height of the underside of the eave edge (m)."""
    r = vol.roof
    if r.shape == "flat":
        return vol.top_z
    slope = _t(_eave_pitch(vol))
    # growing the inner hull sideways raises its sloped faces by up to sqrt(2) * grow * slope
    # (a tower's facets grow along both axes); the seat is measured below that
    grow_rise = math.sqrt(2.0) * INNER_GROW_M * slope
    return vol.top_z + shell_drop(vol) - r.fascia_m - r.overhang_m * slope - SEAT_M - grow_rise


def _break(vol: Volume) -> tuple[float, float]:
    """Mansard / gambrel: (horizontal inset of the slope break, height of the lower slope)."""
    r = vol.roof
    a0, a1, c0, c1 = _local_rect(vol)
    half = min(a1 - a0, c1 - c0) / 2 if r.shape == "mansard" else (c1 - c0) / 2
    lh = r.lower_height_m
    inset = lh / _t(r.lower_pitch_deg)
    if inset > 0.7 * half:
        inset = 0.7 * half
        lh = inset * _t(r.lower_pitch_deg)
    return inset, lh


def ridge_z(vol: Volume) -> float:
    """Height of the highest point of the roof (m)."""
    r = vol.roof
    if r.shape == "flat":
        return vol.top_z + r.thickness_m + r.parapet_m
    ze = eave_z(vol) + r.fascia_m
    if vol.tower_sides:
        return ze + ((vol.x1 - vol.x0) / 2 + r.overhang_m) * _t(r.pitch_deg)
    a0, a1, c0, c1 = _local_rect(vol)
    ha, hc = (a1 - a0) / 2, (c1 - c0) / 2
    if r.shape in ("gable", "hip"):
        return ze + (hc if r.shape == "gable" or ha >= hc else ha) * _t(r.pitch_deg)
    if r.shape == "pyramid":
        return ze + min(ha, hc) * _t(r.pitch_deg)
    if r.shape == "shed":
        return ze + 2 * hc * _t(r.pitch_deg)
    inset, lh = _break(vol)
    upper_half = (min(ha, hc) if r.shape == "mansard" else hc) - inset
    return ze + lh + upper_half * _t(r.pitch_deg)


def surface_z(roof: RoofSpec, s: float, vol: Volume) -> float:
    """Height of the outer roof surface at horizontal distance ``s`` (m) in from the eave edge,
    measured across the ridge (used to seat dormers)."""
    ze = eave_z(vol) + roof.fascia_m
    if roof.shape in ("mansard", "gambrel"):
        inset, lh = _break(vol)
        if s <= inset:
            return ze + s * _t(roof.lower_pitch_deg)
        return ze + lh + (s - inset) * _t(roof.pitch_deg)
    return ze + s * _t(roof.pitch_deg)


def _outer_points(vol: Volume) -> np.ndarray:
    """Points whose convex hull is the roof's outer solid ``S``, in world (x, y, z)."""
    r = vol.roof
    a0, a1, c0, c1 = _local_rect(vol)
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
        inset, lh = _break(vol)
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
    pts = _outer_points(vol)
    outer = hull(pts)
    inner = _inner(pts, shell_drop(vol))
    asm.add(outer - inner, "roof")
    footprint = box(vol.x0, vol.x1, vol.y0, vol.y1, vol.top_z - 0.05, ridge_z(vol) + 1.0)
    asm.add(inner.translate([0.0, 0.0, FILL_OVERLAP_M]) ^ footprint, "wall")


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
    asm.add(inner.translate([0.0, 0.0, FILL_OVERLAP_M]) ^ prism(vol.tower_polygon(), vol.top_z - 0.05, ridge_z(vol) + 1.0), "wall")
    # a finial so the cone does not end in a needle
    asm.add(prism(polygon(cx, cy, 0.08, 8), ridge_z(vol) - 0.4, ridge_z(vol) + 0.5), "trim")
