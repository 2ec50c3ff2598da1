"""What a frame of the observation is: the env's sensors (``EnvConfig.sensor``).

The observation is always ``(frame_stack, image_size, image_size)`` uint8, newest frame first, so
every network, vector env and exported policy takes any sensor; a policy's card names the sensor it
was trained with (its env), and a policy of one sensor is another class than one of another.

- ``gray`` (the paper's, the default): the rendered view in grayscale, box-filtered to the
  observation size.
- ``depth``: the rendered depth (the target and the ground), near bright and far dark over the
  camera's depth range (:func:`depth_range`), nothing (0) where the ray meets nothing. It needs no
  texture: a plain mesh looks as a painted one does.
- ``gray+seen`` and ``depth+seen``: those frames, with the oldest frame's place taken by the
  *seen map* (:class:`SeenMap`), the fusion state the env already has: every ground-truth point of
  the target drawn at its direction from the target's middle (columns: azimuth, turned so the
  camera's own azimuth is the middle column; rows: elevation, +90 degrees at the top), 255 where no
  point there is covered yet, 96 where all are, the share between, 0 where the target has none; the camera's
  elevation marked (160) in the middle column; in cells of :data:`SEEN_CELL_PX` pixels. GenNBV's
  occupancy grid, in the image's shape.
"""
from __future__ import annotations

import numpy as np
from PIL import Image

#: The sensors an env takes.
SENSORS = ("gray", "depth", "gray+seen", "depth+seen")
#: Seen-map values: a direction none of whose points is covered, one whose points all are, the
#: camera's elevation mark.
UNSEEN, SEEN, CAMERA = 255, 96, 160
#: The seen map's cells, in pixels a side: coarse enough that a target's ground truth fills its
#: directions without holes between the points.
SEEN_CELL_PX = 4


def check_sensor(name: str) -> None:
    """A ValueError naming the sensors if ``name`` is not one."""
    if name not in SENSORS:
        raise ValueError(f"sensor must be one of {', '.join(SENSORS)}, got {name!r}")


def has_seen_map(name: str) -> bool:
    return name.endswith("+seen")


def image_kind(name: str) -> str:
    """``gray`` or ``depth``: what the sensor's image frames are."""
    return name.split("+", 1)[0]


def depth_range(cfg) -> tuple[float, float]:
    """(near, far) scene units: the depths a target can be seen at from the env's camera
    distances (the target fits a sphere of ``scene_radius``)."""
    nearest = min(min(cfg.distance_levels), cfg.min_distance)
    farthest = max(max(cfg.distance_levels), cfg.max_distance)
    return max(nearest - cfg.scene_radius, 1e-3), farthest + cfg.scene_radius


def gray_frame(gray: np.ndarray, size: int) -> np.ndarray:
    """(H, W) uint8 grayscale -> (size, size) uint8, box-filtered (the paper's frame)."""
    return np.asarray(Image.fromarray(gray).resize((size, size), Image.BOX))


def depth_frame(depth: np.ndarray, size: int, near: float, far: float) -> np.ndarray:
    """(H, W) planar depth (scene units, inf where nothing) -> (size, size) uint8: 255 at ``near``,
    0 at ``far`` and beyond and where nothing is hit, box-filtered."""
    d = np.asarray(depth, dtype=np.float32)
    v = np.where(np.isfinite(d), (far - np.clip(d, near, far)) / (far - near), 0.0).astype(np.float32)
    small = np.asarray(Image.fromarray(v, mode="F").resize((size, size), Image.BOX))
    return np.clip(np.rint(small * 255.0), 0, 255).astype(np.uint8)


class SeenMap:
    """The seen map of one target (see the module doc): its ground-truth points' directions from
    the target's middle, binned once; :meth:`draw` per step."""

    def __init__(self, gt_points: np.ndarray, middle_height: float, size: int):
        """``gt_points`` (P, 3) scene units, drawn by their direction from (0, 0, ``middle_height``)."""
        rel = np.asarray(gt_points, dtype=np.float64) - np.array([0.0, 0.0, middle_height])
        horiz = np.hypot(rel[:, 0], rel[:, 1])
        #: (P,) azimuth (degrees, the poses' convention: 0 on +y, 90 on +x) and elevation (degrees)
        self.azimuth = np.degrees(np.arctan2(rel[:, 0], rel[:, 1])) % 360.0
        self.size = size
        self.cells = max(1, size // SEEN_CELL_PX)
        self.row = np.clip(((90.0 - np.degrees(np.arctan2(rel[:, 2], horiz))) / 180.0 * self.cells).astype(np.int64),
                           0, self.cells - 1)

    def draw(self, covered: np.ndarray, camera_azimuth_deg: float, camera_elevation_deg: float) -> np.ndarray:
        """(size, size) uint8: the map with ``covered`` ((P,) bool) points, turned to the camera."""
        s, n = self.size, self.cells
        col = (((self.azimuth - camera_azimuth_deg + 180.0) % 360.0) / 360.0 * n).astype(np.int64) % n
        cell = self.row * n + col
        seen = np.bincount(cell[covered], minlength=n * n)
        anything = np.bincount(cell, minlength=n * n)
        share = seen / np.maximum(anything, 1)
        coarse = np.where(anything > 0, np.rint(UNSEEN - (UNSEEN - SEEN) * share), 0).astype(np.uint8).reshape(n, n)
        # each cell drawn as a square of pixels; a size that is not a multiple leaves a dark margin
        img = np.zeros((s, s), dtype=np.uint8)
        k = s // n
        img[:n * k, :n * k] = np.kron(coarse, np.ones((k, k), dtype=np.uint8))
        r = int(np.clip((90.0 - camera_elevation_deg) / 180.0 * s, 0, s - 1))
        img[max(r - 1, 0):r + 2, s // 2] = CAMERA
        return img

