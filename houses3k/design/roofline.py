"""Roof heights shared by the design sampler (to seat dormers and size wings) and the roof parts:
shell thickness, eave, ridge and roof-surface heights of a volume. Metres, degrees.
"""
from __future__ import annotations

import math

from houses3k.model.design import RoofSpec, Volume

#: The inner hull is grown this far (m) sideways along x and y (see :func:`_inner`).
INNER_GROW_M = 0.01


#: The shell's underside passes this far (m) below the wall top on the wall line.
SEAT_M = 0.02


def _t(deg: float) -> float:
    return math.tan(math.radians(deg))


def overhang_rect(vol: Volume) -> tuple[float, float, float, float]:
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
        a0, a1, c0, c1 = overhang_rect(vol)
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
    return vol.top_z + shell_drop(vol) - r.fascia_m - r.overhang_m * slope - SEAT_M - _grow_rise(vol)


def _grow_rise(vol: Volume) -> float:
    """How far growing the inner hull sideways raises its sloped faces: up to sqrt(2) * grow *
    slope (a tower's facets grow along both axes); the seat is measured below that."""
    return math.sqrt(2.0) * INNER_GROW_M * _t(_eave_pitch(vol))


def wall_underside_z(vol: Volume) -> float:
    """Height of the roof shell's underside on the wall line (m), a pitched roof's."""
    return vol.top_z - SEAT_M - _grow_rise(vol)


def slope_break(vol: Volume) -> tuple[float, float]:
    """Mansard / gambrel: (horizontal inset of the slope break, height of the lower slope)."""
    r = vol.roof
    a0, a1, c0, c1 = overhang_rect(vol)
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
    a0, a1, c0, c1 = overhang_rect(vol)
    ha, hc = (a1 - a0) / 2, (c1 - c0) / 2
    if r.shape in ("gable", "hip"):
        return ze + (hc if r.shape == "gable" or ha >= hc else ha) * _t(r.pitch_deg)
    if r.shape == "pyramid":
        return ze + min(ha, hc) * _t(r.pitch_deg)
    if r.shape == "shed":
        return ze + 2 * hc * _t(r.pitch_deg)
    inset, lh = slope_break(vol)
    upper_half = (min(ha, hc) if r.shape == "mansard" else hc) - inset
    return ze + lh + upper_half * _t(r.pitch_deg)


def surface_z(roof: RoofSpec, s: float, vol: Volume) -> float:
    """Height of the outer roof surface at horizontal distance ``s`` (m) in from the eave edge,
    measured across the ridge (used to seat dormers)."""
    ze = eave_z(vol) + roof.fascia_m
    if roof.shape in ("mansard", "gambrel"):
        inset, lh = slope_break(vol)
        if s <= inset:
            return ze + s * _t(roof.lower_pitch_deg)
        return ze + lh + (s - inset) * _t(roof.pitch_deg)
    return ze + s * _t(roof.pitch_deg)
