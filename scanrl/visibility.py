"""What a camera of the env can see: the ground-truth points that some pose of the env's pose set
can cover, the reachable surface.

A pose sees a ground-truth point when the point is inside its depth camera's frustum (it
projects into the image), in front of the camera and no farther than the TSDF's ``max_depth``
(fusion discards readings beyond it), and not occluded by the mesh: the ray from the camera's
centre to the point meets nothing before it (a ray cast on the target's Embree scene). The env's
coverage rule counts a point as covered when a surface voxel's centre lies within
``coverage_threshold`` of it, and a surface voxel's centre can sit off the surface it was fused
from by half a voxel's diagonal plus the surface band's depth (:func:`voxel_slack`). So a point is
reachable when some pose sees it or sees surface within the threshold plus that slack of it (a
point in the shadow of a sill, say): no fusion of the pose set's views, and so no planner on that
pose set, can cover any other. Coverage is also reported as a share of the reachable points
(``coverage_reachable``), beside the share of all of them.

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


def _in_view(pts: np.ndarray, pose: Pose, camera: Camera, max_depth: float) -> np.ndarray:
    """(P,) bool: points inside ``pose``'s frustum, in front and within ``max_depth``."""
    c2w = pose.camera_to_world()
    local = (pts - c2w[:3, 3]) @ c2w[:3, :3]          # OpenCV camera axes: x right, y down, z forward
    z = local[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = camera.fx * local[:, 0] / z + camera.cx
        v = camera.fy * local[:, 1] / z + camera.cy
    return (z > 0) & (z <= max_depth) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)


def visibility_matrix(target, cfg: EnvConfig, poses: list[Pose] | None = None,
                      tolerance: float = OCCLUSION_TOLERANCE, camera: Camera | None = None) -> np.ndarray:
    """(n_poses, P) bool: which of the target's ground-truth points each pose of ``poses``
    (default: :func:`pose_set`) sees in the strict sense of the module doc, with ``camera`` (default:
    ``cfg``'s depth camera) and ``cfg``'s fusion range. One ray cast for all poses."""
    poses = pose_set(cfg) if poses is None else poses
    pts = np.asarray(target.gt_points, dtype=np.float64)
    out = np.zeros((len(poses), len(pts)), dtype=bool)
    camera = camera or cfg.depth_camera()
    which, rays, reach = [], [], []
    for i, p in enumerate(poses):
        idx = np.flatnonzero(_in_view(pts, p, camera, cfg.tsdf.max_depth))
        eye = p.position()
        direction = pts[idx] - eye            # the point at t = 1
        which.append((np.full(len(idx), i), idx))
        rays.append(np.concatenate([np.broadcast_to(eye, direction.shape), direction], axis=1))
        reach.append(1.0 - tolerance / np.linalg.norm(direction, axis=1))
    if not rays or not sum(len(r) for r in rays):
        return out
    t = target.scene.cast(np.concatenate(rays).astype(np.float32))["t_hit"]
    rows, cols = (np.concatenate(x) for x in zip(*which, strict=True))
    out[rows, cols] = t >= np.concatenate(reach)
    return out


def view_hits(target, cfg: EnvConfig, poses: list[Pose] | None = None, camera: Camera | None = None) -> np.ndarray:
    """(M, 3) scene units: every point of the target's surface that a pixel of some pose's depth
    camera meets within ``max_depth``: the surface samples the env's fusion can receive."""
    poses = pose_set(cfg) if poses is None else poses
    camera = camera or cfg.depth_camera()
    mats = np.stack([p.camera_to_world() for p in poses])
    out = target.scene.render(mats, camera, outputs=("depth", "mask"), engine=cfg.renderer)
    ys, xs = np.mgrid[0:camera.height, 0:camera.width]
    rays_cam = np.stack([(xs + 0.5 - camera.cx) / camera.fx, (ys + 0.5 - camera.cy) / camera.fy,
                         np.ones_like(xs, dtype=np.float64)], axis=-1)
    hits = []
    for m, depth, mask in zip(mats, out["depth"], out["mask"], strict=True):
        keep = mask & (depth <= cfg.tsdf.max_depth)
        local = rays_cam[keep] * depth[keep][:, None]
        hits.append(local @ m[:3, :3].T + m[:3, 3])
    return np.concatenate(hits) if hits else np.zeros((0, 3))


def voxel_slack(cfg: EnvConfig) -> float:
    """How far (scene units) a TSDF surface voxel's centre can sit from the surface point it was
    fused from: half the voxel's diagonal, plus the depth of the surface band (``surface_band``
    of the truncation distance)."""
    t = cfg.tsdf
    return float(t.voxel * (np.sqrt(3.0) / 2.0 + t.surface_band * t.truncation_voxels))


def reachable_points(target, cfg: EnvConfig, camera: Camera | None = None) -> np.ndarray:
    """(P,) bool: the ground-truth points some pose of the env's pose set can cover: seen by it
    (:func:`visibility_matrix`), or within the env's ``coverage_threshold`` plus the
    :func:`voxel_slack` of a surface point a pixel of its views meets (:func:`view_hits`)."""
    from scipy.spatial import cKDTree

    seen = visibility_matrix(target, cfg, camera=camera).any(axis=0)
    hits = view_hits(target, cfg, camera=camera)
    if len(hits):
        # one sample per tenth of a unit is as good as all of them at a threshold of units
        hits = np.unique(np.round(hits * 10.0), axis=0) / 10.0
        reach = cfg.coverage_threshold + voxel_slack(cfg)
        dist, _ = cKDTree(hits).query(target.gt_points, k=1, distance_upper_bound=reach)
        seen |= np.isfinite(dist)
    return seen
