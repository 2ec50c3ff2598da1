"""A plan as a drone flies it: waypoints in a local east-north-up frame, compass headings and
gimbal pitch, and, given the site's origin, geodetic coordinates and a mission a flight app imports.

The local frame (ENU, metres): the mesh turned z-up and into metres (its ``--up`` and
``--units``), with the centre of its footprint at the origin and its base at height 0; east is
the mesh's +x and north its +y (turn the mesh to face north before planning if they are not).

- ``heading_deg``: the compass heading of the view direction, 0 north, 90 east, clockwise;
- ``gimbal_pitch_deg``: the camera's tilt from the horizontal, negative down (-90 straight down).

With an origin (latitude and longitude in degrees, WGS84, of the footprint's centre, and the
altitude in metres of the base), each waypoint also gets its latitude, longitude and altitude, on
the tangent plane at the origin (WGS84's radii of curvature there): within a few centimetres over
the few hundred metres of a building's plan, and worse beyond. ``litchi.csv`` is then the mission
in Litchi's CSV layout: one waypoint a view, heading and gimbal pitch set, a photo at each,
altitudes above the base (taking off there).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_WGS84_A = 6378137.0
_WGS84_E2 = 6.69437999014e-3
#: Litchi's mission CSV columns, in order.
LITCHI_COLUMNS = (["latitude", "longitude", "altitude(m)", "heading(deg)", "curvesize(m)", "rotationdir",
                   "gimbalmode", "gimbalpitchangle"]
                  + [f"action{k}{i}" for i in range(1, 16) for k in ("type", "param")]
                  + ["altitudemode", "speed(m/s)", "poi_latitude", "poi_longitude", "poi_altitude(m)",
                     "poi_altitudemode", "photo_timeinterval", "photo_distinterval"])
_TAKE_PHOTO, _NO_ACTION, _GIMBAL_INTERPOLATE = 1, -1, 2


@dataclass(frozen=True)
class Origin:
    """The site's origin: the footprint centre's latitude and longitude (degrees, WGS84) and the
    base's altitude (metres)."""

    lat: float
    lon: float
    alt: float

    @classmethod
    def parse(cls, text: str) -> Origin:
        """``"LAT,LON,ALT"`` (degrees, degrees, metres); a ValueError says what is wrong."""
        parts = [p.strip() for p in str(text).split(",")]
        try:
            lat, lon, alt = (float(p) for p in parts)
        except ValueError:
            raise ValueError(f"--origin must be LAT,LON,ALT (degrees, degrees, metres), got {text!r}") from None
        if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)):
            raise ValueError(f"--origin {text!r}: latitude must be in (-90, 90) and longitude in [-180, 180]")
        return cls(lat, lon, alt)

    def geodetic(self, enu: np.ndarray) -> np.ndarray:
        """(N, 3) east, north, up metres -> (N, 3) latitude, longitude (degrees), altitude (m)."""
        enu = np.asarray(enu, dtype=np.float64).reshape(-1, 3)
        phi = math.radians(self.lat)
        s2 = math.sin(phi) ** 2
        r_n = _WGS84_A / math.sqrt(1.0 - _WGS84_E2 * s2)              # prime vertical
        r_m = r_n * (1.0 - _WGS84_E2) / (1.0 - _WGS84_E2 * s2)        # meridian
        lat = self.lat + np.degrees(enu[:, 1] / r_m)
        lon = self.lon + np.degrees(enu[:, 0] / (r_n * math.cos(phi)))
        return np.column_stack([lat, lon, self.alt + enu[:, 2]])


def heading_pitch(direction_enu: np.ndarray) -> tuple[float, float]:
    """A view direction (3,) in ENU -> (compass heading deg in [0, 360), gimbal pitch deg)."""
    d = np.asarray(direction_enu, dtype=np.float64)
    d = d / np.linalg.norm(d)
    heading = math.degrees(math.atan2(d[0], d[1])) % 360.0
    return heading, math.degrees(math.asin(max(-1.0, min(1.0, d[2]))))


def waypoints_enu(positions_enu: np.ndarray, directions_enu: np.ndarray,
                  origin: Origin | None = None) -> list[dict]:
    """One row a view: index, east_m, north_m, up_m, heading_deg, gimbal_pitch_deg,
    distance_flown_m, and with ``origin`` latitude, longitude, altitude_m."""
    pos = np.asarray(positions_enu, dtype=np.float64).reshape(-1, 3)
    geo = origin.geodetic(pos) if origin is not None else None
    rows, flown = [], 0.0
    for i, (p, d) in enumerate(zip(pos, directions_enu, strict=True)):
        if i:
            flown += float(np.linalg.norm(p - pos[i - 1]))
        heading, pitch = heading_pitch(d)
        row = {"index": i, "east_m": round(float(p[0]), 4), "north_m": round(float(p[1]), 4),
               "up_m": round(float(p[2]), 4), "heading_deg": round(heading, 3), "gimbal_pitch_deg": round(pitch, 3),
               "distance_flown_m": round(flown, 4)}
        if geo is not None:
            row.update({"latitude": round(float(geo[i, 0]), 9), "longitude": round(float(geo[i, 1]), 9),
                        "altitude_m": round(float(geo[i, 2]), 4)})
        rows.append(row)
    return rows


def write_waypoints(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_litchi(rows: list[dict], path: Path, speed_m_s: float = 3.0) -> None:
    """``rows`` of :func:`waypoints_enu` with an origin as a Litchi mission CSV."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(LITCHI_COLUMNS)
        for r in rows:
            actions = [_TAKE_PHOTO, 0] + [_NO_ACTION, 0] * 14
            w.writerow([r["latitude"], r["longitude"], r["up_m"], r["heading_deg"], 0, 0, _GIMBAL_INTERPOLATE,
                        r["gimbal_pitch_deg"], *actions, 0, speed_m_s, 0, 0, 0, 0, -1, -1])
