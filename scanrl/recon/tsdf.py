"""TSDF fusion (Curless and Levoy) of depth images into a voxel grid (stored in bricks).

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
from dataclasses import dataclass

import numpy as np
from numba import njit

from groundwork.options import option


@dataclass
class TSDFConfig:
    """Reconstruction settings (defaults: the paper's)."""

    voxel: float = option(1.0, "voxel size (scene units)")
    lo: float = option(-100.0, "grid lower bound on every axis (units)")
    hi: float = option(100.0, "grid upper bound on every axis (units)")
    truncation_voxels: float = option(5.0, "truncation distance in voxels")
    max_depth: float = option(100.0, "depth readings farther than this are discarded (units)")
    surface_band: float = option(0.2, "|tsdf| below this (normalised) with weight > 0 is surface")

    @property
    def dims(self) -> int:
        return int(round((self.hi - self.lo) / self.voxel))


BRICK = 8                 # voxels along a brick's side
_SHIFT = 3                # log2(BRICK): voxel indices are non-negative, so shifts and masks
_MASK = BRICK - 1         # replace the sign-checking // and % in the hot loop
_BRICK_VOXELS = BRICK ** 3


class TSDF:
    """A TSDF grid of ``n^3`` voxels, stored sparsely in bricks of 8^3 voxels that are allocated
    on first touch, in touch order, from one pool. An episode touches a few hundred of the
    15,625 bricks of a 200^3 grid, so an env's grid holds only what it touched instead of dense
    arrays (value, weight, frame scratch, coverage slots) over every voxel, and a reset clears the brick
    table instead of 8 million voxels. (Fusion is no faster for it: measured, it is bound by
    arithmetic and branches, not by cache misses.)

    Per voxel the pool holds (tsdf, weight, frame sample sum, frame sample count) as float32,
    so one cache line serves both phases of a fusion. :attr:`tsdf` and :attr:`weight` give
    the dense (n^3,) float32 arrays (flattened in (x, y, z) C order, voxel centres at
    ``lo + (i + 0.5) * voxel``; unobserved voxels tsdf 1, weight 0), built on request.
    """

    def __init__(self, cfg: TSDFConfig | None = None):
        cfg = cfg or TSDFConfig()
        self.cfg = cfg
        n = cfg.dims
        self.n = n
        nb = -(-n // BRICK)
        self._nb = nb
        # brick (bx, by, bz) -> its row in the pool, -1 while untouched
        self._table = np.full(nb ** 3, -1, dtype=np.int32)
        # room for every brick, but np.empty only maps the pages that allocated bricks touch;
        # brick b's voxels are rows b * 512 ... b * 512 + 511, (x, y, z) C order within it
        self._pool = np.empty((nb ** 3 * _BRICK_VOXELS, 4), dtype=np.float32)
        self._coords = np.empty((nb ** 3, 3), dtype=np.int32)       # pool row -> brick coordinates
        self._brick_slot = np.empty(nb ** 3, dtype=np.int32)        # pool row -> its probe brick, or -1
        self._nalloc = np.zeros(1, dtype=np.int64)
        self._touched = np.empty(0, dtype=np.int64)
        self._old_t = np.empty(0, dtype=np.float32)
        self._old_w = np.empty(0, dtype=np.float32)
        self._undo_n = 0
        # coverage tracking (see track()): probe brick table and rows of voxel -> probe-table
        # slots, per-point counts
        self._slot_table = np.full(nb ** 3, -1, dtype=np.int32)
        self._slot_pool = np.full((0, _BRICK_VOXELS), -1, dtype=np.int32)
        self._offsets = np.zeros(1, dtype=np.int64)
        self._owners = np.zeros(0, dtype=np.int64)
        self._counts = np.zeros(0, dtype=np.int32)
        self._covered = np.zeros(1, dtype=np.int64)

    def reset(self) -> None:
        self._table[:] = -1
        self._nalloc[0] = 0
        self._counts[:] = 0
        self._covered[0] = 0
        self._undo_n = 0

    def track(self, probe) -> None:
        """Keep coverage of ``probe`` (a :class:`scanrl.coverage.CoverageProbe`) up to date
        while fusing: each changed voxel adjusts the surface-voxel count of the ground-truth
        points within its reach, so coverage costs what fusion touched, not the whole grid.
        Call on an empty grid (after :meth:`reset`)."""
        if self._nalloc[0]:
            raise RuntimeError("track() needs an empty grid: call reset() first")
        vox, offsets, owners = probe.voxel_table()
        key = (self.n, self._nb)
        cached = probe.track_cache.get(key)
        if cached is None:   # the probe's bricks and voxel slots: read-only while fusing, so shared
            n, B = self.n, BRICK
            ix, iy, iz = vox // (n * n), (vox // n) % n, vox % n
            bricks = ((ix // B) * self._nb + iy // B) * self._nb + iz // B
            uniq, row = np.unique(bricks, return_inverse=True)
            pool = np.full((len(uniq), _BRICK_VOXELS), -1, dtype=np.int32)
            pool[row, ((ix % B) * B + iy % B) * B + iz % B] = np.arange(len(vox), dtype=np.int32)
            cached = probe.track_cache[key] = (uniq, pool)
        uniq, self._slot_pool = cached
        self._slot_table[:] = -1
        self._slot_table[uniq] = np.arange(len(uniq), dtype=np.int32)
        self._offsets, self._owners = offsets, owners
        self._counts = np.zeros(probe.n_points, dtype=np.int32)
        self._covered = np.zeros(1, dtype=np.int64)

    @property
    def tracked_coverage(self) -> float:
        """Coverage of the tracked probe, in [0, 1] (see :meth:`track`)."""
        return float(self._covered[0]) / max(1, self._counts.size)

    def covered_points(self) -> np.ndarray:
        """(P,) bool: the tracked probe's points that have a surface voxel within reach now (see
        :meth:`track`): the per-point form of :attr:`tracked_coverage`."""
        return self._counts > 0

    @property
    def allocated_bricks(self) -> int:
        """Bricks of 8^3 voxels touched since the last reset."""
        return int(self._nalloc[0])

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
                      self._table, self._pool, self._coords, self._brick_slot, self._nalloc,
                      self._touched, self._old_t, self._old_w, self._slot_table, self._slot_pool,
                      self._offsets, self._owners, self._counts, self._covered, float(cfg.surface_band)))
        self._undo_n = n
        return n

    def undo(self) -> None:
        """Revert the last :meth:`integrate`, tracked coverage included (for look-ahead). Bricks
        it allocated stay, unobserved (weight 0)."""
        _undo(self._undo_n, self._touched, self._old_t, self._old_w, self._pool, self._brick_slot,
              self._slot_pool, self._offsets, self._owners, self._counts, self._covered,
              float(self.cfg.surface_band))
        self._undo_n = 0

    def _dense(self, column: int, fill: float) -> np.ndarray:
        out = np.full(self.n ** 3, fill, dtype=np.float32)
        _scatter_bricks(self._pool, self._coords, int(self._nalloc[0]), column, self.n, out)
        return out

    @property
    def tsdf(self) -> np.ndarray:
        """(n^3,) float32 normalised signed distances in [-1, 1] (a dense copy)."""
        return self._dense(0, 1.0)

    @property
    def weight(self) -> np.ndarray:
        """(n^3,) float32 fusion weights (a dense copy)."""
        return self._dense(1, 0.0)

    def surface_mask(self) -> np.ndarray:
        """(n^3,) bool: voxels with weight > 0 and |tsdf| below the surface band."""
        out = np.zeros(self.n ** 3, dtype=np.bool_)
        _surface_bricks(self._pool, self._coords, int(self._nalloc[0]), self.n, float(self.cfg.surface_band), out)
        return out

    def surface_points(self) -> np.ndarray:
        """(M, 3) centres of the surface voxels (scene units): the reconstruction's point cloud."""
        return _mask_centres(self.surface_mask(), self.n, self.cfg)


class DenseTSDF:
    """The same grid as a plain pair of dense (n^3,) arrays, ``tsdf`` and ``weight``: what the
    paper-faithful reference (:func:`dense_integrate`) writes into."""

    def __init__(self, cfg: TSDFConfig | None = None):
        cfg = cfg or TSDFConfig()
        self.cfg = cfg
        self.n = cfg.dims
        self.tsdf = np.ones(self.n ** 3, dtype=np.float32)
        self.weight = np.zeros(self.n ** 3, dtype=np.float32)

    def surface_mask(self) -> np.ndarray:
        """(n^3,) bool: voxels with weight > 0 and |tsdf| below the surface band."""
        return (self.weight > 0) & (np.abs(self.tsdf) < self.cfg.surface_band)

    def surface_points(self) -> np.ndarray:
        """(M, 3) centres of the surface voxels (scene units)."""
        return _mask_centres(self.surface_mask(), self.n, self.cfg)


def _mask_centres(mask: np.ndarray, n: int, cfg: TSDFConfig) -> np.ndarray:
    idx = np.nonzero(mask)[0]
    ijk = np.stack([idx // (n * n), (idx // n) % n, idx % n], axis=1)
    return cfg.lo + (ijk + 0.5) * cfg.voxel


@njit(cache=True, nogil=True)
def _allocate(key, bx, by, bz, table, pool, coords, brick_slot, nalloc, slot_table):
    """Allocate brick ``key`` (at brick coordinates bx, by, bz), unobserved; its pool row."""
    b = nalloc[0]
    nalloc[0] = b + 1
    table[key] = b
    coords[b, 0], coords[b, 1], coords[b, 2] = bx, by, bz
    brick_slot[b] = slot_table[key]
    base = b * _BRICK_VOXELS
    for v in range(_BRICK_VOXELS):
        pool[base + v, 0] = 1.0
        pool[base + v, 1] = 0.0
        pool[base + v, 2] = 0.0
        pool[base + v, 3] = 0.0
    return b


@njit(cache=True, nogil=True)
def _fuse(depth, pose, fx, fy, cx, cy, lo, voxel, n, trunc, max_depth, K, table, pool, coords, brick_slot,
          nalloc, touched, old_t, old_w, slot_table, slot_pool, offsets, owners, counts, covered, band):
    H, W = depth.shape
    ox, oy, oz = pose[0, 3], pose[1, 3], pose[2, 3]
    nb = -(-n // BRICK)
    nt = 0
    inv_voxel = exact_reciprocal(voxel)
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
                ix = _cell(ox + zs * wx - lo, voxel, inv_voxel)
                iy = _cell(oy + zs * wy - lo, voxel, inv_voxel)
                iz = _cell(oz + zs * wz - lo, voxel, inv_voxel)
                if ix < 0 or iy < 0 or iz < 0 or ix >= n or iy >= n or iz >= n:
                    continue
                # projective signed distance of the voxel centre along this ray
                zc = ((lo + (ix + 0.5) * voxel - ox) * pose[0, 2] + (lo + (iy + 0.5) * voxel - oy) * pose[1, 2]
                      + (lo + (iz + 0.5) * voxel - oz) * pose[2, 2])
                d = (z - zc) * L
                if d < -trunc:
                    continue
                key = ((ix >> _SHIFT) * nb + (iy >> _SHIFT)) * nb + (iz >> _SHIFT)
                b = np.int64(table[key])
                if b < 0:   # out of line: a brick is new a few hundred times an episode
                    b = _allocate(key, ix >> _SHIFT, iy >> _SHIFT, iz >> _SHIFT, table, pool, coords,
                                  brick_slot, nalloc, slot_table)
                f = (b << (3 * _SHIFT)) | ((((ix & _MASK) << _SHIFT) | (iy & _MASK)) << _SHIFT) | (iz & _MASK)
                count = pool[f, 3]
                touched[nt] = f             # kept only if first this frame: no branch to mispredict
                nt += count == 0.0
                pool[f, 2] += min(1.0, d / trunc)
                pool[f, 3] = count + 1.0
    _integrate(nt, pool, touched, old_t, old_w, band, brick_slot, slot_pool, offsets, owners, counts, covered)
    return nt


@njit(cache=True, nogil=True)
def exact_reciprocal(x):
    """``1 / x`` where multiplying by it gives the bits dividing by ``x`` gives (``x`` a power
    of two: both are the exact quotient, rounded once), else 0. A division a coordinate is most
    of a fusion sample's cost."""
    return 1.0 / x if x > 0.0 and math.frexp(x)[0] == 0.5 else 0.0


@njit(cache=True, nogil=True, inline="always")
def _cell(offset, voxel, inv_voxel):
    """The voxel index of a coordinate ``offset`` units above the grid's lower bound:
    ``floor(offset / voxel)``, by the reciprocal ``inv_voxel`` where that is exact (else 0)."""
    return int(math.floor(offset * inv_voxel if inv_voxel > 0.0 else offset / voxel))


@njit(cache=True, nogil=True, inline="always")
def _integrate(nt, pool, touched, old_t, old_w, band, brick_slot, slot_pool, offsets, owners, counts, covered):
    """Fold the frame's mean signed distance into each voxel it touched (their old TSDF and weight
    kept in ``old_t``, ``old_w`` for an undo), and recount the coverage where a voxel enters or
    leaves the surface band."""
    for i in range(nt):
        f = touched[i]
        s = pool[f, 2] / pool[f, 3]
        t0 = pool[f, 0]
        w = pool[f, 1]
        old_t[i] = t0
        old_w[i] = w
        was = w > 0.0 and abs(t0) < band
        t1 = (t0 * w + s) / (w + 1.0)
        pool[f, 0] = t1
        pool[f, 1] = w + 1.0
        pool[f, 2] = 0.0
        pool[f, 3] = 0.0
        now = abs(t1) < band
        sb = brick_slot[f >> (3 * _SHIFT)]
        if now != was and sb >= 0:
            row = slot_pool[sb, f & (_BRICK_VOXELS - 1)]
            if row >= 0:
                _recount(row, 1 if now else -1, offsets, owners, counts, covered)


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
def _undo(nt, touched, old_t, old_w, pool, brick_slot, slot_pool, offsets, owners, counts, covered, band):
    for i in range(nt - 1, -1, -1):
        f = touched[i]
        now = pool[f, 1] > 0.0 and abs(pool[f, 0]) < band
        was = old_w[i] > 0.0 and abs(old_t[i]) < band
        pool[f, 0] = old_t[i]
        pool[f, 1] = old_w[i]
        sb = brick_slot[f >> (3 * _SHIFT)]
        if now != was and sb >= 0:
            row = slot_pool[sb, f & (_BRICK_VOXELS - 1)]
            if row >= 0:
                _recount(row, 1 if was else -1, offsets, owners, counts, covered)


@njit(cache=True, nogil=True, inline="always")
def _brick_voxel(coords, b, v):
    """Grid indices (ix, iy, iz) of voxel ``v`` of pool brick ``b``."""
    return (coords[b, 0] * BRICK + v // (BRICK * BRICK), coords[b, 1] * BRICK + (v // BRICK) % BRICK,
            coords[b, 2] * BRICK + v % BRICK)


@njit(cache=True, nogil=True)
def _scatter_bricks(pool, coords, nalloc, column, n, out):
    """Copy ``column`` of the first ``nalloc`` bricks into the dense (n^3,) ``out``."""
    for b in range(nalloc):
        for v in range(_BRICK_VOXELS):
            ix, iy, iz = _brick_voxel(coords, b, v)
            if ix < n and iy < n and iz < n:
                out[(ix * n + iy) * n + iz] = pool[b * _BRICK_VOXELS + v, column]


@njit(cache=True, nogil=True)
def _surface_bricks(pool, coords, nalloc, n, band, out):
    for b in range(nalloc):
        for v in range(_BRICK_VOXELS):
            f = b * _BRICK_VOXELS + v
            if pool[f, 1] > 0.0 and abs(pool[f, 0]) < band:
                ix, iy, iz = _brick_voxel(coords, b, v)
                out[(ix * n + iy) * n + iz] = True


def dense_integrate(grid: "DenseTSDF", depth: np.ndarray, pose: np.ndarray, fx: float, fy: float, cx: float,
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
               dense: bool = True) -> "TSDF | DenseTSDF":
    """The paper's reconstruction: a fresh grid with every (depth, pose) frame fused again.
    ``dense`` uses the voxel-projection fusion (:func:`dense_integrate`) into a
    :class:`DenseTSDF`, else the ray kernel into a :class:`TSDF`."""
    grid = DenseTSDF(cfg) if dense else TSDF(cfg)
    for depth, pose in frames:
        if dense:
            dense_integrate(grid, depth, pose, *intrinsics)
        else:
            grid.integrate(depth, pose, *intrinsics)
    return grid


