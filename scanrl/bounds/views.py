"""What each pose's view covers, and how the poses connect: the coverage model and the graph the
ceiling's searches walk.

A view's mask is the set of ground-truth points that the env's own coverage rule counts as
covered when that view alone is fused into an empty TSDF. A sequence's coverage is estimated as the
union of its views' masks (fusing several views also joins or erases surface voxels: the replay
in the env is the truth, and :mod:`scanrl.bounds.exact` measures and bounds the difference).
"""
from __future__ import annotations

import numpy as np

from scanrl.poses import Pose, discrete_step


def pose_key(p: Pose) -> tuple:
    """A pose as a hashable key, rounded so that one pose reached two ways is one key."""
    return tuple(np.round(p.as_array(), 6))


class ViewMasks:
    """Pose -> the ground-truth points its view alone covers (bool (P,)), each pose's view rendered
    and fused once and kept (call it with a :class:`Pose`). ``env`` must be reset (its grid tracks
    the target); the grid is left holding the last fusion: reset the env before stepping it."""

    def __init__(self, env):
        self.env = env
        self._views: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _view(self, p: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = pose_key(p)
        got = self._views.get(key)
        if got is None:
            env, cam = self.env, self.env.depth_camera
            env.grid.reset()
            depth, m = env.fusable_depth(p)
            env.grid.integrate(depth, m, cam.fx, cam.fy, cam.cx, cam.cy)
            got = self._views[key] = (depth, m, env.grid.covered_points().copy())
        return got

    def __call__(self, p: Pose) -> np.ndarray:
        return self._view(p)[2]

    def fused_coverage(self, poses: list[Pose]) -> float:
        """The env's coverage after fusing ``poses``' views in order into an empty grid: what a
        replay of the sequence that visits them gives, without rendering again."""
        env, cam = self.env, self.env.depth_camera
        views = [self._view(p) for p in poses]
        env.grid.reset()
        for depth, m, _ in views:
            env.grid.integrate(depth, m, cam.fx, cam.fy, cam.cx, cam.cy)
        return env.grid.tracked_coverage


def view_masks(env) -> ViewMasks:
    """The :class:`ViewMasks` of ``env``."""
    return ViewMasks(env)


class PoseGraph:
    """The discrete env's poses as a graph: ``poses`` (n,), ``next[i, a]`` the pose action ``a``
    moves pose ``i`` to (-1 where the action leaves the camera where it is: an end of the
    elevation or distance levels), ``start`` the start pose's index and ``hops[i, j]`` the fewest
    actions from ``i`` to ``j``."""

    def __init__(self, cfg):
        from scanrl.visibility import pose_set

        self.poses = pose_set(cfg)
        index = {pose_key(p): i for i, p in enumerate(self.poses)}
        n = len(self.poses)
        self.next = np.full((n, 6), -1, dtype=np.int64)
        for i, p in enumerate(self.poses):
            for a in range(6):
                j = index[pose_key(discrete_step(p, a, cfg.azimuth_step_deg, cfg.elevation_levels_deg,
                                                 cfg.distance_levels))]
                if j != i:
                    self.next[i, a] = j
        start = Pose(cfg.start_azimuth_deg, cfg.start_elevation_deg, cfg.start_pose_distance())
        if pose_key(start) not in index:
            raise ValueError(f"the start pose {start} is not on the env's pose grid: set start_elevation_deg to one "
                             "of elevation_levels_deg")
        self.start = index[pose_key(start)]
        self.hops = self._hops()

    def _hops(self) -> np.ndarray:
        n = len(self.poses)
        hops = np.full((n, n), n + 1, dtype=np.int64)
        for s in range(n):   # breadth first from each pose: 72 x 6 edges
            hops[s, s], frontier, d = 0, [s], 0
            while frontier:
                d += 1
                nxt = []
                for i in frontier:
                    for j in self.next[i]:
                        if j >= 0 and hops[s, j] > d:
                            hops[s, j] = d
                            nxt.append(j)
                frontier = nxt
        return hops
