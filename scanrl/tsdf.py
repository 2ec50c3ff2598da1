"""TSDF fusion (Curless and Levoy) of depth images into a dense voxel grid.

Fusion is sparse: each depth pixel's ray is sampled at voxel spacing within the truncation band
around its surface point, and only those voxels are updated. Their signed distances are the
projective distances along the camera's z axis (depth minus the voxel's depth), clipped to the
truncation and normalised to [-1, 1]. Within one frame, all samples that land in a voxel are
averaged before the running weighted average is updated. So fusing frames one at a time
(:meth:`TSDF.integrate`) gives the same grid as re-fusing every frame from scratch at every step
(:func:`refuse_all`, the paper's way, kept as the reference for tests and ``perf/``).

Units are scene units (the paper's: 1 unit = 1 cm); the grid spans ``[lo, hi]^3``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit


@dataclass
class TSDFConfig:
    """Reconstruction settings (defaults: the paper's)."""

    voxel: float = field(default=1.0, metadata={"help": "voxel size (scene units)"})
    lo: float = field(default=-100.0, metadata={"help": "grid lower bound on every axis (units)"})
    hi: float = field(default=100.0, metadata={"help": "grid upper bound on every axis (units)"})
    truncation_voxels: float = field(default=5.0, metadata={"help": "truncation distance in voxels"})
    max_depth: float = field(default=100.0, metadata={"help": "depth readings farther than this are discarded (units)"})
    surface_band: float = field(default=0.2, metadata={"help": "|tsdf| below this (normalised) with weight > 0 is surface"})

    @property
    def dims(self) -> int:
        return int(round((self.hi - self.lo) / self.voxel))


class TSDF:
    """A dense TSDF grid: ``tsdf`` (n^3,) float32 in [-1, 1] and ``weight`` (n^3,) float32,
    flattened in (x, y, z) C order; voxel centres at ``lo + (i + 0.5) * voxel``.

    Both are views of one (n^3, 2) array, so a voxel's value and weight share a cache line:
    fusion touches voxels at random, and each miss then fetches both.
    """

    def __init__(self, cfg: TSDFConfig = TSDFConfig()):
        self.cfg = cfg
        n = cfg.dims
        self.n = n
        self._state = np.empty((n ** 3, 2), dtype=np.float32)
        self._state[:, 0] = 1.0
        self._state[:, 1] = 0.0
        self.tsdf = self._state[:, 0]
        self.weight = self._state[:, 1]
        # per-frame scratch, interleaved for the same reason: the sum and the count of the
        # samples falling in each voxel
        self._scratch = np.zeros((n ** 3, 2), dtype=np.float32)
        self._touched = np.empty(0, dtype=np.int64)
        self._old_t = np.empty(0, dtype=np.float32)
        self._old_w = np.empty(0, dtype=np.float32)
        self._undo_n = 0
        # coverage tracking (see track()): voxel -> row of the probe table, per-point counts
        self._slot = np.full(0, -1, dtype=np.int32)
        self._offsets = np.zeros(1, dtype=np.int64)
        self._owners = np.zeros(0, dtype=np.int64)
        self._counts = np.zeros(0, dtype=np.int32)
        self._covered = np.zeros(1, dtype=np.int64)
        self._tracked: np.ndarray | None = None

    def reset(self) -> None:
        self._state[:, 0] = 1.0
        self._state[:, 1] = 0.0
        self._counts[:] = 0
        self._covered[0] = 0

    def track(self, probe) -> None:
        """Keep coverage of ``probe`` (a :class:`scanrl.coverage.CoverageProbe`) up to date
        while fusing: each changed voxel adjusts the surface-voxel count of the ground-truth
        points within its reach, so coverage costs what fusion touched, not the whole grid.
        Call on an empty grid (after :meth:`reset`)."""
        if self._slot.size != self.n ** 3:
            self._slot = np.full(self.n ** 3, -1, dtype=np.int32)
        if self._tracked is not None:
            self._slot[self._tracked] = -1
        vox, offsets, owners = probe.voxel_table()
        self._slot[vox] = np.arange(len(vox), dtype=np.int32)
        self._tracked = vox
        self._offsets, self._owners = offsets, owners
        self._counts = np.zeros(probe.n_points, dtype=np.int32)
        self._covered = np.zeros(1, dtype=np.int64)
        self._n_points = probe.n_points

    @property
    def tracked_coverage(self) -> float:
        """Coverage of the tracked probe, in [0, 1] (see :meth:`track`)."""
        return float(self._covered[0]) / max(1, self._counts.size)

    def integrate(self, depth: np.ndarray, pose: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> int:
        """Fuse one depth image (weight 1 per observed voxel); returns how many voxels changed.

        ``depth`` (H, W) planar depth (``inf`` or 0 = no reading), ``pose`` (4, 4)
        camera-to-world in OpenCV axes (x right, y down, z forward).
        """
        cfg = self.cfg
        depth = np.ascontiguousarray(depth, dtype=np.float32)
        K = int(np.ceil(cfg.truncation_voxels))
        cap = depth.size * (2 * K + 1)
        if self._touched.size < cap:
            self._touched = np.empty(cap, dtype=np.int64)
            self._old_t = np.empty(cap, dtype=np.float32)
            self._old_w = np.empty(cap, dtype=np.float32)
        n = int(_fuse(depth, np.ascontiguousarray(pose, dtype=np.float64), float(fx), float(fy),
                      float(cx), float(cy), float(cfg.lo), float(cfg.voxel), self.n,
                      float(cfg.truncation_voxels * cfg.voxel), float(cfg.max_depth), K,
                      self._state, self._scratch, self._touched, self._old_t, self._old_w,
                      self._slot, self._offsets, self._owners, self._counts, self._covered,
                      float(cfg.surface_band)))
        self._undo_n = n
        return n

    def undo(self) -> None:
        """Revert the last :meth:`integrate`, tracked coverage included (for look-ahead)."""
        _undo(self._undo_n, self._touched, self._old_t, self._old_w, self._state, self._slot,
              self._offsets, self._owners, self._counts, self._covered, float(self.cfg.surface_band))
        self._undo_n = 0

    def surface_mask(self) -> np.ndarray:
        """(n^3,) bool: voxels with weight > 0 and |tsdf| below the surface band."""
        return (self.weight > 0) & (np.abs(self.tsdf) < self.cfg.surface_band)

    def surface_points(self) -> np.ndarray:
        """(M, 3) centres of the surface voxels (scene units): the reconstruction's point cloud."""
        idx = np.nonzero(self.surface_mask())[0]
        n = self.n
        ijk = np.stack([idx // (n * n), (idx // n) % n, idx % n], axis=1)
        return self.cfg.lo + (ijk + 0.5) * self.cfg.voxel


@njit(cache=True, nogil=True)
def _fuse(depth, pose, fx, fy, cx, cy, lo, voxel, n, trunc, max_depth, K, state, scratch, touched,
          old_t, old_w, slot, offsets, owners, counts, covered, band):
    H, W = depth.shape
    ox, oy, oz = pose[0, 3], pose[1, 3], pose[2, 3]
    nt = 0
    for r in range(H):
        for c in range(W):
            z = depth[r, c]
            if not (z > 0.0 and z < np.inf):
                continue
            dx = (c + 0.5 - cx) / fx
            dy = (r + 0.5 - cy) / fy
            L = math.sqrt(dx * dx + dy * dy + 1.0)
            if z * L > max_depth:   # the sensor range bounds the distance from the camera
                continue
            wx = pose[0, 0] * dx + pose[0, 1] * dy + pose[0, 2]
            wy = pose[1, 0] * dx + pose[1, 1] * dy + pose[1, 2]
            wz = pose[2, 0] * dx + pose[2, 1] * dy + pose[2, 2]
            step = voxel / L
            for k in range(-K, K + 1):
                zs = z + k * step
                if zs <= 0.0:
                    continue
                ix = int(math.floor((ox + zs * wx - lo) / voxel))
                iy = int(math.floor((oy + zs * wy - lo) / voxel))
                iz = int(math.floor((oz + zs * wz - lo) / voxel))
                if ix < 0 or iy < 0 or iz < 0 or ix >= n or iy >= n or iz >= n:
                    continue
                # projective signed distance of the voxel centre along this ray
                zc = ((lo + (ix + 0.5) * voxel - ox) * pose[0, 2] + (lo + (iy + 0.5) * voxel - oy) * pose[1, 2]
                      + (lo + (iz + 0.5) * voxel - oz) * pose[2, 2])
                d = (z - zc) * L
                if d < -trunc:
                    continue
                f = (ix * n + iy) * n + iz
                if scratch[f, 1] == 0.0:
                    touched[nt] = f
                    nt += 1
                scratch[f, 0] += min(1.0, d / trunc)
                scratch[f, 1] += 1.0
    for i in range(nt):
        f = touched[i]
        s = scratch[f, 0] / scratch[f, 1]
        t0 = state[f, 0]
        w = state[f, 1]
        old_t[i] = t0
        old_w[i] = w
        was = w > 0.0 and abs(t0) < band
        t1 = (t0 * w + s) / (w + 1.0)
        state[f, 0] = t1
        state[f, 1] = w + 1.0
        scratch[f, 0] = 0.0
        scratch[f, 1] = 0.0
        if slot.size:
            now = abs(t1) < band
            if now != was and slot[f] >= 0:
                _recount(slot[f], 1 if now else -1, offsets, owners, counts, covered)
    return nt


@njit(cache=True, nogil=True, inline="always")
def _recount(row, delta, offsets, owners, counts, covered):
    for j in range(offsets[row], offsets[row + 1]):
        p = owners[j]
        before = counts[p]
        counts[p] = before + delta
        if before == 0 and delta > 0:
            covered[0] += 1
        elif before == 1 and delta < 0:
            covered[0] -= 1


@njit(cache=True, nogil=True)
def _undo(nt, touched, old_t, old_w, state, slot, offsets, owners, counts, covered, band):
    for i in range(nt - 1, -1, -1):
        f = touched[i]
        now = state[f, 1] > 0.0 and abs(state[f, 0]) < band
        was = old_w[i] > 0.0 and abs(old_t[i]) < band
        state[f, 0] = old_t[i]
        state[f, 1] = old_w[i]
        if slot.size and now != was and slot[f] >= 0:
            _recount(slot[f], 1 if was else -1, offsets, owners, counts, covered)


def dense_integrate(grid: "TSDF", depth: np.ndarray, pose: np.ndarray, fx: float, fy: float, cx: float,
                    cy: float, chunk: int = 1 << 21) -> None:
    """Classic voxel-projection fusion (every voxel centre projected into the image): an
    independent implementation of the same reconstruction, for the reference and the tests."""
    cfg = grid.cfg
    n = grid.n
    trunc = cfg.truncation_voxels * cfg.voxel
    H, W = depth.shape
    world_to_cam = np.linalg.inv(pose)
    for start in range(0, n ** 3, chunk):
        flat = np.arange(start, min(start + chunk, n ** 3))
        ijk = np.stack([flat // (n * n), (flat // n) % n, flat % n], axis=1)
        centres = cfg.lo + (ijk + 0.5) * cfg.voxel
        cam = centres @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
        zc = cam[:, 2]
        ok = zc > 1e-6
        u = np.full(len(flat), -1, dtype=np.int64)
        v = np.full(len(flat), -1, dtype=np.int64)
        u[ok] = np.floor(cam[ok, 0] / zc[ok] * fx + cx).astype(np.int64)
        v[ok] = np.floor(cam[ok, 1] / zc[ok] * fy + cy).astype(np.int64)
        ok &= (u >= 0) & (u < W) & (v >= 0) & (v < H)
        z = np.full(len(flat), np.nan)
        z[ok] = depth[v[ok], u[ok]]
        ok &= np.isfinite(z) & (z > 0)
        L = np.sqrt(((u + 0.5 - cx) / fx) ** 2 + ((v + 0.5 - cy) / fy) ** 2 + 1.0)
        ok &= z * L <= cfg.max_depth
        d = (z - zc) * L
        ok &= (d >= -trunc) & (d <= trunc)
        sel = flat[ok]
        s = np.minimum(1.0, d[ok] / trunc).astype(np.float32)
        w = grid.weight[sel]
        grid.tsdf[sel] = (grid.tsdf[sel] * w + s) / (w + 1.0)
        grid.weight[sel] = w + 1.0


def refuse_all(frames: list[tuple[np.ndarray, np.ndarray]], cfg: TSDFConfig, intrinsics,
               dense: bool = True) -> "TSDF":
    """The paper's reconstruction: a fresh grid with every (depth, pose) frame fused again.
    ``dense`` uses the voxel-projection fusion (:func:`dense_integrate`), else the ray kernel."""
    grid = TSDF(cfg)
    for depth, pose in frames:
        if dense:
            dense_integrate(grid, depth, pose, *intrinsics)
        else:
            grid.integrate(depth, pose, *intrinsics)
    return grid


