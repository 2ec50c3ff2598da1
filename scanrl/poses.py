"""Camera poses (azimuth, elevation, distance) and the actions that move them.

Angles in degrees, distance in scene units. Position: x = d cos(el) sin(az), y = d cos(el)
cos(az), z = d sin(el); the camera looks at the point ``aim_height`` up the vertical axis (the
origin, the ground under the target's centre, in the env; a planner of views may aim higher, at the
target's middle). Discrete actions (6): 0 +azimuth,
1 -azimuth, 2 +elevation, 3 -elevation, 4 +distance (back off), 5 -distance (move in);
azimuth wraps at 360, elevation and distance move between levels and clamp at the ends.
Continuous actions: (d_az, d_el, d_dist) within the configured range; elevation and distance
clamp to their ranges.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houses3k.render.camera import look_at, orbit_position

DISCRETE_ACTIONS = ("+azimuth", "-azimuth", "+elevation", "-elevation", "+distance", "-distance")


@dataclass(frozen=True)
class Pose:
    azimuth_deg: float
    elevation_deg: float
    distance: float
    #: the height (scene units) of the point on the vertical axis the camera looks at
    aim_height: float = 0.0

    def position(self) -> np.ndarray:
        """(3,) camera position (scene units)."""
        return self._cached("_position", lambda: orbit_position(self.azimuth_deg, self.elevation_deg,
                                                                 self.distance))

    def camera_to_world(self) -> np.ndarray:
        """(4, 4) camera-to-world matrix, looking at (0, 0, ``aim_height``)."""
        return self._cached("_matrix", lambda: look_at(self.position(), (0.0, 0.0, self.aim_height)))

    def _cached(self, name: str, make) -> np.ndarray:
        # computed once per pose, as a step asks for both several times (render, fuse, info);
        # a cache, not a field: eq and hash ignore it. Callers get copies to change freely.
        value = self.__dict__.get(name)
        if value is None:
            value = make()
            object.__setattr__(self, name, value)
        return value.copy()

    def as_array(self) -> np.ndarray:
        return np.array([self.azimuth_deg, self.elevation_deg, self.distance], dtype=np.float64)


def _level_index(levels: tuple[float, ...], value: float) -> int:
    return int(np.argmin(np.abs(np.asarray(levels) - value)))


def discrete_step(pose: Pose, action: int, azimuth_step: float, elevations: tuple[float, ...],
                  distances: tuple[float, ...]) -> Pose:
    """The pose after discrete ``action`` (see :data:`DISCRETE_ACTIONS`)."""
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) \
            or not 0 <= int(action) < len(DISCRETE_ACTIONS):
        raise ValueError(f"discrete action must be an integer 0..{len(DISCRETE_ACTIONS) - 1} "
                         f"({', '.join(DISCRETE_ACTIONS)}), got {action!r}")
    a = int(action)
    az, el, d = pose.azimuth_deg, pose.elevation_deg, pose.distance
    if a in (0, 1):
        az = float(np.mod(az + (azimuth_step if a == 0 else -azimuth_step), 360.0))
    elif a in (2, 3):
        i = _level_index(elevations, el) + (1 if a == 2 else -1)
        el = float(elevations[min(max(i, 0), len(elevations) - 1)])
    else:
        i = _level_index(distances, d) + (1 if a == 4 else -1)
        d = float(distances[min(max(i, 0), len(distances) - 1)])
    return Pose(az, el, d)


def continuous_step(pose: Pose, action: np.ndarray, action_range: tuple[float, float, float],
                    elevation_range: tuple[float, float], distance_range: tuple[float, float]) -> Pose:
    """The pose after a continuous ``action`` (d_az, d_el, d_dist)."""
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"continuous action must have 3 components (d_az, d_el, d_dist), got shape {np.shape(action)}")
    if not np.isfinite(a).all():
        raise ValueError(f"continuous action has NaN or infinite components: {a.tolist()}")
    lim = np.asarray(action_range, dtype=np.float64)
    if (np.abs(a) > lim * (1 + 1e-6)).any():
        raise ValueError(f"continuous action {a.tolist()} is out of range +-{lim.tolist()} (deg, deg, units)")
    az = float(np.mod(pose.azimuth_deg + a[0], 360.0))
    el = float(np.clip(pose.elevation_deg + a[1], *elevation_range))
    d = float(np.clip(pose.distance + a[2], *distance_range))
    return Pose(az, el, d)
