"""Renderer speed: rays per second and frames per second at 84x84 and 640x480 (RGB + depth),
single and batched, as a ratio against trimesh's Embree ray engine (embreex) casting the same
rays at the same house in the same run (first hits only, no shading: a floor for the reference);
and the env's 160x120 view rasterised against ray cast.

    pip install -e '.[perf]' && python perf/render.py
"""
from __future__ import annotations

import time

import numpy as np

from houses3k import build_house
from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene


def timed(fn, repeat: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t) / repeat


def main() -> None:
    from trimesh import Trimesh
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    house = build_house("BAT6_SETA_HOUSE44")
    scene = Scene.from_house(house, ground=True)
    g = house.geometry
    engine = RayMeshIntersector(Trimesh(g.vertices, g.faces, process=False))
    r = float(np.linalg.norm(g.bounds, axis=1).max())
    pose = orbit_pose(30, 30, framing_distance(r))
    print(f"house BAT6_SETA_HOUSE44, {len(g.faces)} triangles; one process on this machine")
    for w, h, repeat in ((84, 84, 200), (640, 480, 10)):
        cam = Camera().resized(w, h)
        rays = scene.rays(pose, cam).reshape(-1, 6)
        # the lambdas run at once, inside the iteration that made cam and rays
        ours = timed(lambda: scene.render(pose, cam, outputs=("rgb", "depth")), repeat)  # noqa: B023
        cast = timed(lambda: scene.cast(rays), repeat)  # noqa: B023
        ref = timed(lambda: engine.intersects_location(rays[:, :3].astype(np.float64),  # noqa: B023
                                                       rays[:, 3:].astype(np.float64),  # noqa: B023
                                                       multiple_hits=False), max(2, repeat // 10))
        n = w * h
        print(f"{w}x{h}: render RGB+depth {1 / ours:8.1f} frames/s ({n / ours / 1e6:5.2f} Mrays/s); "
              f"ray cast only {n / cast / 1e6:5.2f} Mrays/s; trimesh embree {n / ref / 1e6:5.2f} Mrays/s; "
              f"ratio render/trimesh {ref / ours:5.1f}x, cast/trimesh {ref / cast:5.1f}x")
    cam = Camera().resized(160, 120)   # the env's view: luma, depth and house mask
    env_pose = orbit_pose(30, 30, 125.0 * r / 75.0)
    outs = ("gray", "depth", "mask")
    by_rays = timed(lambda: scene.render(env_pose, cam, outputs=outs, nthreads=1), 200)
    by_raster = timed(lambda: scene.render(env_pose, cam, outputs=outs, nthreads=1, engine="raster"), 200)
    print(f"160x120 env view on one thread: ray cast {1000 * by_rays:.3f} ms, rasterised {1000 * by_raster:.3f} ms "
          f"({by_rays / by_raster:.2f}x)")
    cam = Camera().resized(84, 84)
    poses = np.stack([orbit_pose(a, 30, framing_distance(r)) for a in range(0, 360, 22)])
    batch = timed(lambda: scene.render(poses, cam), 20)
    print(f"84x84 batched, {len(poses)} poses per call: {len(poses) / batch:8.1f} frames/s")


if __name__ == "__main__":
    main()
