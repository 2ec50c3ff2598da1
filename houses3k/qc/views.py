"""The QC's circular views: poses, matching pairs and rendering.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from houses3k.qc.config import QCConfig
from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene


def view_pairs(cfg: QCConfig) -> list[tuple[int, int]]:
    """Image pairs to match, indexed like :func:`view_poses`: each view with the other
    elevations at its azimuth and with every view up to ``neighbours`` azimuth steps ahead,
    wrapping past 360 degrees so the path's two ends meet (sequential matching never links
    them, and one feature-poor view then cuts the whole circle)."""
    n_el = len(cfg.elevations_deg)

    def index(k: int, e: int) -> int:   # the snake order of view_poses
        k %= cfg.azimuths
        return k * n_el + (e if k % 2 == 0 else n_el - 1 - e)

    pairs = set()
    for k in range(cfg.azimuths):
        for e in range(n_el):
            for dk in range(0, cfg.neighbours + 1):
                for e2 in range(n_el):
                    a, b = index(k, e), index(k + dk, e2)
                    if a != b:
                        pairs.add((min(a, b), max(a, b)))
    return sorted(pairs)


def view_poses(house, cfg: QCConfig) -> tuple[np.ndarray, Camera]:
    """(N, 4, 4) camera-to-world poses of the QC path in snake order, and the camera."""
    cam = Camera().resized(cfg.width, cfg.height)
    lo, hi = house.geometry.bounds
    radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    target = (0.0, 0.0, float(hi[2]) * 0.4)
    d = framing_distance(radius, cam) * cfg.distance_factor
    poses = []
    els = list(cfg.elevations_deg)
    for k in range(cfg.azimuths):
        az = 360.0 * k / cfg.azimuths
        for el in (els if k % 2 == 0 else els[::-1]):   # snake: neighbours in order are neighbours in space
            poses.append(orbit_pose(az, el, d, target))
    return np.stack(poses), cam


def render_views(house, cfg: QCConfig, out_dir: Path) -> tuple[list[str], np.ndarray, Camera]:
    poses, cam = view_poses(house, cfg)
    scene = Scene.from_house(house, ground=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for i, pose in enumerate(poses):   # a view at a time: big ray buffers cost more in page faults than they save
        # one thread: the QC runs houses side by side, one per core
        img = scene.render(pose, cam, supersample=cfg.supersample, outputs=("rgb",), nthreads=1)["rgb"][0]
        name = f"view_{i:03d}.png"
        Image.fromarray(img).save(out_dir / name, compress_level=1)   # a scratch file, read once
        names.append(name)
    return names, poses, cam
