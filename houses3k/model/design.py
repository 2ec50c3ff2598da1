"""The design types: volumes with their roofs, openings, porches, chimneys, balconies, dormers and
the whole house design. Metres, z up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from houses3k.mesh.solids import Face, axis_face, polygon, polygon_faces


@dataclass
class RoofSpec:
    style: str
    shape: str
    pitch_deg: float
    fascia_m: float
    thickness_m: float
    overhang_m: float
    ridge_axis: str = "x"          # "x" or "y": the direction the ridge runs
    parapet_m: float = 0.0
    lower_pitch_deg: float = 0.0   # mansard / gambrel lower slope
    lower_height_m: float = 0.0
    high_side: int = 1             # shed roofs: +1 high on the + side across the ridge


@dataclass
class Volume:
    """A prismatic block of the house with its own roof: rectangular, or a polygonal tower."""

    name: str
    kind: str                       # main | wing | garage | tower
    x0: float
    x1: float
    y0: float
    y1: float
    floor_z: float                  # floor level of the lowest storey (m above ground)
    storeys: int
    storey_h: float
    roof: RoofSpec
    tower_sides: int = 0            # > 0 for towers: a regular polygon inscribed in the rect

    @property
    def top_z(self) -> float:
        return self.floor_z + self.storeys * self.storey_h

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    def tower_polygon(self) -> np.ndarray:
        cx, cy = self.centre
        r = (self.x1 - self.x0) / 2
        return polygon(cx, cy, r, self.tower_sides, phase=math.pi / self.tower_sides)

    def faces(self) -> dict[str, Face]:
        if self.tower_sides:
            return {f"facet{i}": f for i, f in
                    enumerate(polygon_faces(self.tower_polygon(), 0.0, self.top_z))}
        return {s: axis_face(s, self.x0, self.x1, self.y0, self.y1, 0.0, self.top_z)
                for s in ("front", "back", "left", "right")}


@dataclass
class Opening:
    """A window or door on a wall face: centred at ``u`` along the face, bottom at ``z0``."""

    kind: str                      # window | door | garage | bay
    style: str
    host: str                      # name of the volume whose face carries it
    face: Face
    u: float
    z0: float
    width: float
    height: float
    params: dict[str, Any]


@dataclass
class Porch:
    layout: str
    roof: str
    x0: float
    x1: float
    y0: float                      # wall line the porch stands on (front face of main)
    depth: float
    deck_z: float
    roof_z: float                  # underside of the porch roof at the wall
    railing: bool
    column_style: str
    column: dict[str, Any]
    wrap_side: str = ""            # wraparound: "right" or "left"
    wrap_x: float = 0.0            # wall line of the wrapped side
    wrap_y0: float = 0.0
    wrap_y1: float = 0.0
    door_u: float = 0.0            # x of the door, for the gap in the railing and the steps


@dataclass
class Chimney:
    style: str
    cx: float
    cy: float
    width: float
    depth: float
    z0: float
    z1: float
    cap_m: float
    round: bool


@dataclass
class Balcony:
    style: str
    face: Face
    u: float
    width: float
    depth: float
    floor_z: float
    slab_m: float
    railing_height_m: float
    balusters: bool


@dataclass
class Jetty:
    """The upper storeys of a volume stood out past the wall below over [x0, x1] of its front
    (``side`` +1, the wall line ``y`` its y1) or back (-1, its y0): from ``z`` (the first upper
    floor) up under the eave, ``projection`` out from ``y`` along ``side`` * y, on a beam
    ``beam_m`` deep. ``top_wall`` and ``top_front``: heights of the jetty's top at the wall line
    and at its face, just inside the roof shell. Metres."""

    x0: float
    x1: float
    y: float
    projection: float
    z: float
    top_wall: float
    top_front: float
    beam_m: float
    material: str
    side: float = 1.0
    #: how far (m) the eave reaches out from the wall line over the jetty's run, where that is
    #: beyond the roof's own overhang; and the volume whose roof it extends
    eave_m: float = 0.0
    volume: Volume | None = None

    @property
    def face_y(self) -> float:
        """y of the jetty's face (m)."""
        return self.y + self.side * self.projection


@dataclass
class Loggia:
    """A recess [x0, x1] x [y - depth, y] cut into the front wall at y between ``floor_z`` and
    ``ceiling_z``, with a railing (``balusters``) or a solid parapet across its mouth."""

    style: str
    x0: float
    x1: float
    y: float
    depth: float
    floor_z: float
    ceiling_z: float
    balusters: bool
    railing_height_m: float


@dataclass
class Carport:
    """A roof on posts against the side wall at ``x`` (``side`` +1: the right wall, -1: the
    left), ``width`` out from it and over [y0, y1] along it, its underside at ``height``."""

    style: str
    side: int
    x: float
    y0: float
    y1: float
    width: float
    height: float
    roof_m: float
    post_m: float
    back_wall: bool


@dataclass
class Dormer:
    style: str
    roof: str
    cx: float
    front_y: float
    back_y: float
    width: float
    z0: float
    wall_top: float
    pitch_deg: float
    window: Opening | None = None


@dataclass
class HouseDesign:
    """Everything needed to build one geometry, plus the style choices for ``meta.json``."""

    batch: int
    number: int
    seed: int
    style: dict[str, Any]
    volumes: list[Volume]
    openings: list[Opening] = field(default_factory=list)
    porch: Porch | None = None
    chimneys: list[Chimney] = field(default_factory=list)
    balconies: list[Balcony] = field(default_factory=list)
    dormers: list[Dormer] = field(default_factory=list)
    jetties: list[Jetty] = field(default_factory=list)
    loggias: list[Loggia] = field(default_factory=list)
    carports: list[Carport] = field(default_factory=list)
    walls: dict[str, Any] = field(default_factory=dict)
    trims: dict[str, Any] = field(default_factory=dict)
    plinth_h: float = 0.4

    def summary(self) -> dict[str, Any]:
        """Style choices and counts, JSON-ready."""
        return {
            **self.style,
            "volumes": [{"name": v.name, "kind": v.kind, "storeys": v.storeys,
                         "roof": v.roof.style, "size_m": [round(v.x1 - v.x0, 3), round(v.y1 - v.y0, 3)]}
                        for v in self.volumes],
            "windows": sum(o.kind in ("window", "bay") for o in self.openings),
            "doors": sum(o.kind in ("door", "garage") for o in self.openings),
            "dormers": len(self.dormers), "chimneys": len(self.chimneys),
            "balconies": len(self.balconies),
            "porch": self.porch.layout if self.porch else "none",
            "jetties": len(self.jetties), "loggias": len(self.loggias), "carports": len(self.carports),
        }
