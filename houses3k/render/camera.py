"""The pinhole camera, look-at matrices and orbit poses (azimuth, elevation, distance).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in pixels. Default: the paper's 640x480, fx = fy = 320 (90 degree
    horizontal field of view), principal point at the image centre."""

    width: int = 640
    height: int = 480
    fx: float = 320.0
    fy: float = 320.0
    cx: float = 320.0
    cy: float = 240.0

    def resized(self, width: int, height: int) -> "Camera":
        """The same field of view at another resolution."""
        sx, sy = width / self.width, height / self.height
        return replace(self, width=width, height=height, fx=self.fx * sx, fy=self.fy * sy,
                       cx=self.cx * sx, cy=self.cy * sy)


def look_at(eye, target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) camera-to-world matrix of a camera at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = _cross3(z, up)
    if np.linalg.norm(x) < 1e-9:   # looking straight up or down
        x = _cross3(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = _cross3(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of two 3-vectors, term for term, without its general-case overhead (a tenth of
    an env step's Python time)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def orbit_position(azimuth_deg, elevation_deg, distance, target=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Camera position on the Scan-RL orbit: x = d cos(el) sin(az), y = d cos(el) cos(az),
    z = d sin(el), around ``target``; angles in degrees, distance in scene units."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    off = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)
    return np.asarray(target, dtype=np.float64) + np.asarray(distance, dtype=np.float64)[..., None] * off


def orbit_pose(azimuth_deg: float, elevation_deg: float, distance: float,
               target=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) camera-to-world pose on the orbit, looking at ``target``."""
    return look_at(orbit_position(azimuth_deg, elevation_deg, distance, target), target)


def framing_distance(radius: float, camera: Camera = Camera(), margin: float = 1.15) -> float:
    """Distance at which a sphere of ``radius`` fills the camera's narrower field of view."""
    half = math.atan(min(camera.width / (2 * camera.fx), camera.height / (2 * camera.fy)))
    return margin * radius / math.sin(half)
