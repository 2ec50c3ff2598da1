"""The in-memory house: the welded canonical :class:`Geometry` of a geometry, and the textured
:class:`House` of one set.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import trimesh
from PIL import Image

from houses3k.mesh.watertight import euler_genus, signed_volumes6
from houses3k.model.design import HouseDesign
from houses3k.model.ids import HouseId


@dataclass
class Geometry:
    """The welded, canonical mesh of one geometry.

    ``vertices`` (V, 3) float64 metres, z up, ground at z = 0, footprint centred on the origin;
    ``faces`` (F, 3) int64 counter-clockwise seen from outside; ``face_material`` (F,) index into
    :data:`MATERIALS`; ``face_part`` (F,) the part each triangle comes from, numbered in
    canonical order (parts are manifold3d original ids, renumbered).
    """

    key: str
    design: HouseDesign
    vertices: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    face_part: np.ndarray
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) m subtracted from design coordinates to recentre the footprint on the origin."""

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals."""
        tri = self.vertices[self.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

    @cached_property
    def face_areas(self) -> np.ndarray:
        tri = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)

    @cached_property
    def area_m2(self) -> float:
        """Surface area (m^2)."""
        return float(self.face_areas.sum())

    @cached_property
    def volume_m3(self) -> float:
        """Enclosed volume (m^3)."""
        return float(signed_volumes6(self.vertices, self.faces).sum() / 6.0)

    @cached_property
    def genus(self) -> int:
        """Genus of the one closed shell (from its Euler characteristic)."""
        return euler_genus(self.vertices, self.faces)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner in metres."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])


@dataclass
class House:
    """One textured house in memory.

    ``geometry`` is shared with the other sets; ``uv`` (F, 3, 2) per-corner texture coordinates
    into ``texture`` (H, W, 3) uint8 sRGB, the house's atlas; ``face_chart`` (F,) the atlas chart
    of each triangle; ``paints`` names the paint of each
    material; ``meta`` the JSON-ready description written to ``meta.json``.
    """

    id: HouseId
    geometry: Geometry
    uv: np.ndarray
    texture: np.ndarray
    face_chart: np.ndarray
    paints: dict[str, str]
    meta: dict[str, Any] = field(default_factory=dict)

    def to_trimesh(self):
        """A textured ``trimesh.Trimesh`` (vertices split along UV seams)."""
        g = self.geometry
        corners = g.faces.reshape(-1)
        verts = g.vertices[corners]
        faces = np.arange(len(corners)).reshape(-1, 3)
        visual = trimesh.visual.TextureVisuals(uv=self.uv.reshape(-1, 2),
                                               image=Image.fromarray(self.texture))
        return trimesh.Trimesh(verts, faces, visual=visual, process=False)
