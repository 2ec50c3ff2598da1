"""Surface coverage C_s: the share of ground-truth points that have a reconstructed surface
point within a threshold (the paper's: about 2.8 units).

The reconstruction's surface points are the centres of the TSDF's surface voxels. So "some
surface point within the threshold" is exactly "some surface voxel whose centre is within the
threshold". :class:`CoverageProbe` lists those voxels once per house and then reads the surface
mask at them each step, a gather instead of a KD-tree. :func:`coverage_kdtree` is the paper's
definition, kept for the tests.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from scanrl.recon.tsdf import TSDF, TSDFConfig


class CoverageProbe:
    """For (P, 3) ground-truth points (scene units): the voxels whose centres lie within
    ``threshold`` of each point, as a flat index array and its per-point segment boundaries."""

    def __init__(self, gt_points: np.ndarray, cfg: TSDFConfig, threshold: float = 2.8):
        self.threshold = float(threshold)
        n = cfg.dims
        # a voxel centre within the threshold is at most ceil(threshold / voxel) cells away
        r = int(np.ceil(threshold / cfg.voxel))
        pts = np.ascontiguousarray(gt_points, dtype=np.float64).reshape(-1, 3)
        self._index, self._owner = _probe_voxels(pts, float(cfg.lo), float(cfg.voxel), n, self.threshold, r)
        self.n_points = len(gt_points)
        self._table: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        #: per-grid tracking tables (see :meth:`scanrl.recon.tsdf.TSDF.track`), made once per probe
        self.track_cache: dict = {}

    @property
    def index(self) -> np.ndarray:
        """(K,) int64 flat voxel index of every (point, voxel) pair, point by point."""
        if self._index is None:
            self._from_table()
        return self._index

    @property
    def owner(self) -> np.ndarray:
        """(K,) int64 ground-truth point of each entry of :attr:`index`."""
        if self._owner is None:
            self._from_table()
        return self._owner

    def _from_table(self) -> None:
        # per point, the voxels come in increasing flat index (offsets run x, y, z upwards):
        # the point-major order is the table's entries sorted by (owner, voxel)
        vox, offsets, owners = self._table
        idx = np.repeat(vox, np.diff(offsets))
        order = np.lexsort((idx, owners))
        self._index, self._owner = idx[order], owners[order]

    def arrays(self) -> dict[str, np.ndarray]:
        """The probe as compact named arrays (its voxel table: point-major order is derived from
        it on demand), to store it and rebuild it with :meth:`from_arrays`."""
        vox, offsets, owners = self.voxel_table()
        small = np.uint16 if self.n_points <= np.iinfo(np.uint16).max else np.int32
        wide = np.int32 if max(int(vox[-1]) if len(vox) else 0, len(owners)) < 2**31 else np.int64
        return {"table_voxels": vox.astype(wide), "table_offsets": offsets.astype(wide),
                "table_owners": owners.astype(small), "n_points": np.int64(self.n_points),
                "threshold": np.float64(self.threshold)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> CoverageProbe:
        """The probe whose :meth:`arrays` these are, without recomputing it."""
        probe = cls.__new__(cls)
        probe.threshold = float(arrays["threshold"])
        probe.n_points = int(arrays["n_points"])
        probe._index = probe._owner = None
        probe._table = tuple(arrays[k].astype(np.int64) for k in ("table_voxels", "table_offsets", "table_owners"))
        probe.track_cache = {}
        return probe

    def voxel_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The probe inverted, for incremental tracking: (sorted unique voxels (U,), row
        offsets (U+1,), owning GT point of each entry): voxel ``voxels[i]`` is within reach of
        points ``owners[offsets[i]:offsets[i+1]]``. Computed once per probe: an env that
        returns to a house it scanned before does not redo it."""
        if self._table is None:
            order = np.argsort(self.index, kind="stable")
            vox = self.index[order]
            owners = self.owner[order]
            uniq, starts = np.unique(vox, return_index=True)
            offsets = np.append(starts, len(vox)).astype(np.int64)
            self._table = (uniq, offsets, owners)
        return self._table

    def observed(self, surface: np.ndarray) -> np.ndarray:
        """(P,) bool: points with a surface voxel (``surface`` (n^3,) bool) within reach."""
        hit = surface[self.index]
        out = np.zeros(self.n_points, dtype=bool)
        out[self.owner[hit]] = True
        return out

    def coverage(self, grid: TSDF) -> float:
        """C_s in [0, 1]."""
        return float(self.observed(grid.surface_mask()).mean())


def coverage_kdtree(surface_points: np.ndarray, gt_points: np.ndarray, threshold: float = 2.8) -> float:
    """The paper's definition: nearest extracted surface point within ``threshold``."""
    if len(surface_points) == 0:
        return 0.0
    dist, _ = cKDTree(surface_points).query(gt_points, k=1)
    return float((dist <= threshold).mean())


@njit(cache=True, nogil=True)
def _probe_voxels(pts, lo, voxel, n, threshold, r):
    """(flat voxel index, owning point) of every voxel centre within ``threshold`` of each of
    the (P, 3) ``pts``, point by point and, per point, over the offsets in x, y, z order: the
    order, and the float arithmetic, of the vectorised numpy rule it replaced."""
    side = 2 * r + 1
    cap = len(pts) * side * side * side
    index = np.empty(cap, dtype=np.int64)
    owner = np.empty(cap, dtype=np.int64)
    k = 0
    for p in range(len(pts)):
        px, py, pz = pts[p, 0], pts[p, 1], pts[p, 2]
        bx = np.int64(np.floor((px - lo) / voxel))
        by = np.int64(np.floor((py - lo) / voxel))
        bz = np.int64(np.floor((pz - lo) / voxel))
        for ox in range(-r, r + 1):
            cx = bx + ox
            dx = lo + (cx + 0.5) * voxel - px
            for oy in range(-r, r + 1):
                cy = by + oy
                dy = lo + (cy + 0.5) * voxel - py
                for oz in range(-r, r + 1):
                    cz = bz + oz
                    dz = lo + (cz + 0.5) * voxel - pz
                    if np.sqrt(dx * dx + dy * dy + dz * dz) > threshold:
                        continue
                    if cx < 0 or cy < 0 or cz < 0 or cx >= n or cy >= n or cz >= n:
                        continue
                    index[k] = (cx * n + cy) * n + cz
                    owner[k] = p
                    k += 1
    return index[:k].copy(), owner[:k].copy()
