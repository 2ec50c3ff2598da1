"""Ground-truth surface points: the points Scan-RL measures coverage against.

10,000 points drawn uniformly by area from the house's outside surface, the bottom face resting
on the ground excluded (no camera can see it). The union that builds the house has already
removed every inner face. Seeded by the geometry, so the 5 texture sets share their points.
"""
from __future__ import annotations

import numpy as np

from groundwork.seeding import rng_for

N_POINTS = 10_000
GROUND_EPS_M = 1e-6


def visible_faces(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(F,) bool: every face but the downward ones lying on the ground plane z = 0."""
    on_ground = vertices[faces][:, :, 2].max(axis=1) < GROUND_EPS_M
    return ~(on_ground & (normals[:, 2] < -0.999))


def sample_surface(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, areas: np.ndarray,
                   n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` points uniform by area on the visible faces: (n, 3) points (m), (n, 3) unit normals,
    (n,) face index."""
    keep = np.nonzero(visible_faces(vertices, faces, normals))[0]
    cdf = np.cumsum(areas[keep])
    pick = keep[np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(keep) - 1)]
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    tri = vertices[faces[pick]]
    pts = (1 - s)[:, None] * tri[:, 0] + (s * (1 - r2))[:, None] * tri[:, 1] + (s * r2)[:, None] * tri[:, 2]
    return pts, normals[pick], pick


def ground_truth_points(geometry, seed: int = 0, n: int = N_POINTS):
    """Ground-truth points of a :class:`houses3k.builder.Geometry`: (points, normals)."""
    rng = rng_for(seed, "ground-truth", geometry.key)
    pts, nrm, _ = sample_surface(geometry.vertices, geometry.faces, geometry.face_normals,
                                 geometry.face_areas, n, rng)
    return pts, nrm
