"""What a camera of the env can see: the ground-truth points that some pose of the env's pose set
sees, the reachable surface.

A pose sees a ground-truth point when the point is inside its depth camera's frustum (it
projects into the image), in front of the camera and no farther than the TSDF's ``max_depth``
(fusion discards readings beyond it), and not occluded by the mesh: the ray from the camera's
centre to the point meets nothing before it (a ray cast on the target's Embree scene). No planner
on that pose set can cover a point no pose sees, so coverage is also reported as a share of the
reachable points (``coverage_reachable``), beside the share of all of them.

The pose set of a discrete env is every (azimuth, elevation level, distance level) its actions
reach: ``360 / azimuth_step_deg`` azimuths (from the start azimuth) x the elevation levels x the
distance levels, 72 by default. A continuous env's camera moves freely between the same bounds:
its reachable surface is estimated on the same grid.
"""
from __future__ import annotations

import numpy as np

from houses3k.render.camera import Camera
from scanrl.config import EnvConfig
from scanrl.poses import Pose

#: A point hidden by less than this (scene units) in front of it counts as seen: its own
#: triangle, met a hair early by rounding, does not hide it.
OCCLUSION_TOLERANCE = 0.5


def pose_set(cfg: EnvConfig) -> list[Pose]:
    """Every pose of ``cfg``'s discrete pose grid, azimuth-major: (azimuth, elevation, distance)
    in the order the actions number them (azimuths from ``start_azimuth_deg`` upwards)."""
    n_az = int(round(360.0 / cfg.azimuth_step_deg))
    if abs(n_az * cfg.azimuth_step_deg - 360.0) > 1e-6:
        raise ValueError(f"azimuth_step_deg {cfg.azimuth_step_deg} does not divide 360: the pose set is not a grid")
    return [Pose(float(np.mod(cfg.start_azimuth_deg + i * cfg.azimuth_step_deg, 360.0)), float(el), float(d))
            for i in range(n_az) for el in cfg.elevation_levels_deg for d in cfg.distance_levels]


def seen_from(target, pose: Pose, camera: Camera, max_depth: float,
              tolerance: float = OCCLUSION_TOLERANCE) -> np.ndarray:
    """(P,) bool: the target's ground-truth points that ``pose``'s camera sees (see the module
    doc)."""
    pts = np.asarray(target.gt_points, dtype=np.float64)
    c2w = pose.camera_to_world()
    eye = c2w[:3, 3]
    local = (pts - eye) @ c2w[:3, :3]          # OpenCV camera axes: x right, y down, z forward
    z = local[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = camera.fx * local[:, 0] / z + camera.cx
        v = camera.fy * local[:, 1] / z + camera.cy
    inside = (z > 0) & (z <= max_depth) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
    out = np.zeros(len(pts), dtype=bool)
    idx = np.flatnonzero(inside)
    if len(idx) == 0:
        return out
    # rays from the eye with the point at t = 1: a hit before 1 - tolerance / length hides it
    direction = pts[idx] - eye
    length = np.linalg.norm(direction, axis=1)
    rays = np.concatenate([np.broadcast_to(eye, direction.shape), direction], axis=1).astype(np.float32)
    t = target.scene.cast(rays)["t_hit"]
    out[idx] = t >= 1.0 - tolerance / length
    return out


def visibility_matrix(target, cfg: EnvConfig, poses: list[Pose] | None = None) -> np.ndarray:
    """(n_poses, P) bool: which of the target's ground-truth points each pose of ``poses`` (default:
    :func:`pose_set`) sees, with ``cfg``'s depth camera and fusion range."""
    poses = pose_set(cfg) if poses is None else poses
    camera = Camera().resized(cfg.depth_width, cfg.depth_height)
    return np.stack([seen_from(target, p, camera, cfg.tsdf.max_depth) for p in poses]) if poses else \
        np.zeros((0, len(target.gt_points)), dtype=bool)


def reachable_points(target, cfg: EnvConfig) -> np.ndarray:
    """(P,) bool: the ground-truth points at least one pose of the env's pose set sees."""
    return visibility_matrix(target, cfg).any(axis=0)
