"""The bricked TSDF against a plain dense numpy fusion of the same rule."""
import numpy as np
import pytest

from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.recon.tsdf import TSDF, TSDFConfig


def _numpy_fusion(frames, cfg: TSDFConfig, fx, fy, cx, cy):
    """Each pixel's ray sampled at voxel spacing within the truncation band; a frame's samples
    in a voxel averaged, then a running average of weight 1 per frame. Dense (n^3,) arrays."""
    n, K = cfg.dims, int(np.ceil(cfg.truncation_voxels))
    trunc = cfg.truncation_voxels * cfg.voxel
    tsdf, weight = np.ones(n ** 3), np.zeros(n ** 3)
    for depth, pose in frames:
        r, c = np.nonzero(np.isfinite(depth) & (depth > 0))
        z = depth[r, c].astype(np.float64)
        dx, dy = (c + 0.5 - cx) / fx, (r + 0.5 - cy) / fy
        L = np.sqrt(dx * dx + dy * dy + 1.0)
        ok = z * L <= cfg.max_depth
        z, dx, dy, L = z[ok], dx[ok], dy[ok], L[ok]
        dirs = np.stack([dx, dy, np.ones_like(dx)], axis=1) @ pose[:3, :3].T
        sums, counts = np.zeros(n ** 3), np.zeros(n ** 3)
        for k in range(-K, K + 1):
            zs = z + k * cfg.voxel / L
            ijk = np.floor((pose[:3, 3] + zs[:, None] * dirs - cfg.lo) / cfg.voxel).astype(np.int64)
            keep = (zs > 0) & ((ijk >= 0) & (ijk < n)).all(axis=1)
            zc = (cfg.lo + (ijk + 0.5) * cfg.voxel - pose[:3, 3]) @ pose[:3, 2]
            d = (z - zc) * L
            keep &= d >= -trunc
            f = (ijk[keep, 0] * n + ijk[keep, 1]) * n + ijk[keep, 2]
            np.add.at(sums, f, np.minimum(1.0, d[keep] / trunc))
            np.add.at(counts, f, 1.0)
        hit = counts > 0
        tsdf[hit] = (tsdf[hit] * weight[hit] + sums[hit] / counts[hit]) / (weight[hit] + 1)
        weight[hit] += 1
    return tsdf, weight


@pytest.mark.parametrize("voxel", [2.0, 1.5])
def test_bricked_fusion_equals_dense_numpy_fusion(voxel):
    # 2-unit voxels: a 100^3 grid, so its last bricks along each axis are cut at 4 of 8 voxels;
    # 1.5 (not a power of two) takes the kernel's dividing path and a grid bound off the voxels
    cfg = TSDFConfig(voxel=voxel)
    env = ScanEnv(house="BAT1_SETA_HOUSE3", config=EnvConfig(tsdf=cfg, keep_frames=True))
    env.reset(seed=0)
    for a in (0, 0, 2, 4, 1):
        env.step(a)
    c = env.depth_camera
    want_t, want_w = _numpy_fusion(env.frames, cfg, c.fx, c.fy, c.cx, c.cy)
    grid = env.grid
    assert np.array_equal(grid.weight, want_w.astype(np.float32))
    assert np.allclose(grid.tsdf, want_t, atol=1e-5)
    assert want_w.max() >= 2                      # voxels seen from several views
    surface = grid.surface_mask()
    assert np.array_equal(surface, (want_w > 0) & (np.abs(want_t) < cfg.surface_band))
    # the bricks hold only what was seen: a fraction of the grid
    assert 0 < grid.allocated_bricks < 0.5 * (-(-grid.n // 8)) ** 3


def test_reset_empties_the_grid_and_track_needs_an_empty_one():
    env = ScanEnv(house="BAT1_SETA_HOUSE3")
    env.reset(seed=0)
    env.step(0)
    grid = env.grid
    assert grid.allocated_bricks > 0 and grid.tracked_coverage > 0
    with pytest.raises(RuntimeError, match="empty grid"):
        grid.track(env.target.probe)
    grid.reset()
    assert grid.allocated_bricks == 0 and grid.tracked_coverage == 0
    assert (grid.tsdf == 1).all() and (grid.weight == 0).all() and not grid.surface_mask().any()
    # a fresh env's first frame fuses the same into a reused pool
    again = TSDF(grid.cfg)
    again.track(env.target.probe)
    grid.track(env.target.probe)
    _, depth = env.view()
    c = env.depth_camera
    for g in (grid, again):
        g.integrate(depth, env.camera_pose(), c.fx, c.fy, c.cx, c.cy)
    assert np.array_equal(grid.tsdf, again.tsdf) and grid.tracked_coverage == again.tracked_coverage


def _probe_by_numpy(gt_points, cfg, threshold):
    """The vectorised rule the numba probe replaced, kept as its reference."""
    n = cfg.dims
    r = int(np.ceil(threshold / cfg.voxel))
    off = np.stack(np.meshgrid(*[np.arange(-r, r + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = np.asarray(gt_points, dtype=np.float64)
    base = np.floor((pts - cfg.lo) / cfg.voxel).astype(np.int64)
    cand = base[:, None, :] + off[None, :, :]
    centres = cfg.lo + (cand + 0.5) * cfg.voxel
    close = np.linalg.norm(centres - pts[:, None, :], axis=2) <= threshold
    close &= ((cand >= 0) & (cand < n)).all(axis=2)
    return ((cand[..., 0] * n + cand[..., 1]) * n + cand[..., 2])[close], np.nonzero(close)[0]


def test_the_coverage_probe_lists_exactly_the_voxels_of_the_numpy_rule():
    from scanrl.recon.coverage import CoverageProbe
    from scanrl.recon.tsdf import TSDFConfig
    from scanrl.targets import house_target

    cfg = TSDFConfig()
    rng = np.random.default_rng(5)
    house = house_target("BAT7_SETC_HOUSE9").gt_points
    edge = rng.uniform(-101.0, 101.0, (2000, 3))          # near and beyond the grid's faces
    on_grid = np.round(rng.uniform(-99, 99, (500, 3)))     # exactly on voxel corners: ties at the threshold
    for pts, threshold in ((house, 2.8), (edge, 2.8), (on_grid, 2.0), (house[:300], 1.0)):
        probe = CoverageProbe(pts, cfg, threshold)
        index, owner = _probe_by_numpy(pts, cfg, threshold)
        assert np.array_equal(probe.index, index) and np.array_equal(probe.owner, owner)
        assert probe.voxel_table() is probe.voxel_table()   # computed once


def test_the_fusions_reciprocal_is_used_only_where_it_gives_the_quotients_bits():
    from scanrl.recon.tsdf import exact_reciprocal

    rng = np.random.Generator(np.random.PCG64(5))
    x = rng.uniform(-300.0, 300.0, 200_000)
    for v in (0.25, 0.5, 1.0, 2.0, 4.0):
        assert exact_reciprocal(v) == 1.0 / v
        assert np.array_equal(x * exact_reciprocal(v), x / v)
    for v in (1.5, 0.3, 3.0, 0.0):
        assert exact_reciprocal(v) == 0.0
    # and why: by another voxel the product and the quotient differ in the last bit, at times
    # where the floor of a sample's voxel index would too
    assert all((x * (1.0 / v) != x / v).any() for v in (1.5, 0.75, 0.1))

