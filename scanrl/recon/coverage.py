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
        off = np.stack(np.meshgrid(*[np.arange(-r, r + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
        index, owner = [], []
        for s0 in range(0, len(gt_points), 1024):
            pts = np.asarray(gt_points[s0:s0 + 1024], dtype=np.float64)
            base = np.floor((pts - cfg.lo) / cfg.voxel).astype(np.int64)
            cand = base[:, None, :] + off[None, :, :]                               # (p, O, 3)
            centres = cfg.lo + (cand + 0.5) * cfg.voxel
            close = np.linalg.norm(centres - pts[:, None, :], axis=2) <= threshold
            close &= ((cand >= 0) & (cand < n)).all(axis=2)
            flat = (cand[..., 0] * n + cand[..., 1]) * n + cand[..., 2]
            index.append(flat[close])
            owner.append(np.nonzero(close)[0] + s0)
        self.index = np.concatenate(index)
        self.owner = np.concatenate(owner).astype(np.int64)
        self.n_points = len(gt_points)

    def voxel_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The probe inverted, for incremental tracking: (sorted unique voxels (U,), row
        offsets (U+1,), owning GT point of each entry): voxel ``voxels[i]`` is within reach of
        points ``owners[offsets[i]:offsets[i+1]]``."""
        order = np.argsort(self.index, kind="stable")
        vox = self.index[order]
        owners = self.owner[order]
        uniq, starts = np.unique(vox, return_index=True)
        offsets = np.append(starts, len(vox)).astype(np.int64)
        return uniq, offsets, owners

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
