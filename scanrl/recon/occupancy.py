"""A probabilistic occupancy grid (log-odds, updated by casting each depth ray) and
volumetric information gain of candidate views, after Isler et al. (2016): the
"unobserved voxel" gain counts never-observed cells a view's rays would traverse before they
hit a cell believed occupied."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

L_FREE, L_OCC, L_MIN, L_MAX = -0.4, 0.85, -2.0, 3.5


@njit(cache=True, nogil=True, inline="always")
def _voxel(x, y, z, lo, voxel, n):
    """Flat index of the cell containing (x, y, z), or -1 outside the grid."""
    ix = int(math.floor((x - lo) / voxel))
    iy = int(math.floor((y - lo) / voxel))
    iz = int(math.floor((z - lo) / voxel))
    if 0 <= ix < n and 0 <= iy < n and 0 <= iz < n:
        return (ix * n + iy) * n + iz
    return -1


@njit(cache=True, nogil=True, inline="always")
def _pixel_ray(pose, r, c, fx, fy, cx, cy):
    """Unit world direction of pixel (r, c)'s ray, and its length per unit of planar depth."""
    dx = (c + 0.5 - cx) / fx
    dy = (r + 0.5 - cy) / fy
    L = math.sqrt(dx * dx + dy * dy + 1.0)
    return ((pose[0, 0] * dx + pose[0, 1] * dy + pose[0, 2]) / L,
            (pose[1, 0] * dx + pose[1, 1] * dy + pose[1, 2]) / L,
            (pose[2, 0] * dx + pose[2, 1] * dy + pose[2, 2]) / L, L)


@njit(cache=True, nogil=True)
def _update(logodds, seen, depth, pose, fx, fy, cx, cy, lo, voxel, n, max_depth, stride):
    H, W = depth.shape
    ox, oy, oz = pose[0, 3], pose[1, 3], pose[2, 3]
    for r in range(0, H, stride):
        for c in range(0, W, stride):
            wx, wy, wz, L = _pixel_ray(pose, r, c, fx, fy, cx, cy)
            z = depth[r, c]
            hit = z > 0.0 and z < np.inf and z * L <= max_depth
            rng = z * L if hit else max_depth
            t = 0.0
            while t < rng - voxel:
                f = _voxel(ox + t * wx, oy + t * wy, oz + t * wz, lo, voxel, n)
                if f >= 0:
                    logodds[f] = max(L_MIN, logodds[f] + L_FREE)
                    seen[f] = 1
                t += voxel * 0.5
            if hit:
                f = _voxel(ox + rng * wx, oy + rng * wy, oz + rng * wz, lo, voxel, n)
                if f >= 0:
                    logodds[f] = min(L_MAX, logodds[f] + L_OCC)
                    seen[f] = 1


@njit(cache=True, nogil=True)
def _gain(logodds, seen, pose, fx, fy, cx, cy, W, H, lo, voxel, n, max_depth, bound):
    ox, oy, oz = pose[0, 3], pose[1, 3], pose[2, 3]
    total = 0
    for r in range(H):
        for c in range(W):
            wx, wy, wz, _ = _pixel_ray(pose, r, c, fx, fy, cx, cy)
            t = 0.0
            last = -1
            while t < max_depth:
                x, y, z = ox + t * wx, oy + t * wy, oz + t * wz
                t += voxel * 0.5
                f = _voxel(x, y, z, lo, voxel, n)
                if f < 0 or f == last:
                    continue
                last = f
                if logodds[f] > 0.8:   # believed occupied: the ray stops
                    break
                # only unknown space where the target can be: its bounding sphere above ground
                if seen[f] == 0 and z >= 0.0 and x * x + y * y + z * z <= bound * bound:
                    total += 1
    return total


class OccupancyGrid:
    """Log-odds occupancy over ``[lo, hi]^3`` at ``voxel`` units (coarser than the TSDF)."""

    def __init__(self, lo: float = -100.0, hi: float = 100.0, voxel: float = 2.0, max_depth: float = 100.0):
        self.lo, self.voxel, self.max_depth = float(lo), float(voxel), float(max_depth)
        self.n = int(round((hi - lo) / voxel))
        self.logodds = np.zeros(self.n ** 3, dtype=np.float32)
        self.seen = np.zeros(self.n ** 3, dtype=np.uint8)
        # the ground under the target is known solid: no view can see below it
        z = self.lo + (np.arange(self.n) + 0.5) * self.voxel
        below = (z < 0).reshape(1, 1, -1) & np.ones((self.n, self.n, 1), dtype=bool)
        self.logodds[below.reshape(-1)] = L_MAX
        self.seen[below.reshape(-1)] = 1

    def update(self, depth: np.ndarray, pose: np.ndarray, fx, fy, cx, cy, stride: int = 2) -> None:
        _update(self.logodds, self.seen, np.ascontiguousarray(depth, dtype=np.float32),
                np.ascontiguousarray(pose, dtype=np.float64), float(fx), float(fy), float(cx), float(cy),
                self.lo, self.voxel, self.n, self.max_depth, stride)

    def unobserved_gain(self, pose: np.ndarray, camera, rays: tuple[int, int] = (32, 24),
                        bound: float = 75.0) -> int:
        """Never-observed cells within ``bound`` units of the origin (and above ground) that the
        rays of a coarse ``rays`` image from ``pose`` would cross before an occupied cell."""
        c = camera.resized(*rays)
        return int(_gain(self.logodds, self.seen, np.ascontiguousarray(pose, dtype=np.float64),
                         c.fx, c.fy, c.cx, c.cy, rays[0], rays[1], self.lo, self.voxel, self.n, self.max_depth,
                         float(bound)))
