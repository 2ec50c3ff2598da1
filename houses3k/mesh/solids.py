"""Parametric solids on manifold3d (hulls, boxes, prisms) and wall frames to place parts on.

Every part is a convex hull (a box, a prism, a roof), so it is a valid manifold by
construction; the house is then made by boolean operations only, which keep it one closed,
oriented 2-manifold. Parts are tagged with a material through manifold3d's original ids.
Units are metres; z is up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d as m3d
import numpy as np

Manifold = m3d.Manifold


def hull(points: np.ndarray | list) -> Manifold:
    """Convex hull of (N, 3) points in metres."""
    solid = Manifold.hull_points(np.asarray(points, dtype=np.float64))
    if solid.is_empty():
        raise ValueError("degenerate part: its points are coplanar or fewer than 4")
    return solid


def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> Manifold:
    """Axis-aligned box from its bounds in metres."""
    if not (x1 > x0 and y1 > y0 and z1 > z0):
        raise ValueError(f"degenerate box {(x0, x1, y0, y1, z0, z1)}")
    return Manifold.cube([x1 - x0, y1 - y0, z1 - z0]).translate([x0, y0, z0])


def polygon(cx: float, cy: float, radius: float, sides: int, phase: float = 0.0) -> np.ndarray:
    """(sides, 2) vertices of a regular polygon (circumradius in metres, phase in radians)."""
    a = phase + 2.0 * np.pi * np.arange(sides) / sides
    return np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1)


def prism(poly: np.ndarray, z0: float, z1: float) -> Manifold:
    """Vertical prism over a convex (N, 2) polygon from z0 to z1."""
    lo = np.column_stack([poly, np.full(len(poly), z0)])
    hi = np.column_stack([poly, np.full(len(poly), z1)])
    return hull(np.vstack([lo, hi]))


def frustum(poly0: np.ndarray, z0: float, poly1: np.ndarray, z1: float) -> Manifold:
    """Hull of two convex polygons at heights z0 and z1 (a tapered column, a cone)."""
    lo = np.column_stack([poly0, np.full(len(poly0), z0)])
    hi = np.column_stack([poly1, np.full(len(poly1), z1)])
    return hull(np.vstack([lo, hi]))


@dataclass(frozen=True)
class Face:
    """A vertical wall face, as a frame for placing openings and trims on it.

    ``origin`` is a point on the face at z = 0, ``normal`` the unit outward horizontal normal,
    and ``length`` the extent along the tangent (``normal`` turned 90 degrees counter-clockwise
    seen from above, i.e. ``(-ny, nx)``). Local coordinates: ``u`` along the tangent from the
    origin, ``d`` outward from the face, ``z`` up; all in metres.
    """

    origin: tuple[float, float]
    normal: tuple[float, float]
    length: float
    z0: float = 0.0
    z1: float = 0.0

    @property
    def tangent(self) -> tuple[float, float]:
        return (-self.normal[1], self.normal[0])

    def point(self, u: float, d: float) -> tuple[float, float]:
        tx, ty = self.tangent
        nx, ny = self.normal
        return (self.origin[0] + u * tx + d * nx, self.origin[1] + u * ty + d * ny)

    def box(self, u0: float, u1: float, d0: float, d1: float, z0: float, z1: float) -> Manifold:
        """A box in face coordinates (exact for axis-aligned faces)."""
        if not (u1 > u0 and d1 > d0 and z1 > z0):
            raise ValueError(f"degenerate face box {(u0, u1, d0, d1, z0, z1)}")
        corners = [(*self.point(u, d), z) for u in (u0, u1) for d in (d0, d1) for z in (z0, z1)]
        return hull(corners)

    def hull(self, pts_udz: list[tuple[float, float, float]]) -> Manifold:
        """Convex hull of points given in face coordinates (u, d, z)."""
        return hull([(*self.point(u, d), z) for u, d, z in pts_udz])


def axis_face(side: str, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> Face:
    """The face of the rectangle [x0, x1] x [y0, y1] on ``side`` (front = +y, back = -y,
    right = +x, left = -x), with u running from 0 to the side's length."""
    if side == "front":
        return Face((x1, y1), (0.0, 1.0), x1 - x0, z0, z1)
    if side == "back":
        return Face((x0, y0), (0.0, -1.0), x1 - x0, z0, z1)
    if side == "right":
        return Face((x1, y0), (1.0, 0.0), y1 - y0, z0, z1)
    if side == "left":
        return Face((x0, y1), (-1.0, 0.0), y1 - y0, z0, z1)
    raise ValueError(f"unknown side {side!r}")


def polygon_faces(poly: np.ndarray, z0: float, z1: float) -> list[Face]:
    """Faces of a convex counter-clockwise polygon prism, one per edge."""
    faces = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        edge = b - a
        length = float(math.hypot(*edge))
        t = edge / length
        normal = (float(t[1]), float(-t[0]))  # outward for a counter-clockwise polygon
        faces.append(Face((float(a[0]), float(a[1])), normal, length, z0, z1))
    return faces
